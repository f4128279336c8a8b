// A streaming NIfTI-1 writer: header from nifti1.h's offsets, voxels pulled slab by
// slab, plain or through one deflate stream, into an atomic output.
#include "lib/build/nifti_writer.h"

#include <fcntl.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <glm/geometric.hpp>
#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>
#include <limits>
#include <vector>

#include "format/atomic_output.h"
#include "format/error.h"
#include "format/voxel_type.h"

namespace octvol {

namespace {

constexpr size_t kHeaderBytes = 348;
constexpr size_t kVoxOffset = 352;  // the header, then a 4-byte extension flag (none)
constexpr int16_t kMaxDim = 32767;
// The header's reals are float32: how closely a transform must be a rotation times
// the spacing for its quaternion form to say the same thing.
constexpr double kQformTolerance = 1e-5;
constexpr int kAlignedAnat = 2;  // NIFTI_XFORM_ALIGNED_ANAT (see the header's note)

// ---- Header ----

// Puts fields at their nifti1.h offsets in the file's byte order.
class HeaderBytes {
 public:
  explicit HeaderBytes(ByteOrder order) : swap_(order == ByteOrder::kBig), bytes_(kVoxOffset, 0) {}
  void i16(size_t offset, int16_t v) { put(offset, &v, 2); }
  void i32(size_t offset, int32_t v) { put(offset, &v, 4); }
  void f32(size_t offset, double v) {
    const float f = float(v);
    put(offset, &f, 4);
  }
  void text(size_t offset, const std::string& s, size_t room) {
    std::memcpy(bytes_.data() + offset, s.data(), std::min(s.size(), room - 1));
  }
  void u8(size_t offset, uint8_t v) { bytes_[offset] = v; }
  const std::vector<uint8_t>& bytes() const { return bytes_; }

 private:
  void put(size_t offset, const void* v, size_t n) {
    uint8_t* at = bytes_.data() + offset;
    std::memcpy(at, v, n);
    if (swap_) std::reverse(at, at + n);
  }
  bool swap_;
  std::vector<uint8_t> bytes_;
};

int16_t datatypeCode(format::VoxelType t) {
  switch (t) {
    case format::VoxelType::kUInt8:
      return 2;
    case format::VoxelType::kInt16:
      return 4;
    case format::VoxelType::kFloat32:
      return 16;
    case format::VoxelType::kUInt16:
      return 512;
  }
  return 0;
}

std::string numberText(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%.9g", v);
  return text;
}

bool fitsFloat(double v) {
  return std::isfinite(v) && std::abs(v) <= double(std::numeric_limits<float>::max());
}

// Refuses what NIfTI-1 cannot hold, naming the field.
void checkHeader(const std::string& path, const NiftiWriteHeader& h) {
  const std::string what = "cannot write " + path + " as NIfTI-1: ";
  for (int a = 0; a < 3; ++a)
    if (h.dims[a] < 1 || h.dims[a] > uint32_t(kMaxDim))
      throw InputError(what + "the volume is " + std::to_string(h.dims.x) + "x" +
                       std::to_string(h.dims.y) + "x" + std::to_string(h.dims.z) +
                       " voxels and NIfTI-1 stores 1..32767 per axis; export it as raw");
  for (int a = 0; a < 3; ++a)
    if (!fitsFloat(h.spacing[a]) || !(h.spacing[a] > 0))
      throw InputError(what + "spacing " + numberText(h.spacing[a]) + " on axis " +
                       std::to_string(a) + " is not a positive finite float");
  if (!fitsFloat(h.sclSlope) || !fitsFloat(h.sclInter))
    throw InputError(what + "scaling (slope " + numberText(h.sclSlope) + ", intercept " +
                     numberText(h.sclInter) + ") is not finite in float");
  if (h.affine) {
    const glm::dmat4& m = *h.affine;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r)
        if (!fitsFloat(m[c][r]))
          throw InputError(what +
                           "the world transform has a NaN, infinite or out-of-range "
                           "entry (row " +
                           std::to_string(r) + ", column " + std::to_string(c) + ")");
    if (m[0][3] != 0 || m[1][3] != 0 || m[2][3] != 0 || m[3][3] != 1)
      throw InputError(what +
                       "the world transform's bottom row is not 0 0 0 1 (a projective "
                       "transform has no NIfTI form)");
    const glm::dmat3 linear(m);
    const double scale = glm::length(linear[0]) * glm::length(linear[1]) * glm::length(linear[2]);
    if (!(std::abs(glm::determinant(linear)) > 1e-12 * scale))
      throw InputError(what +
                       "the world transform is singular (it maps the volume onto a "
                       "plane, a line or a point)");
  }
}

std::vector<uint8_t> headerBytes(const NiftiWriteHeader& h, ByteOrder order) {
  HeaderBytes b(order);
  b.i32(0, int32_t(kHeaderBytes));  // sizeof_hdr
  b.u8(38, 'r');                    // regular: Analyze's "all images the same size"
  b.i16(40, 3);                     // dim[0]: rank
  for (int a = 0; a < 3; ++a) b.i16(42 + 2 * size_t(a), int16_t(h.dims[a]));
  for (size_t i = 4; i < 8; ++i) b.i16(40 + 2 * i, 1);
  if (h.labels) b.i16(68, 1002);  // intent_code: NIFTI_INTENT_LABEL
  b.i16(70, datatypeCode(h.type));
  b.i16(72, int16_t(8 * format::voxelBytes(h.type)));  // bitpix
  for (size_t i = 4; i < 8; ++i) b.f32(76 + 4 * i, 1.0);
  for (int a = 0; a < 3; ++a) b.f32(80 + 4 * size_t(a), h.spacing[a]);
  b.f32(108, double(kVoxOffset));
  b.f32(112, h.sclSlope);
  b.f32(116, h.sclInter);
  b.u8(123, uint8_t(h.spaceUnit));  // xyzt_units: the codes match SpaceUnit's
  b.text(148, h.description, 80);   // descrip

  double qfac = 1.0;
  if (h.affine) {
    const glm::dmat4& m = *h.affine;
    b.i16(254, kAlignedAnat);  // sform_code
    for (size_t r = 0; r < 3; ++r)
      for (size_t c = 0; c < 4; ++c) b.f32(280 + 16 * r + 4 * c, m[int(c)][int(r)]);
    const NiftiQuaternion q = niftiQuaternion(m, h.spacing);
    if (q.valid) {
      b.i16(252, kAlignedAnat);  // qform_code
      for (int i = 0; i < 3; ++i) b.f32(256 + 4 * size_t(i), q.bcd[i]);
      for (int i = 0; i < 3; ++i) b.f32(268 + 4 * size_t(i), m[3][i]);
      qfac = q.qfac;
    }
  }
  b.f32(76, qfac);                     // pixdim[0]
  b.text(344, std::string("n+1"), 4);  // magic: a single file; the 4th byte stays 0
  return b.bytes();
}

// ---- Output ----

// The temporary file, written plain or through one gzip stream.
class Output {
 public:
  Output(const std::string& path, bool gzip, int level) : path_(path), gzip_(gzip) {
    fd_ = ::open(path.c_str(), O_WRONLY | O_CREAT | O_TRUNC | O_CLOEXEC, 0644);
    if (fd_ < 0) throw IoError("cannot create " + path + ": " + std::strerror(errno));
    if (gzip_) {
      // windowBits 15 + 16: a gzip header and trailer around the deflate stream.
      if (deflateInit2(&z_, level, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY) != Z_OK) {
        ::close(fd_);
        throw IoError("cannot start compressing " + path + ": zlib could not initialise");
      }
      buffer_.resize(size_t(1) << 18);
    }
  }
  ~Output() {
    if (gzip_) deflateEnd(&z_);
    ::close(fd_);
  }
  Output(const Output&) = delete;
  Output& operator=(const Output&) = delete;

  void write(const uint8_t* p, size_t n) {
    if (!gzip_) return writeAll(p, n);
    while (n > 0) {
      const size_t piece = std::min<size_t>(n, size_t(1) << 30);
      z_.next_in = const_cast<Bytef*>(p);
      z_.avail_in = uInt(piece);
      deflateAll(Z_NO_FLUSH);
      p += piece;
      n -= piece;
    }
  }
  // Ends the gzip stream; the caller then commits the file.
  void finish() {
    if (gzip_) deflateAll(Z_FINISH);
  }

 private:
  void deflateAll(int flush) {
    for (;;) {
      z_.next_out = buffer_.data();
      z_.avail_out = uInt(buffer_.size());
      const int rc = deflate(&z_, flush);
      if (rc == Z_STREAM_ERROR) throw IoError("cannot compress " + path_ + ": zlib failed");
      writeAll(buffer_.data(), buffer_.size() - z_.avail_out);
      // Without Z_FINISH, room left over means all the input was taken.
      if (flush == Z_FINISH ? rc == Z_STREAM_END : z_.avail_out != 0) return;
    }
  }
  void writeAll(const uint8_t* p, size_t n) {
    while (n > 0) {
      const ssize_t w = ::write(fd_, p, n);
      if (w < 0) {
        if (errno == EINTR) continue;
        throw IoError("cannot write " + path_ + ": " + std::strerror(errno));
      }
      p += w;
      n -= size_t(w);
    }
  }

  std::string path_;
  bool gzip_;
  int fd_ = -1;
  z_stream z_{};
  std::vector<uint8_t> buffer_;
};

bool endsWithGz(const std::string& path) {
  if (path.size() < 3) return false;
  std::string tail = path.substr(path.size() - 3);
  std::transform(tail.begin(), tail.end(), tail.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return tail == ".gz";
}

}  // namespace

NiftiQuaternion niftiQuaternion(const glm::dmat4& affine, const glm::dvec3& spacing) {
  NiftiQuaternion q;
  glm::dmat3 rotation(affine);
  for (int c = 0; c < 3; ++c) {
    const double length = glm::length(rotation[c]);
    if (!(std::abs(length - spacing[c]) <= kQformTolerance * spacing[c])) return q;
    rotation[c] /= length;
  }
  // A flip (negative determinant) is qfac = -1 on the third axis; what is left must
  // be a proper rotation.
  if (glm::determinant(rotation) < 0) {
    q.qfac = -1.0;
    rotation[2] = -rotation[2];
  }
  for (int i = 0; i < 3; ++i)
    for (int j = 0; j < 3; ++j)
      if (!(std::abs(glm::dot(rotation[i], rotation[j]) - (i == j ? 1.0 : 0.0)) <= kQformTolerance))
        return q;
  glm::dquat r = glm::quat_cast(rotation);
  if (r.w < 0) r = -r;  // nifti1.h's a = sqrt(1 - b^2 - c^2 - d^2) is never negative
  q.bcd = glm::dvec3(r.x, r.y, r.z);
  q.valid = true;
  return q;
}

void writeNifti1(const std::string& path, const NiftiWriteHeader& header, const NiftiSlabFill& fill,
                 const NiftiWriteOptions& options) {
  checkHeader(path, header);
  const bool gzip = endsWithGz(path);
  if (gzip && (options.gzipLevel < 1 || options.gzipLevel > 9))
    throw UsageError("gzip level " + std::to_string(options.gzipLevel) +
                     " is not in 1..9; give 1 (fastest) to 9 (smallest)");

  const size_t voxelBytes = format::voxelBytes(header.type);
  const uint64_t sliceBytes = uint64_t(header.dims.x) * header.dims.y * voxelBytes;
  uint32_t slab = options.slabSlices;
  if (slab == 0) slab = uint32_t(std::max<uint64_t>(1, (uint64_t(64) << 20) / sliceBytes));
  slab = std::min(slab, header.dims.z);

  format::AtomicOutput atomic(path, options.overwrite);
  {
    Output out(atomic.tempPath(), gzip, options.gzipLevel);
    const std::vector<uint8_t> head = headerBytes(header, options.byteOrder);
    out.write(head.data(), head.size());
    std::vector<uint8_t> buffer(size_t(slab) * sliceBytes);
    for (uint32_t z0 = 0; z0 < header.dims.z; z0 += slab) {
      const uint32_t nz = std::min(slab, header.dims.z - z0);
      fill(z0, nz, buffer.data());
      const size_t bytes = size_t(nz) * sliceBytes;
      // Swapping is its own inverse: host order to the file's.
      volume_detail::toHostOrder(buffer.data(), bytes / voxelBytes, voxelBytes, options.byteOrder);
      out.write(buffer.data(), bytes);
      if (options.progress) options.progress(double(z0 + nz) / header.dims.z);
    }
    out.finish();
  }
  atomic.commit();
}

}  // namespace octvol
