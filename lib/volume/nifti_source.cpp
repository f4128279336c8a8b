// NIfTI-1 and Analyze 7.5, read without libnifti: single files (.nii, .nii.gz) and
// header/image pairs (x.hdr + x.img, either of them gzip-compressed).
//
// The 348-byte header is parsed here field by field (offsets from nifti1.h, which
// keeps Analyze 7.5's layout), in either byte order. Whether a file is compressed is
// read from its first two bytes (gzip's 1f 8b), never from its name. Plain voxels read
// like a raw file with a header (the shared pread() reader); compressed ones are one
// gzip stream read forward, so slabs that arrive in increasing z cost one pass, and a
// step back rewinds and skips again.
#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <zlib.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <glm/common.hpp>
#include <optional>
#include <vector>

#include "format/error.h"
#include "format/voxel_type.h"
#include "lib/volume/volume_source.h"

namespace octvol {

namespace {

constexpr size_t kHeaderBytes = 348;  // sizeof(nifti_1_header)
constexpr size_t kNifti2HeaderBytes = 540;
constexpr double kMinVoxOffset = 352;  // header + the 4-byte extension flag
// Deflate emits at least one bit per 258-byte match, so no gzip stream inflates to
// more than ~1032 times its size; 1040 plus a little keeps a margin.
constexpr double kMaxInflation = 1040;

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

std::string floatText(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

// What the header is: where its voxels are follows from it.
enum class HeaderKind { kSingle, kPair, kAnalyze };

struct NiftiHeader {
  VolumeInfo info;
  ByteOrder order = ByteOrder::kLittle;
  HeaderKind kind = HeaderKind::kSingle;
  double voxOffset = 0;  // as the header says; checked against the file by the opener
  uint64_t dataBytes = 0;
};

// `pair`: the header came from an x.hdr (its voxels in x.img), not a single file.
NiftiHeader parseHeader(const unsigned char* h, const std::string& path, bool pair,
                        const std::optional<glm::dvec3>& spacing) {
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
  const std::string fileName = std::filesystem::path(path).filename().string();
  if (std::memcmp(magic, "n+1\0", 4) == 0) {
    if (pair)
      throw InputError(path +
                       " is a single-file NIfTI-1 (magic \"n+1\"), not the header of a "
                       ".hdr/.img pair; give it as the input itself, renamed to .nii");
    out.kind = HeaderKind::kSingle;
    out.info.format = "NIfTI-1";
  } else if (std::memcmp(magic, "ni1\0", 4) == 0) {
    if (!pair)
      throw InputError(path +
                       " is the header of a NIfTI-1 .hdr/.img pair (magic \"ni1\"), its voxels "
                       "in a separate file; name it x.hdr next to its voxels x.img and give "
                       "either as the input");
    out.kind = HeaderKind::kPair;
    out.info.format = "NIfTI-1 pair";
  } else if (pair) {
    out.kind = HeaderKind::kAnalyze;  // Analyze 7.5 has no magic
    out.info.format = "Analyze 7.5";
  } else {
    throw InputError(path + " is not a single-file NIfTI-1 volume: its magic is \"" +
                     magicText(magic) +
                     "\", not \"n+1\"; an Analyze 7.5 header must be named x.hdr, next to its "
                     "voxels x.img");
  }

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

  // Single files need room for the header and extension flag; a pair's .img starts
  // with voxels (vox_offset 0) unless the header says otherwise.
  const float voxOffset = f.f32(kVoxOffset);
  const double minOffset = out.kind == HeaderKind::kSingle ? kMinVoxOffset : 0;
  if (!(voxOffset >= minOffset) || !std::isfinite(voxOffset) || voxOffset != std::floor(voxOffset))
    throw InputError(path + ": vox_offset is " + floatText(voxOffset) + "; " +
                     (out.kind == HeaderKind::kSingle
                          ? "a single-file NIfTI-1 needs a whole number of at least 352"
                          : "the offset of the voxels in the .img must be a whole number >= 0"));
  out.voxOffset = voxOffset;

  if (spacing) {
    out.info.spacing = *spacing;  // the user's, checked by openVolume
  } else {
    // A negative pixdim is a flipped axis; its size is the spacing. Zero, NaN, Inf or
    // an absurd size is refused here, where --spacing can fix it, rather than turned
    // into 1 or left for the renderer to trip over.
    const glm::dvec3 pixdim(f.f32(kPixdim + 4), f.f32(kPixdim + 8), f.f32(kPixdim + 12));
    out.info.spacing = glm::abs(pixdim);
    if (const std::string why = spacingProblem(out.info.spacing, out.info.dims); !why.empty())
      throw InputError(path + ": pixdim[1..3] (" + floatText(pixdim.x) + ", " +
                       floatText(pixdim.y) + ", " + floatText(pixdim.z) + ") cannot be the voxel " +
                       "spacing: " + why + "; pass --spacing X,Y,Z with the real spacing");
  }

  // A zero or NaN slope means "no scaling" (nifti1.h), which takes the intercept too.
  const float slope = f.f32(kSclSlope);
  const float inter = f.f32(kSclInter);
  if (std::isfinite(slope) && slope != 0) {
    out.info.sclSlope = slope;
    out.info.sclInter = std::isfinite(inter) ? double(inter) : 0.0;
  }

  out.info.description = out.info.format + " " + fileName;
  return out;
}

bool hasGzSuffix(const std::string& path) {
  if (path.size() < 3) return false;
  std::string tail = path.substr(path.size() - 3);
  std::transform(tail.begin(), tail.end(), tail.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return tail == ".gz";
}

// ---- Files ----

// An input file, open, with its size and whether it is gzip-compressed (by content).
struct InputFile {
  std::string path;
  int fd = -1;
  uint64_t bytes = 0;
  bool gzip = false;

  explicit InputFile(const std::string& p) : path(p) {
    fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0)
      throw IoError("cannot open " + path + ": " + std::strerror(errno) + "; check the path");
    struct stat st {};
    if (::fstat(fd, &st) != 0) throw IoError("cannot stat " + path + ": " + std::strerror(errno));
    if (!S_ISREG(st.st_mode)) throw InputError(path + " is not a regular file");
    bytes = uint64_t(st.st_size);
    unsigned char magic[2] = {0, 0};
    gzip = preadFully(magic, 2, 0) == 2 && magic[0] == 0x1f && magic[1] == 0x8b;
  }
  ~InputFile() { ::close(fd); }
  InputFile(const InputFile&) = delete;
  InputFile& operator=(const InputFile&) = delete;

  // At most `n` bytes from `offset`; fewer only at the end of the file.
  size_t preadFully(unsigned char* dst, size_t n, uint64_t offset) const {
    size_t got = 0;
    while (got < n) {
      const ssize_t r = ::pread(fd, dst + got, n - got, off_t(offset + got));
      if (r < 0 && errno == EINTR) continue;
      if (r < 0) throw IoError("cannot read " + path + ": " + std::strerror(errno));
      if (r == 0) break;
      got += size_t(r);
    }
    return got;
  }

  // The most uncompressed bytes the file can hold.
  double maxBytes() const { return gzip ? double(bytes) * kMaxInflation : double(bytes); }
};

struct GzCloser {
  void operator()(gzFile_s* gz) const { gzclose(gz); }
};
using GzHandle = std::unique_ptr<gzFile_s, GzCloser>;

GzHandle openGz(const std::string& path) {
  GzHandle gz(gzopen(path.c_str(), "rb"));
  if (!gz) throw IoError("cannot open " + path + ": " + std::strerror(errno));
  gzbuffer(gz.get(), 256 * 1024);
  return gz;
}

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

std::string sizeText(const InputFile& f) {
  return f.gzip ? std::to_string(f.bytes) + " gzip-compressed bytes, which inflate to at most " +
                      floatText(f.maxBytes())
                : std::to_string(f.bytes) + " bytes";
}

// Checks that the voxels the header promises can be in `image` (the file, or for a
// gzip file the most it can inflate to), before anything the size of the volume is
// allocated: a damaged header claiming huge dims is a truncated file, not "out of
// memory". Returns vox_offset as a byte offset.
uint64_t checkImageSize(const InputFile& image, const NiftiHeader& hdr) {
  const std::string dims = std::to_string(hdr.info.dims.x) + "x" + std::to_string(hdr.info.dims.y) +
                           "x" + std::to_string(hdr.info.dims.z) + " " +
                           format::voxelTypeName(hdr.info.type);
  if (hdr.voxOffset > image.maxBytes())
    throw InputError(image.path + ": vox_offset " + floatText(hdr.voxOffset) +
                     " points past the end of the file (" + sizeText(image) +
                     "); the header is damaged");
  const auto offset = uint64_t(hdr.voxOffset);
  const double needed = double(offset) + double(hdr.dataBytes);
  if (needed > image.maxBytes())
    throw InputError(image.path + " is truncated: the header promises " +
                     std::to_string(hdr.dataBytes) + " bytes of voxels (" + dims + ") from byte " +
                     std::to_string(offset) + ", so expected at least " + floatText(needed) +
                     (image.gzip ? " uncompressed" : "") + " bytes, found " +
                     (image.gzip ? "at most " + floatText(image.maxBytes()) + " (" +
                                       std::to_string(image.bytes) + " gzip-compressed bytes)"
                                 : std::to_string(image.bytes)) +
                     "; the file is incomplete or its dims are wrong");
  // A file holding a slice or more beyond the voxels was almost surely written with
  // other dims than the header states (smaller padding is tolerated). Gzip streams
  // are checked when their end is read.
  if (!image.gzip && image.bytes - offset - hdr.dataBytes >= hdr.info.sliceBytes())
    throw InputError(image.path + " holds " + std::to_string(image.bytes - offset - hdr.dataBytes) +
                     " bytes after the voxels its header describes (" + dims + " from byte " +
                     std::to_string(offset) +
                     "): the header's dims or datatype do not match the data; fix dim[] and "
                     "datatype in the header");
  return offset;
}

// ---- Gzip-compressed voxels ----

class GzSource final : public VolumeSource {
 public:
  GzSource(GzHandle gz, const std::string& path, const NiftiHeader& hdr, uint64_t voxOffset,
           uint64_t position)
      : gz_(std::move(gz)), path_(path), hdr_(hdr), voxOffset_(voxOffset), position_(position) {}

  const VolumeInfo& info() const override { return hdr_.info; }

  void readSlab(uint32_t z0, uint32_t nz, void* dst) override {
    OCTVOL_CHECK(uint64_t(z0) + nz <= hdr_.info.dims.z);
    const uint64_t start = voxOffset_ + uint64_t(z0) * hdr_.info.sliceBytes();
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
    if (z0 + nz == hdr_.info.dims.z && !endChecked_) checkEnd();
    volume_detail::toHostOrder(dst, uint64_t(nz) * hdr_.info.dims.x * hdr_.info.dims.y,
                               hdr_.info.type, hdr_.order);
  }

 private:
  [[noreturn]] void throwTruncated(uint64_t needed) const {
    if (position_ < voxOffset_)
      throw InputError(path_ + ": vox_offset " + std::to_string(voxOffset_) +
                       " points past the end of the file (the gzip stream ends after " +
                       std::to_string(position_) + " uncompressed bytes); the header is damaged");
    throw InputError(path_ + " is truncated: the header promises " +
                     std::to_string(hdr_.dataBytes) + " bytes of voxels from byte " +
                     std::to_string(voxOffset_) + " (uncompressed byte " + std::to_string(needed) +
                     " was needed), but the gzip stream ends after " + std::to_string(position_) +
                     " bytes; the file is damaged or incomplete");
  }

  // As for plain files: a slice or more after the voxels means the dims are wrong.
  void checkEnd() {
    endChecked_ = true;
    const uint64_t slice = hdr_.info.sliceBytes();
    scratch_.resize(std::max<size_t>(scratch_.size(), size_t(std::min<uint64_t>(slice, 1 << 20))));
    uint64_t extra = 0;
    while (extra < slice) {
      const uint64_t want = std::min<uint64_t>(slice - extra, scratch_.size());
      const uint64_t got = gzReadFully(gz_.get(), scratch_.data(), want, path_);
      extra += got;
      if (got < want) break;
    }
    position_ += extra;
    if (extra >= slice)
      throw InputError(path_ + " holds at least a slice (" + std::to_string(slice) +
                       " bytes) more than the voxels its header describes: the header's dims "
                       "or datatype do not match the data; fix dim[] and datatype in the header");
  }

  GzHandle gz_;
  std::string path_;
  NiftiHeader hdr_;
  uint64_t voxOffset_;
  uint64_t position_;  // uncompressed bytes read so far
  bool endChecked_ = false;
  std::vector<unsigned char> scratch_;
};

// ---- Opening ----

bool endsWithNoCase(const std::string& s, const char* suffix) {
  const size_t n = std::strlen(suffix);
  if (s.size() < n) return false;
  for (size_t i = 0; i < n; ++i)
    if (std::tolower(static_cast<unsigned char>(s[s.size() - n + i])) != suffix[i]) return false;
  return true;
}

}  // namespace

std::unique_ptr<VolumeSource> openNiftiVolume(const std::string& path,
                                              const std::optional<glm::dvec3>& spacing) {
  std::string base = path;
  if (hasGzSuffix(base)) base.resize(base.size() - 3);
  const bool givenHeader = endsWithNoCase(base, ".hdr");
  const bool givenImage = endsWithNoCase(base, ".img");
  const bool pair = givenHeader || givenImage;
  const std::string headerPath = givenImage ? volume_detail::pairPartner(path, false) : path;

  if (givenImage && !std::filesystem::exists(headerPath)) {
    InputFile image(path);  // a missing x.img itself is reported first
    throw InputError(path +
                     " is the voxels of an Analyze 7.5 / NIfTI-1 .hdr/.img pair, but its "
                     "header " +
                     headerPath +
                     " is missing; put it beside the .img (or, if this is a headerless raw "
                     "volume, pass --dims and --type)");
  }
  const InputFile header(headerPath);

  unsigned char bytes[kHeaderBytes];
  GzHandle gz;
  uint64_t got = 0;
  if (header.gzip) {
    gz = openGz(headerPath);
    got = gzReadFully(gz.get(), bytes, kHeaderBytes, headerPath);
  } else {
    got = header.preadFully(bytes, kHeaderBytes, 0);
  }
  if (got < kHeaderBytes)
    throw InputError(headerPath + (header.gzip ? " is truncated: it inflates to " : " has ") +
                     std::to_string(got) + " bytes, too short for a NIfTI-1 header (348 bytes)");
  const NiftiHeader hdr = parseHeader(bytes, headerPath, pair, spacing);

  if (!pair) {
    const uint64_t offset = checkImageSize(header, hdr);
    if (header.gzip) return std::make_unique<GzSource>(std::move(gz), path, hdr, offset, got);
    return volume_detail::openContiguousVolume(path, hdr.info, hdr.order, offset);
  }

  const std::string imagePath = givenImage ? path : volume_detail::pairPartner(path, true);
  if (!std::filesystem::exists(imagePath))
    throw InputError(headerPath + " is the header of an " + hdr.info.format +
                     " .hdr/.img pair, but its voxels " + imagePath +
                     " are missing; put the .img beside the .hdr");
  const InputFile image(imagePath);
  const uint64_t offset = checkImageSize(image, hdr);
  if (image.gzip) return std::make_unique<GzSource>(openGz(imagePath), imagePath, hdr, offset, 0);
  return volume_detail::openContiguousVolume(imagePath, hdr.info, hdr.order, offset);
}

std::string volume_detail::pairPartner(const std::string& path, bool wantImage) {
  std::string base = path;
  if (hasGzSuffix(base)) base.resize(base.size() - 3);
  const std::string stem = base.substr(0, base.size() - 4);
  const bool upper = std::isupper(static_cast<unsigned char>(base.back()));
  const std::string ext = wantImage ? (upper ? ".IMG" : ".img") : (upper ? ".HDR" : ".hdr");
  for (const std::string& candidate : {stem + ext, stem + ext + (upper ? ".GZ" : ".gz")})
    if (std::filesystem::is_regular_file(candidate)) return candidate;
  return stem + ext;
}

}  // namespace octvol
