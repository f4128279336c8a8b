// NIfTI-1, NIfTI-2 and Analyze 7.5, read without libnifti: single files (.nii,
// .nii.gz) and header/image pairs (x.hdr + x.img, either of them gzip-compressed).
//
// The headers are parsed here field by field (offsets from nifti1.h, which keeps
// Analyze 7.5's 348-byte layout, and nifti2.h, whose 540-byte header widens dims and
// vox_offset to 64 bits and the real fields to doubles), in either byte order. Both
// versions are read into one set of values (HeaderValues) that the checks and the
// world transform work on. Whether a file is compressed is read from its first two
// bytes (gzip's 1f 8b), never from its name. Plain voxels read like a raw file with a
// header (the shared pread() reader); compressed ones are one gzip stream read
// forward, so slabs that arrive in increasing z cost one pass, and a step back
// rewinds and skips again.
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
#include <glm/gtc/quaternion.hpp>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>
#include <optional>
#include <vector>

#include "format/error.h"
#include "format/voxel_type.h"
#include "lib/volume/volume_source.h"

namespace octvol {

namespace {

constexpr size_t kHeaderBytes = 348;        // sizeof(nifti_1_header)
constexpr size_t kNifti2HeaderBytes = 540;  // sizeof(nifti_2_header)
// Deflate emits at least one bit per 258-byte match, so no gzip stream inflates to
// more than ~1032 times its size; 1040 plus a little keeps a margin.
constexpr double kMaxInflation = 1040;

// ---- Header fields ----

// Reads the header's fields at their offsets, swapping for files of the other order.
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
  int64_t i64(size_t offset) const { return int64_t(u64(offset)); }
  float f32(size_t offset) const {
    const uint32_t v = u32(offset);
    float f;
    std::memcpy(&f, &v, 4);
    return f;
  }
  double f64(size_t offset) const {
    const uint64_t v = u64(offset);
    double d;
    std::memcpy(&d, &v, 8);
    return d;
  }
  uint8_t u8(size_t offset) const { return bytes_[offset]; }

 private:
  uint32_t u32(size_t offset) const {
    uint32_t v;
    std::memcpy(&v, bytes_ + offset, 4);
    return swap_ ? __builtin_bswap32(v) : v;
  }
  uint64_t u64(size_t offset) const {
    uint64_t v;
    std::memcpy(&v, bytes_ + offset, 8);
    return swap_ ? __builtin_bswap64(v) : v;
  }
  const unsigned char* bytes_;
  bool swap_;
};

// Offsets in nifti_1_header (nifti1.h).
namespace n1 {
constexpr size_t kDim = 40;            // short dim[8]
constexpr size_t kIntentCode = 68;     // short
constexpr size_t kDatatype = 70;       // short
constexpr size_t kPixdim = 76;         // float pixdim[8]; pixdim[0] is qfac
constexpr size_t kVoxOffset = 108;     // float
constexpr size_t kSclSlope = 112;      // float
constexpr size_t kSclInter = 116;      // float
constexpr size_t kXyztUnits = 123;     // char
constexpr size_t kQformCode = 252;     // short
constexpr size_t kSformCode = 254;     // short
constexpr size_t kQuaternB = 256;      // float quatern_b, c, d, qoffset_x, y, z
constexpr size_t kSrowX = 280;         // float srow_x[4], srow_y[4], srow_z[4]
constexpr size_t kMagic = 344;         // char magic[4]
constexpr double kMinVoxOffset = 352;  // header + the 4-byte extension flag
}  // namespace n1

// Offsets in nifti_2_header (nifti2.h).
namespace n2 {
constexpr size_t kMagic = 4;           // char magic[8]: "n+2\0" or "ni2\0", then \r\n\032\n
constexpr size_t kDatatype = 12;       // int16
constexpr size_t kDim = 16;            // int64 dim[8]
constexpr size_t kPixdim = 104;        // double pixdim[8]
constexpr size_t kVoxOffset = 168;     // int64
constexpr size_t kSclSlope = 176;      // double
constexpr size_t kSclInter = 184;      // double
constexpr size_t kQformCode = 344;     // int32
constexpr size_t kSformCode = 348;     // int32
constexpr size_t kQuaternB = 352;      // double quatern_b, c, d, qoffset_x, y, z
constexpr size_t kSrowX = 400;         // double srow_x[4], srow_y[4], srow_z[4]
constexpr size_t kXyztUnits = 500;     // int32
constexpr size_t kIntentCode = 504;    // int32
constexpr double kMinVoxOffset = 544;  // header + the 4-byte extension flag
}  // namespace n2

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
  std::snprintf(text, sizeof text, "%.9g", v);
  return text;
}

// Which header a file starts with and in which byte order, from sizeof_hdr (348 or
// 540, as written or byte-swapped); 0 when it is neither.
struct HeaderVersion {
  int version = 0;  // 1 (NIfTI-1 or Analyze 7.5) or 2
  bool swap = false;
  size_t bytes() const { return version == 2 ? kNifti2HeaderBytes : kHeaderBytes; }
};

HeaderVersion headerVersion(const unsigned char* h) {
  uint32_t size;
  std::memcpy(&size, h, 4);
  for (const bool swap : {false, true}) {
    const uint32_t v = swap ? __builtin_bswap32(size) : size;
    if (v == kHeaderBytes) return {1, swap};
    if (v == kNifti2HeaderBytes) return {2, swap};
  }
  return {};
}

// The fields this reader uses, from either version, in NIfTI-2's wider types.
struct HeaderValues {
  int64_t dim[8] = {};
  int datatype = 0;
  double pixdim[8] = {};
  double voxOffset = 0;
  double sclSlope = 0, sclInter = 0;
  int qformCode = 0, sformCode = 0;
  int intentCode = 0;
  double quatern[3] = {};  // b, c, d
  double qoffset[3] = {};
  double srow[3][4] = {};
  int xyztUnits = 0;
};

HeaderValues readValues(const HeaderFields& f, int version) {
  HeaderValues v;
  if (version == 1) {
    for (size_t i = 0; i < 8; ++i) v.dim[i] = f.i16(n1::kDim + 2 * i);
    v.datatype = f.i16(n1::kDatatype);
    for (size_t i = 0; i < 8; ++i) v.pixdim[i] = f.f32(n1::kPixdim + 4 * i);
    v.voxOffset = f.f32(n1::kVoxOffset);
    v.sclSlope = f.f32(n1::kSclSlope);
    v.sclInter = f.f32(n1::kSclInter);
    v.qformCode = f.i16(n1::kQformCode);
    v.sformCode = f.i16(n1::kSformCode);
    for (size_t i = 0; i < 3; ++i) v.quatern[i] = f.f32(n1::kQuaternB + 4 * i);
    for (size_t i = 0; i < 3; ++i) v.qoffset[i] = f.f32(n1::kQuaternB + 12 + 4 * i);
    for (size_t r = 0; r < 3; ++r)
      for (size_t c = 0; c < 4; ++c) v.srow[r][c] = f.f32(n1::kSrowX + 16 * r + 4 * c);
    v.xyztUnits = f.u8(n1::kXyztUnits);
    v.intentCode = f.i16(n1::kIntentCode);
  } else {
    for (size_t i = 0; i < 8; ++i) v.dim[i] = f.i64(n2::kDim + 8 * i);
    v.datatype = f.i16(n2::kDatatype);
    for (size_t i = 0; i < 8; ++i) v.pixdim[i] = f.f64(n2::kPixdim + 8 * i);
    // Exact up to 2^53; a larger offset is past the end of any file and refused so.
    v.voxOffset = double(f.i64(n2::kVoxOffset));
    v.sclSlope = f.f64(n2::kSclSlope);
    v.sclInter = f.f64(n2::kSclInter);
    v.qformCode = f.i32(n2::kQformCode);
    v.sformCode = f.i32(n2::kSformCode);
    for (size_t i = 0; i < 3; ++i) v.quatern[i] = f.f64(n2::kQuaternB + 8 * i);
    for (size_t i = 0; i < 3; ++i) v.qoffset[i] = f.f64(n2::kQuaternB + 24 + 8 * i);
    for (size_t r = 0; r < 3; ++r)
      for (size_t c = 0; c < 4; ++c) v.srow[r][c] = f.f64(n2::kSrowX + 32 * r + 8 * c);
    v.xyztUnits = f.i32(n2::kXyztUnits);
    v.intentCode = f.i32(n2::kIntentCode);
  }
  return v;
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

// ---- World transform ----

// The NIfTI world transform (nifti1.h, "3D IMAGE (VOLUME) ORIENTATION AND LOCATION IN
// SPACE"): method 3, the sform, when sform_code > 0; else method 2, the qform, when
// qform_code > 0; else none (method 1, the pixdim diagonal, is the format's default).
// NIfTI's world is already RAS+ with voxel centres at integer indices, as
// VolumeInfo::affine wants. A transform the header selects but whose fields are NaN
// or infinite, or whose 3x3 part is singular, is refused rather than skipped: the
// file says where it lies and that cannot be read, so building it without would
// silently misplace it; --spacing ignores the header's geometry and builds without.
std::string transformProblem(const glm::dmat4& m) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 3; ++r)
      if (!std::isfinite(m[c][r])) return "has a NaN or infinite entry";
  const glm::dmat3 linear(m);
  const double scale = glm::length(linear[0]) * glm::length(linear[1]) * glm::length(linear[2]);
  const double det = glm::determinant(linear);
  if (!(std::abs(det) > 1e-12 * scale) || !std::isfinite(det))
    return "maps the voxels onto a plane, a line or a point (its 3x3 part is singular)";
  return {};
}

// The qform: the rotation from quaternion (b, c, d) with a = sqrt(1 - b^2 - c^2 - d^2),
// then pixdim[1..3] as the voxel size, the third axis negated when qfac (pixdim[0]) is
// negative, then the offset. As nifti1_io does, a quaternion with b^2 + c^2 + d^2 >= 1
// is taken as a 180-degree rotation (a = 0, (b, c, d) normalised).
glm::dmat4 qformAffine(const HeaderValues& v, const glm::dvec3& voxelSize) {
  double b = v.quatern[0], c = v.quatern[1], d = v.quatern[2];
  double a = 1.0 - (b * b + c * c + d * d);
  if (a < 1e-7) {
    const double norm = std::sqrt(b * b + c * c + d * d);
    b /= norm, c /= norm, d /= norm;
    a = 0;
  } else {
    a = std::sqrt(a);
  }
  // nifti1.h's R is the rotation matrix of the unit quaternion (a, b, c, d).
  const glm::dmat3 rotation = glm::mat3_cast(glm::dquat(a, b, c, d));
  const double qfac = v.pixdim[0] < 0 ? -1.0 : 1.0;
  glm::dmat4 m(1.0);
  m[0] = glm::dvec4(rotation[0] * voxelSize.x, 0);
  m[1] = glm::dvec4(rotation[1] * voxelSize.y, 0);
  m[2] = glm::dvec4(rotation[2] * (voxelSize.z * qfac), 0);
  m[3] = glm::dvec4(v.qoffset[0], v.qoffset[1], v.qoffset[2], 1);
  return m;
}

void fillWorld(const HeaderValues& v, const std::string& path, VolumeInfo& info) {
  // xyzt_units: the low 3 bits are the space unit; 4..7 are not defined.
  switch (v.xyztUnits & 7) {
    case 1:
      info.spaceUnit = SpaceUnit::kMetre;
      break;
    case 2:
      info.spaceUnit = SpaceUnit::kMillimetre;
      break;
    case 3:
      info.spaceUnit = SpaceUnit::kMicrometre;
      break;
    default:
      info.spaceUnit = SpaceUnit::kUnknown;
  }

  glm::dmat4 m(1.0);
  std::string what;
  if (v.sformCode > 0) {
    // srow_x, srow_y, srow_z are the rows of the transform.
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) m[c][r] = v.srow[r][c];
    info.affineSource = "sform";
    what = "sform_code is " + std::to_string(v.sformCode) + " but srow_x/y/z";
  } else if (v.qformCode > 0) {
    for (int i = 0; i < 3; ++i)
      if (!std::isfinite(v.quatern[i]) || !std::isfinite(v.qoffset[i]))
        throw InputError(path + ": qform_code is " + std::to_string(v.qformCode) +
                         " but quatern_b/c/d or qoffset_x/y/z is NaN or infinite; the header "
                         "is damaged (pass --spacing to build without its orientation)");
    m = qformAffine(v, info.spacing);
    info.affineSource = "qform";
    what = "qform_code is " + std::to_string(v.qformCode) + " but the quaternion and pixdim";
  } else {
    return;
  }
  if (const std::string why = transformProblem(m); !why.empty())
    throw InputError(path + ": " + what + " give a transform that " + why +
                     "; the header is damaged (pass --spacing to build without its "
                     "orientation)");
  info.affine = m;
}

// ---- Parsing ----

// `pair`: the header came from an x.hdr (its voxels in x.img), not a single file.
// `h` holds ver.bytes() bytes.
NiftiHeader parseHeader(const unsigned char* h, const HeaderVersion& ver, const std::string& path,
                        bool pair, const std::optional<glm::dvec3>& spacing) {
  NiftiHeader out;
  out.order = ver.swap ? ByteOrder::kBig : ByteOrder::kLittle;
  const HeaderFields f(h, ver.swap);
  const std::string name = ver.version == 2 ? "NIfTI-2" : "NIfTI-1";

  const unsigned char* magic = h + (ver.version == 2 ? n2::kMagic : n1::kMagic);
  const char* singleMagic = ver.version == 2 ? "n+2" : "n+1";
  const char* pairMagic = ver.version == 2 ? "ni2" : "ni1";
  const std::string fileName = std::filesystem::path(path).filename().string();
  if (std::memcmp(magic, singleMagic, 4) == 0) {
    if (pair)
      throw InputError(path + " is a single-file " + name + " (magic \"" + singleMagic +
                       "\"), not the header of a .hdr/.img pair; give it as the input itself, "
                       "renamed to .nii");
    out.kind = HeaderKind::kSingle;
    out.info.format = name;
  } else if (std::memcmp(magic, pairMagic, 4) == 0) {
    if (!pair)
      throw InputError(path + " is the header of a " + name + " .hdr/.img pair (magic \"" +
                       pairMagic +
                       "\"), its voxels in a separate file; name it x.hdr next to its voxels "
                       "x.img and give either as the input");
    out.kind = HeaderKind::kPair;
    out.info.format = name + " pair";
  } else if (pair && ver.version == 1) {
    out.kind = HeaderKind::kAnalyze;  // Analyze 7.5 has no magic
    out.info.format = "Analyze 7.5";
  } else if (ver.version == 2) {
    throw InputError(path + " has a NIfTI-2 header size (540) but its magic is \"" +
                     magicText(magic) + "\", not \"n+2\" (single file) or \"ni2\" (.hdr/.img " +
                     "pair); the header is damaged or not NIfTI");
  } else {
    throw InputError(path + " is not a single-file NIfTI-1 volume: its magic is \"" +
                     magicText(magic) +
                     "\", not \"n+1\"; an Analyze 7.5 header must be named x.hdr, next to its "
                     "voxels x.img");
  }
  // NIfTI-2's magic goes on with \r\n\032\n, which a transfer in text mode changes;
  // all zeros (some writers leave them) is accepted, as nibabel does.
  if (ver.version == 2) {
    static const unsigned char kEol[4] = {'\r', '\n', 0x1a, '\n'};
    static const unsigned char kZeros[4] = {0, 0, 0, 0};
    if (std::memcmp(magic + 4, kEol, 4) != 0 && std::memcmp(magic + 4, kZeros, 4) != 0)
      throw InputError(path + ": the NIfTI-2 magic's check bytes are \"" + magicText(magic + 4) +
                       "\", not \"\\r\\n\\x1a\\n\": the file was altered by a text-mode "
                       "transfer (line endings converted); copy it again in binary mode");
  }

  const HeaderValues v = readValues(f, ver.version);
  switch (v.datatype) {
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
    // Types the format does not store: delivered as they are, for openVolume() to
    // convert (see WideType); `type` stays at its default until then.
    case 8:
      out.info.wide = WideType::kInt32;
      break;
    case 768:
      out.info.wide = WideType::kUInt32;
      break;
    case 64:
      out.info.wide = WideType::kFloat64;
      break;
    default: {
      const char* typeName = datatypeName(v.datatype);
      throw InputError(path + ": NIfTI datatype " + std::to_string(v.datatype) +
                       (typeName ? std::string(" (") + typeName + ")" : std::string(" (unknown)")) +
                       " is not supported; the supported ones are 2 (uint8), 4 (int16), "
                       "8 (int32), 16 (float32), 64 (float64), 512 (uint16) and 768 (uint32); "
                       "convert the volume to one of them");
    }
  }

  // A 3D volume, possibly written as 4D/5D with single time points and components.
  const int64_t rank = v.dim[0];
  if (rank < 3 || rank > 7)
    throw InputError(path + ": dim[0] is " + std::to_string(rank) +
                     "; a volume needs 3 dimensions (or more with the extra ones of size 1)");
  for (int i = 1; i <= rank; ++i) {
    const int64_t d = v.dim[i];
    if (i <= 3 && d < 1)
      throw InputError(path + ": dim[" + std::to_string(i) + "] is " + std::to_string(d) +
                       "; every axis needs at least one voxel");
    if (i <= 3 && d > int64_t(UINT32_MAX))
      throw InputError(path + ": dim[" + std::to_string(i) + "] is " + std::to_string(d) +
                       ", beyond the format's limit of 2^31 voxels per axis");
    if (i > 3 && d != 1)
      throw InputError(path + ": dim[" + std::to_string(i) + "] is " + std::to_string(d) +
                       "; only 3D volumes are supported (extract one volume, e.g. with fslroi)");
  }
  out.info.dims = glm::u32vec3(uint32_t(v.dim[1]), uint32_t(v.dim[2]), uint32_t(v.dim[3]));
  validateDims(out.info.dims, out.info.type, path);
  if (__builtin_mul_overflow(out.info.voxelCount(), uint64_t(out.info.sampleBytes()),
                             &out.dataBytes))
    throw InputError(path + ": its dims come to more than 2^64 bytes of voxels; check dim[1..3]");

  // Single files need room for the header and extension flag; a pair's .img starts
  // with voxels (vox_offset 0) unless the header says otherwise.
  const double minOffset = out.kind != HeaderKind::kSingle ? 0
                           : ver.version == 2              ? n2::kMinVoxOffset
                                                           : n1::kMinVoxOffset;
  if (!(v.voxOffset >= minOffset) || !std::isfinite(v.voxOffset) ||
      v.voxOffset != std::floor(v.voxOffset))
    throw InputError(
        path + ": vox_offset is " + floatText(v.voxOffset) + "; " +
        (out.kind == HeaderKind::kSingle
             ? "a single-file " + name + " needs a whole number of at least " + floatText(minOffset)
             : std::string("the offset of the voxels in the .img must be a whole "
                           "number >= 0")));
  out.voxOffset = v.voxOffset;

  if (spacing) {
    // The user's spacing, checked by openVolume. It replaces the header's geometry
    // whole: a sform or qform states the voxel size too, so keeping it would give
    // a world that disagrees with the spacing asked for; the affine stays unset.
    out.info.spacing = *spacing;
  } else {
    // A negative pixdim is a flipped axis; its size is the spacing. Zero, NaN, Inf or
    // an absurd size is refused here, where --spacing can fix it, rather than turned
    // into 1 or left for the renderer to trip over.
    const glm::dvec3 pixdim(v.pixdim[1], v.pixdim[2], v.pixdim[3]);
    out.info.spacing = glm::abs(pixdim);
    if (const std::string why = spacingProblem(out.info.spacing, out.info.dims); !why.empty())
      throw InputError(path + ": pixdim[1..3] (" + floatText(pixdim.x) + ", " +
                       floatText(pixdim.y) + ", " + floatText(pixdim.z) + ") cannot be the voxel " +
                       "spacing: " + why + "; pass --spacing X,Y,Z with the real spacing");
    if (out.kind != HeaderKind::kAnalyze) fillWorld(v, path, out.info);
  }

  // A zero or NaN slope means "no scaling" (nifti1.h), which takes the intercept too.
  if (std::isfinite(v.sclSlope) && v.sclSlope != 0) {
    out.info.sclSlope = v.sclSlope;
    out.info.sclInter = std::isfinite(v.sclInter) ? v.sclInter : 0.0;
  }

  // NIFTI_INTENT_LABEL (1002): the values are indices of labels (atlases such as aal
  // say so). Only integer voxels can be; a float volume's intent is left unread.
  constexpr int kIntentLabel = 1002;
  out.info.labels = v.intentCode == kIntentLabel && out.info.wide != WideType::kFloat64 &&
                    out.info.type != VoxelType::kFloat32;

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
    return volume_detail::preadUpTo(fd, path, dst, n, offset);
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
  const std::string dims =
      std::to_string(hdr.info.dims.x) + "x" + std::to_string(hdr.info.dims.y) + "x" +
      std::to_string(hdr.info.dims.z) + " " +
      (hdr.info.wide != WideType::kNone ? wideTypeName(hdr.info.wide)
                                        : format::voxelTypeName(hdr.info.type));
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
                               hdr_.info.sampleBytes(), hdr_.order);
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
                     " is the voxels of an Analyze 7.5 / NIfTI .hdr/.img pair, but its "
                     "header " +
                     headerPath +
                     " is missing; put it beside the .img (or, if this is a headerless raw "
                     "volume, pass --dims and --type)");
  }
  const InputFile header(headerPath);

  // Up to a NIfTI-2 header's size; sizeof_hdr then says how much of it is header.
  unsigned char bytes[kNifti2HeaderBytes];
  GzHandle gz;
  uint64_t got = 0;
  auto readHeader = [&](size_t want) {
    if (header.gzip) {
      if (!gz) gz = openGz(headerPath);
      got += gzReadFully(gz.get(), bytes + got, want - got, headerPath);
    } else {
      got = header.preadFully(bytes, want, 0);
    }
  };
  readHeader(kHeaderBytes);
  HeaderVersion ver = got >= 4 ? headerVersion(bytes) : HeaderVersion{};
  if (ver.version == 0) {
    if (got < kHeaderBytes)
      throw InputError(headerPath + (header.gzip ? " is truncated: it inflates to " : " has ") +
                       std::to_string(got) +
                       " bytes, too short for a NIfTI-1 header (348 bytes) or a NIfTI-2 one "
                       "(540 bytes)");
    uint32_t sizeofHdr;
    std::memcpy(&sizeofHdr, bytes, 4);
    throw InputError(headerPath + " is not a NIfTI file: its header size field is " +
                     std::to_string(sizeofHdr) + ", not 348 (NIfTI-1, Analyze 7.5) or 540 " +
                     "(NIfTI-2), in either byte order");
  }
  if (ver.version == 2 && got == kHeaderBytes) readHeader(kNifti2HeaderBytes);
  if (got < ver.bytes())
    throw InputError(headerPath + (header.gzip ? " is truncated: it inflates to " : " has ") +
                     std::to_string(got) + " bytes, too short for a " +
                     (ver.version == 2 ? "NIfTI-2 header (540" : "NIfTI-1 header (348") +
                     " bytes)");
  const NiftiHeader hdr = parseHeader(bytes, ver, headerPath, pair, spacing);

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
