// NIfTI-1 single files, .nii and .nii.gz, read without libnifti.
//
// The 348-byte header is parsed here field by field (offsets from nifti1.h), in either
// byte order. A .nii then reads like a raw file with a header (the shared pread()
// reader); a .nii.gz is one gzip stream read forward, so slabs that arrive in
// increasing z cost one pass, and a step back rewinds and skips again.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <vector>

#include "format/error.h"
#include "format/voxel_type.h"
#include "lib/volume/volume_source.h"

namespace octvol {

namespace {

constexpr size_t kHeaderBytes = 348;  // sizeof(nifti_1_header)
constexpr size_t kNifti2HeaderBytes = 540;
constexpr double kMinVoxOffset = 352;   // header + the 4-byte extension flag
constexpr double kMaxVoxOffset = 1e15;  // far past any real header, exact in a float

// ---- Header fields ----

// Reads the header's fields at their nifti1.h offsets, swapping for big-endian files.
class HeaderFields {
 public:
  HeaderFields(const unsigned char* bytes, bool swap) : bytes_(bytes), swap_(swap) {}
  int16_t i16(size_t offset) const {
    uint16_t v;
    std::memcpy(&v, bytes_ + offset, 2);
    if (swap_) v = __builtin_bswap16(v);
    return int16_t(v);
  }
  int32_t i32(size_t offset) const { return int32_t(u32(offset)); }
  float f32(size_t offset) const {
    const uint32_t v = u32(offset);
    float f;
    std::memcpy(&f, &v, 4);
    return f;
  }

 private:
  uint32_t u32(size_t offset) const {
    uint32_t v;
    std::memcpy(&v, bytes_ + offset, 4);
    return swap_ ? __builtin_bswap32(v) : v;
  }
  const unsigned char* bytes_;
  bool swap_;
};

// Offsets in nifti_1_header.
constexpr size_t kSizeofHdr = 0;
constexpr size_t kDim = 40;         // short dim[8]
constexpr size_t kDatatype = 70;    // short
constexpr size_t kPixdim = 76;      // float pixdim[8]
constexpr size_t kVoxOffset = 108;  // float
constexpr size_t kSclSlope = 112;   // float
constexpr size_t kSclInter = 116;   // float
constexpr size_t kMagic = 344;      // char magic[4]

const char* datatypeName(int code) {
  switch (code) {
    case 1:
      return "binary";
    case 2:
      return "uint8";
    case 4:
      return "int16";
    case 8:
      return "int32";
    case 16:
      return "float32";
    case 32:
      return "complex64";
    case 64:
      return "float64";
    case 128:
      return "rgb24";
    case 256:
      return "int8";
    case 512:
      return "uint16";
    case 768:
      return "uint32";
    case 1024:
      return "int64";
    case 1280:
      return "uint64";
    case 1536:
      return "float128";
    case 1792:
      return "complex128";
    case 2048:
      return "complex256";
    case 2304:
      return "rgba32";
  }
  return nullptr;
}

// The magic as text for a message, with non-printing bytes escaped.
std::string magicText(const unsigned char* m) {
  std::string out;
  for (int i = 0; i < 4; ++i) {
    if (m[i] >= 0x20 && m[i] < 0x7F) {
      out += char(m[i]);
    } else {
      static const char* kHex = "0123456789abcdef";
      out += "\\x";
      out += kHex[m[i] >> 4];
      out += kHex[m[i] & 15];
    }
  }
  return out;
}

// A pixdim or scaling field that means "not given" when zero, NaN or infinite.
double positiveOr1(float v) {
  const double d = std::fabs(double(v));
  return std::isfinite(d) && d > 0 ? d : 1.0;
}

struct NiftiHeader {
  VolumeInfo info;
  ByteOrder order = ByteOrder::kLittle;
  uint64_t voxOffset = 0;
  uint64_t dataBytes = 0;
};

NiftiHeader parseHeader(const unsigned char* h, const std::string& path) {
  NiftiHeader out;

  // sizeof_hdr tells the byte order: 348 read as-is or byte-swapped.
  uint32_t sizeofHdr;
  std::memcpy(&sizeofHdr, h + kSizeofHdr, 4);
  bool swap;
  if (sizeofHdr == kHeaderBytes) {
    swap = false;
  } else if (__builtin_bswap32(sizeofHdr) == kHeaderBytes) {
    swap = true;
  } else if (sizeofHdr == kNifti2HeaderBytes ||
             __builtin_bswap32(sizeofHdr) == kNifti2HeaderBytes) {
    throw InputError(path + " is a NIfTI-2 file, which is not supported; convert it to NIfTI-1");
  } else {
    throw InputError(path + " is not a NIfTI-1 file: its header size field is " +
                     std::to_string(sizeofHdr) + ", not 348");
  }
  out.order = swap ? ByteOrder::kBig : ByteOrder::kLittle;
  const HeaderFields f(h, swap);

  const unsigned char* magic = h + kMagic;
  if (std::memcmp(magic, "ni1\0", 4) == 0)
    throw InputError(path +
                     " is the header of a NIfTI-1 .hdr/.img pair; .hdr/.img pairs are "
                     "not supported, convert it to a single .nii or .nii.gz file");
  if (std::memcmp(magic, "n+1\0", 4) != 0)
    throw InputError(path + " is not a single-file NIfTI-1 volume: its magic is \"" +
                     magicText(magic) + "\", not \"n+1\" (ANALYZE 7.5 is not supported)");

  const int code = f.i16(kDatatype);
  switch (code) {
    case 2:
      out.info.type = VoxelType::kUInt8;
      break;
    case 4:
      out.info.type = VoxelType::kInt16;
      break;
    case 16:
      out.info.type = VoxelType::kFloat32;
      break;
    case 512:
      out.info.type = VoxelType::kUInt16;
      break;
    default: {
      const char* name = datatypeName(code);
      throw InputError(path + ": NIfTI datatype " + std::to_string(code) +
                       (name ? std::string(" (") + name + ")" : std::string(" (unknown)")) +
                       " is not supported; the supported ones are 2 (uint8), 4 (int16), "
                       "16 (float32) and 512 (uint16); convert the volume to one of them");
    }
  }

  // A 3D volume, possibly written as 4D/5D with single time points and components.
  const int rank = f.i16(kDim);
  if (rank < 3 || rank > 7)
    throw InputError(path + ": dim[0] is " + std::to_string(rank) +
                     "; a volume needs 3 dimensions (or more with the extra ones of size 1)");
  for (int i = 1; i <= rank; ++i) {
    const int d = f.i16(kDim + 2 * size_t(i));
    if (i <= 3 && d < 1)
      throw InputError(path + ": dim[" + std::to_string(i) + "] is " + std::to_string(d) +
                       "; every axis needs at least one voxel");
    if (i > 3 && d != 1)
      throw InputError(path + ": dim[" + std::to_string(i) + "] is " + std::to_string(d) +
                       "; only 3D volumes are supported (extract one volume, e.g. with fslroi)");
  }
  out.info.dims =
      glm::u32vec3(uint32_t(f.i16(kDim + 2)), uint32_t(f.i16(kDim + 4)), uint32_t(f.i16(kDim + 6)));
  validateDims(out.info.dims, out.info.type, path);
  out.dataBytes = out.info.voxelCount() * format::voxelBytes(out.info.type);

  const float voxOffset = f.f32(kVoxOffset);
  if (!(voxOffset >= kMinVoxOffset) || voxOffset > kMaxVoxOffset ||
      voxOffset != std::floor(voxOffset))
    throw InputError(path + ": vox_offset is " + std::to_string(voxOffset) +
                     "; a single-file NIfTI-1 needs a whole number of at least 352");
  out.voxOffset = uint64_t(voxOffset);

  out.info.spacing = glm::dvec3(positiveOr1(f.f32(kPixdim + 4)), positiveOr1(f.f32(kPixdim + 8)),
                                positiveOr1(f.f32(kPixdim + 12)));

  // A zero or NaN slope means "no scaling" (nifti1.h), which takes the intercept too.
  const float slope = f.f32(kSclSlope);
  const float inter = f.f32(kSclInter);
  if (std::isfinite(slope) && slope != 0) {
    out.info.sclSlope = slope;
    out.info.sclInter = std::isfinite(inter) ? double(inter) : 0.0;
  }

  out.info.description = "NIfTI-1 " + std::filesystem::path(path).filename().string();
  return out;
}

// ---- .nii ----

std::unique_ptr<VolumeSource> openNii(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0)
    throw IoError("cannot open " + path + ": " + std::strerror(errno) + "; check the path");
  struct Closer {
    int fd;
    ~Closer() { ::close(fd); }
  } closer{fd};

  struct stat st {};
  if (::fstat(fd, &st) != 0) throw IoError("cannot stat " + path + ": " + std::strerror(errno));
  if (!S_ISREG(st.st_mode)) throw InputError(path + " is not a regular file");

  unsigned char header[kHeaderBytes];
  size_t got = 0;
  while (got < kHeaderBytes) {
    const ssize_t n = ::pread(fd, header + got, kHeaderBytes - got, off_t(got));
    if (n < 0 && errno == EINTR) continue;
    if (n < 0) throw IoError("cannot read " + path + ": " + std::strerror(errno));
    if (n == 0) break;
    got += size_t(n);
  }
  if (got < kHeaderBytes)
    throw InputError(path + " has " + std::to_string(got) +
                     " bytes, too short for a NIfTI-1 header (348 bytes)");

  const NiftiHeader hdr = parseHeader(header, path);
  const auto fileBytes = uint64_t(st.st_size);
  if (hdr.voxOffset + hdr.dataBytes > fileBytes)
    throw InputError(path + " is truncated: its header (vox_offset " +
                     std::to_string(hdr.voxOffset) + ", " + std::to_string(hdr.dataBytes) +
                     " bytes of voxels) expected at least " +
                     std::to_string(hdr.voxOffset + hdr.dataBytes) + " bytes, found " +
                     std::to_string(fileBytes));
  return volume_detail::openContiguousVolume(path, hdr.info, hdr.order, hdr.voxOffset);
}

// ---- .nii.gz ----

struct GzCloser {
  void operator()(gzFile_s* gz) const { gzclose(gz); }
};
using GzHandle = std::unique_ptr<gzFile_s, GzCloser>;

// Reads up to `bytes` from the stream; fewer only at its end. Throws on damage.
uint64_t gzReadFully(gzFile gz, void* dst, uint64_t bytes, const std::string& path) {
  auto* out = static_cast<unsigned char*>(dst);
  uint64_t done = 0;
  while (done < bytes) {
    const auto want = unsigned(std::min<uint64_t>(bytes - done, uint64_t(1) << 30));
    const int n = gzread(gz, out + done, want);
    if (n < 0) {
      int err = Z_OK;
      const char* msg = gzerror(gz, &err);
      if (err == Z_ERRNO) throw IoError("cannot read " + path + ": " + std::strerror(errno));
      throw InputError(path + " is not valid gzip data (" + (msg ? msg : "unknown error") +
                       "); the file is damaged");
    }
    if (n == 0) break;
    done += uint64_t(n);
  }
  return done;
}

class GzSource final : public VolumeSource {
 public:
  GzSource(GzHandle gz, const std::string& path, const NiftiHeader& hdr, uint64_t position)
      : gz_(std::move(gz)), path_(path), hdr_(hdr), position_(position) {}

  const VolumeInfo& info() const override { return hdr_.info; }

  void readSlab(uint32_t z0, uint32_t nz, void* dst) override {
    OCTVOL_CHECK(uint64_t(z0) + nz <= hdr_.info.dims.z);
    const uint64_t start = hdr_.voxOffset + uint64_t(z0) * hdr_.info.sliceBytes();
    if (start < position_) {
      // A gzip stream only reads forward: go back to the start and skip again.
      if (gzrewind(gz_.get()) != 0)
        throw IoError("cannot rewind " + path_ + ": " + std::strerror(errno));
      position_ = 0;
    }
    if (start > position_) {
      scratch_.resize(std::min<uint64_t>(start - position_, uint64_t(1) << 20));
      while (position_ < start) {
        const uint64_t want = std::min<uint64_t>(start - position_, scratch_.size());
        const uint64_t got = gzReadFully(gz_.get(), scratch_.data(), want, path_);
        position_ += got;
        if (got < want) throwTruncated(start);
      }
    }
    const uint64_t bytes = uint64_t(nz) * hdr_.info.sliceBytes();
    position_ += gzReadFully(gz_.get(), dst, bytes, path_);
    if (position_ < start + bytes) throwTruncated(start + bytes);
    volume_detail::toHostOrder(dst, uint64_t(nz) * hdr_.info.dims.x * hdr_.info.dims.y,
                               hdr_.info.type, hdr_.order);
  }

 private:
  [[noreturn]] void throwTruncated(uint64_t needed) const {
    throw InputError(path_ + " is truncated: the voxel data should reach uncompressed byte " +
                     std::to_string(needed) + " (of " +
                     std::to_string(hdr_.voxOffset + hdr_.dataBytes) +
                     "), but the gzip stream ends at byte " + std::to_string(position_) +
                     "; the file is damaged or incomplete");
  }

  GzHandle gz_;
  std::string path_;
  NiftiHeader hdr_;
  uint64_t position_;  // uncompressed bytes read so far
  std::vector<unsigned char> scratch_;
};

std::unique_ptr<VolumeSource> openNiiGz(const std::string& path) {
  // gzopen does not tell why it failed, but open() does: ask it first.
  {
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0)
      throw IoError("cannot open " + path + ": " + std::strerror(errno) + "; check the path");
    ::close(fd);
  }
  GzHandle gz(gzopen(path.c_str(), "rb"));
  if (!gz) throw IoError("cannot open " + path + ": " + std::strerror(errno));
  gzbuffer(gz.get(), 256 * 1024);

  unsigned char header[kHeaderBytes];
  const uint64_t got = gzReadFully(gz.get(), header, kHeaderBytes, path);
  if (got < kHeaderBytes)
    throw InputError(path + " is truncated: it holds " + std::to_string(got) +
                     " bytes, too short for a NIfTI-1 header (348 bytes)");
  const NiftiHeader hdr = parseHeader(header, path);
  return std::make_unique<GzSource>(std::move(gz), path, hdr, kHeaderBytes);
}

bool hasGzSuffix(const std::string& path) {
  if (path.size() < 3) return false;
  std::string tail = path.substr(path.size() - 3);
  std::transform(tail.begin(), tail.end(), tail.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return tail == ".gz";
}

}  // namespace

std::unique_ptr<VolumeSource> openNiftiVolume(const std::string& path) {
  return hasGzSuffix(path) ? openNiiGz(path) : openNii(path);
}

}  // namespace octvol
