// Choosing a reader from the input's name, and the dimension checks they all share.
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
#include <glm/geometric.hpp>

#include "format/error.h"
#include "format/reader.h"
#include "format/voxel_type.h"
#include "lib/image/tiff_stack.h"
#include "lib/volume/volume_source.h"

namespace octvol {

namespace {

// The format stores dims and brick coordinates in signed-safe 32-bit fields.
constexpr uint64_t kMaxAxis = uint64_t(1) << 31;

std::string dimsText(const glm::u32vec3& d) {
  return std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z);
}

bool endsWith(std::string_view s, std::string_view suffix) {
  if (s.size() < suffix.size()) return false;
  // suffix is lower case; the name may not be.
  return std::equal(s.end() - suffix.size(), s.end(), suffix.begin(), [](char a, char b) {
    return std::tolower(static_cast<unsigned char>(a)) == b;
  });
}

bool isHdf5Name(std::string_view path) {
  return endsWith(path, ".h5") || endsWith(path, ".hdf5") || endsWith(path, ".hdf");
}

bool isFile(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISREG(st.st_mode);
}

bool isDirectory(const std::string& path) {
  struct stat st {};
  return ::stat(path.c_str(), &st) == 0 && S_ISDIR(st.st_mode);
}

std::string folderOf(const std::string& path) {
  const std::string parent = std::filesystem::path(path).parent_path().string();
  return parent.empty() ? "." : parent;
}

// A DICOM file has "DICM" after its 128-byte preamble.
bool looksLikeDicom(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC | O_NONBLOCK);
  if (fd < 0) return false;
  char magic[4] = {0, 0, 0, 0};
  const bool dicom = ::pread(fd, magic, 4, 128) == 4 && std::memcmp(magic, "DICM", 4) == 0;
  ::close(fd);
  return dicom;
}

// "file.h5:/group/data" -> ("file.h5", "/group/data"). Tries the last ":/" first, so a
// Windows-style or colon-bearing folder name still works, and only splits where the
// part before names an existing file or looks like an HDF5 file name.
bool splitHdf5Spec(const std::string& spec, std::string& file, std::string& dataset) {
  for (size_t pos = spec.rfind(":/"); pos != std::string::npos && pos > 0;
       pos = spec.rfind(":/", pos - 1)) {
    std::string prefix = spec.substr(0, pos);
    if (isHdf5Name(prefix) || isFile(prefix)) {
      file = std::move(prefix);
      dataset = spec.substr(pos + 1);
      return true;
    }
  }
  return false;
}

// The name without a final ".gz", for telling .nii/.hdr/.img apart.
std::string_view withoutGz(std::string_view path) {
  return endsWith(path, ".gz") ? path.substr(0, path.size() - 3) : path;
}

bool isNiftiName(std::string_view path) {
  const std::string_view p = withoutGz(path);
  return endsWith(p, ".nii") || endsWith(p, ".hdr") || endsWith(p, ".img");
}

bool isNrrdName(std::string_view path) {
  return endsWith(path, ".nrrd") || endsWith(path, ".nhdr");
}

// True when the file starts with an NRRD magic line ("NRRD000" and a digit).
bool looksLikeNrrd(const std::string& path) {
  if (!isFile(path)) return false;  // opening a FIFO would wait for a writer
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  char magic[8] = {};
  const bool nrrd = ::pread(fd, magic, 8, 0) == 8 && std::memcmp(magic, "NRRD000", 7) == 0 &&
                    std::isdigit(static_cast<unsigned char>(magic[7]));
  ::close(fd);
  return nrrd;
}

// x.img (or x.img.gz) next to an x.hdr: the image half of an Analyze/NIfTI pair.
bool hasPairHeader(const std::string& path) {
  return endsWith(withoutGz(path), ".img") && isFile(volume_detail::pairPartner(path, false));
}

bool isTiffName(std::string_view path) { return endsWith(path, ".tif") || endsWith(path, ".tiff"); }

// A folder holding .tif/.tiff files is a TIFF stack; any other folder a DICOM series.
bool holdsTiffFiles(const std::string& folder) {
  std::error_code ec;
  for (const auto& entry : std::filesystem::directory_iterator(folder, ec)) {
    const std::string name = entry.path().filename().string();
    if (isTiffName(name) && entry.is_regular_file(ec)) return true;
  }
  return false;
}

// A TIFF stack: a .tif/.tiff name (a file, or a series pattern), or a folder of slices.
bool isTiffSpec(const std::string& spec) {
  return isTiffName(spec) || (isDirectory(spec) && holdsTiffFiles(spec));
}

// True when the file starts with the TIFF or BigTIFF magic, in either byte order.
bool looksLikeTiff(const std::string& path) {
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  unsigned char m[4] = {0, 0, 0, 0};
  const bool got = ::pread(fd, m, 4, 0) == 4;
  ::close(fd);
  return got && ((m[0] == 'I' && m[1] == 'I' && (m[2] == 42 || m[2] == 43) && m[3] == 0) ||
                 (m[0] == 'M' && m[1] == 'M' && m[2] == 0 && (m[3] == 42 || m[3] == 43)));
}

// True when the file (plain or gzip-compressed) starts with a single-file NIfTI
// header: sizeof_hdr 348 in either byte order and the magic "n+1" (NIfTI-1), or
// sizeof_hdr 540 and the magic "n+2" (NIfTI-2).
bool looksLikeNifti(const std::string& path, bool& gzip) {
  gzip = false;
  const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) return false;
  unsigned char magic[2] = {0, 0};
  gzip = ::pread(fd, magic, 2, 0) == 2 && magic[0] == 0x1f && magic[1] == 0x8b;
  ::close(fd);
  gzFile gz = gzopen(path.c_str(), "rb");  // reads a plain file as it is
  if (!gz) return false;
  unsigned char h[540];
  const int got = gzread(gz, h, sizeof h);
  gzclose(gz);
  if (got < 348) return false;
  uint32_t size;
  std::memcpy(&size, h, 4);
  if (size == 348 || __builtin_bswap32(size) == 348) return std::memcmp(h + 344, "n+1\0", 4) == 0;
  if (size == 540 || __builtin_bswap32(size) == 540)
    return got == int(sizeof h) && std::memcmp(h + 4, "n+2\0", 4) == 0;
  return false;
}

// A flag that describes raw input, given with an input that describes itself, is
// refused: honouring it would mean ignoring the file's header, dropping it would
// build something other than what was asked.
void refuseRawFlags(const std::string& spec, const VolumeOverrides& given, const VolumeInfo& info) {
  auto refuse = [&](const char* flag, const std::string& what) {
    throw UsageError(std::string(flag) + " applies to raw input only: " + spec + " is " +
                     info.format + " and states its own " + what + "; drop " + flag +
                     " (--spacing is the one input flag that overrides such a file)");
  };
  if (given.dims) refuse("--dims", "dims (" + dimsText(info.dims) + ")");
  if (given.type || given.wideType)
    refuse("--type", std::string("voxel type (") +
                         (info.wide != WideType::kNone ? wideTypeName(info.wide)
                                                       : format::voxelTypeName(info.type)) +
                         ")");
  if (given.byteOrder) refuse("--endian", "byte order");
  if (given.headerBytes) refuse("--header", "voxel offset");
  if (given.series && info.format != "DICOM")
    throw UsageError("--series applies to a folder of DICOM series only: " + spec + " is " +
                     info.format + "; drop --series");
}

// Ray casting at the renderer's default step (one smallest spacing) takes about
// |dims * spacing| / min(spacing) samples per ray, and lib/view/camera.cpp refuses
// more than 2^23 (kMaxHalfSamples = 2^22 on each side of the centre).
constexpr double kMaxRaySamples = double(1 << 23);

std::string numberText(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

}  // namespace

std::string spacingProblem(const glm::dvec3& spacing, const glm::u32vec3& dims) {
  const std::string text =
      numberText(spacing.x) + ", " + numberText(spacing.y) + ", " + numberText(spacing.z);
  for (int a = 0; a < 3; ++a) {
    // Negative spacing is a flipped axis in NIfTI; callers pass its size.
    if (!std::isfinite(spacing[a]) || !(spacing[a] > 0))
      return "spacing (" + text + ") is not a positive finite number on every axis";
    // The bounds keep every derived quantity a normal float: the renderer divides
    // gradients by the spacing (a value of 65535 over 1e-9 squared is ~4e27, far
    // below float's 3e38) and multiplies steps by it. 1e-9 is a nanometre in metres;
    // anything smaller is a broken header, not a real voxel.
    if (spacing[a] < kMinSpacing || spacing[a] > kMaxSpacing)
      return "spacing (" + text + ") is outside [" + numberText(kMinSpacing) + ", " +
             numberText(kMaxSpacing) + "] on an axis";
  }
  const double minSpacing = std::min({spacing.x, spacing.y, spacing.z});
  const double samples = glm::length(glm::dvec3(dims) * spacing) / minSpacing;
  if (!(samples <= kMaxRaySamples))
    return "spacing (" + text + ") makes one axis so much finer than the volume is long (" +
           numberText(samples) + " samples per ray at the renderer's default step, at most " +
           numberText(kMaxRaySamples) + ")";
  return {};
}

void validateDims(const glm::u32vec3& dims, VoxelType type, const std::string& what) {
  if (dims.x == 0 || dims.y == 0 || dims.z == 0)
    throw InputError(what + ": dimensions " + dimsText(dims) +
                     " have a zero axis; every axis needs at least one voxel");
  for (int a = 0; a < 3; ++a) {
    if (dims[a] > kMaxAxis)
      throw InputError(what + ": dimensions " + dimsText(dims) + " have an axis of " +
                       std::to_string(dims[a]) +
                       " voxels, beyond the format's limit of 2^31 per axis");
  }
  uint64_t voxels = 0, bytes = 0;
  if (__builtin_mul_overflow(uint64_t(dims.x) * dims.y, uint64_t(dims.z), &voxels) ||
      __builtin_mul_overflow(voxels, uint64_t(format::voxelBytes(type)), &bytes))
    throw InputError(what + ": dimensions " + dimsText(dims) + " of " +
                     format::voxelTypeName(type) +
                     " come to more than 2^64 bytes; check the dimensions");
}

namespace {

// A source whose description says more than its reader could: --affine's world, or
// what an .octv's header records of its values. The voxels are the reader's.
class WithInfo : public VolumeSource {
 public:
  WithInfo(std::unique_ptr<VolumeSource> source, VolumeInfo info)
      : source_(std::move(source)), info_(std::move(info)) {}
  const VolumeInfo& info() const override { return info_; }
  void readSlab(uint32_t z0, uint32_t nz, void* dst) override { source_->readSlab(z0, nz, dst); }
  bool canPrefetch() const override { return source_->canPrefetch(); }
  void prefetch(uint32_t z0, uint32_t nz) override { source_->prefetch(z0, nz); }
  void release(uint32_t z0, uint32_t nz) override { source_->release(z0, nz); }

 private:
  std::unique_ptr<VolumeSource> source_;
  VolumeInfo info_;
};

// Level 0 of an .octv file (its /voxels through HDF5), with the scaling to real units
// and the content kind its header holds (HDF5's attributes do not carry them).
std::unique_ptr<VolumeSource> openOctvVolume(const std::string& path,
                                             const std::optional<glm::dvec3>& spacing) {
  std::unique_ptr<VolumeSource> source = openHdf5Volume(path, "/voxels", spacing);
  const auto file = format::OctvFile::open(path);
  VolumeInfo info = source->info();
  info.sclSlope = file->header().sclSlope;
  info.sclInter = file->header().sclInter;
  info.labels = file->labels();
  return std::make_unique<WithInfo>(std::move(source), std::move(info));
}

// The reader for `spec`, before wide values are dealt with (openVolume()).
std::unique_ptr<VolumeSource> openReader(const std::string& spec, const VolumeOverrides& given) {
  std::unique_ptr<VolumeSource> source;
  std::string file, dataset;
  bool gzip = false;
  if (isDirectory(spec) && !holdsTiffFiles(spec)) {
    source = openDicomVolume(spec, given.spacing, given.series);
  } else if (splitHdf5Spec(spec, file, dataset)) {
    source = openHdf5Volume(file, dataset, given.spacing);
  } else if (endsWith(spec, ".octv") && isFile(spec)) {
    source = openOctvVolume(spec, given.spacing);  // our own file, level 0
  } else if (isNrrdName(spec)) {
    source = openNrrdVolume(spec, given.spacing);
  } else if (isNiftiName(spec) &&
             !(endsWith(withoutGz(spec), ".img") && given.dims && !hasPairHeader(spec))) {
    // (x.img with --dims and no x.hdr beside it is a raw volume of that name.)
    source = openNiftiVolume(spec, given.spacing);
  } else if (isTiffSpec(spec)) {
    source = openTiffVolume(spec, given.spacing);
  } else if (isHdf5Name(spec)) {
    throw InputError(spec + " is an HDF5 file; name the dataset as " + spec +
                     ":/path/to/dataset (h5ls -r " + spec + " lists them)");
  } else if (!given.dims && looksLikeNifti(spec, gzip)) {
    source = openNiftiVolume(spec, given.spacing);  // a NIfTI file under another name
  } else if (!given.dims && looksLikeNrrd(spec)) {
    source = openNrrdVolume(spec, given.spacing);  // an NRRD file under another name
  } else if (!given.dims && isFile(spec) && looksLikeTiff(spec)) {
    source = openTiffVolume(spec, given.spacing);  // a TIFF under another name
  }
  if (source) {
    refuseRawFlags(spec, given, source->info());
    if (given.spacing)
      if (std::string why = spacingProblem(*given.spacing, source->info().dims); !why.empty())
        throw UsageError("--spacing: " + why + "; give a spacing that fits " +
                         dimsText(source->info().dims) + " voxels");
    return source;
  }

  if (!given.dims) {
    // A missing file is the likelier mistake than a missing flag; say that first.
    struct stat st {};
    if (::stat(spec.c_str(), &st) != 0)
      throw IoError("cannot open " + spec + ": " + std::strerror(errno) + "; check the path");
    if (looksLikeDicom(spec))
      throw InputError(spec +
                       " is a DICOM file; a DICOM volume is read from the folder that holds "
                       "its series: give the folder (" +
                       folderOf(spec) + ") as the input");
    if (gzip)
      throw InputError(spec +
                       " is gzip-compressed but holds no NIfTI header; raw volumes are read "
                       "uncompressed: gunzip it and pass --dims and --type");
    throw InputError(spec +
                     " is not NIfTI (.nii, .nii.gz, .hdr/.img), NRRD (.nrrd, .nhdr), HDF5 "
                     "(file.h5:/dataset) or TIFF (.tif, slice_%04d.tif, a folder of slices); to "
                     "read it as a raw volume pass --dims and --type (and --header if it has "
                     "one)");
  }
  if (given.series)
    throw UsageError("--series applies to a folder of DICOM series only: " + spec +
                     " is read as a raw volume; drop --series");
  RawParams raw;
  raw.dims = *given.dims;
  if (given.type) raw.type = *given.type;
  if (given.wideType) raw.wide = *given.wideType;
  if (given.byteOrder) raw.byteOrder = *given.byteOrder;
  if (given.headerBytes) raw.headerBytes = *given.headerBytes;
  if (given.spacing) {
    if (std::string why = spacingProblem(*given.spacing, raw.dims); !why.empty())
      throw UsageError("--spacing: " + why + "; give a spacing that fits " + dimsText(raw.dims) +
                       " voxels");
    raw.spacing = *given.spacing;
  }
  return openRawVolume(spec, raw);
}

}  // namespace

std::unique_ptr<VolumeSource> openVolume(const std::string& spec, const VolumeOverrides& given) {
  if (given.affine && given.spacing)
    throw UsageError("--affine carries the spacing in its columns; drop --spacing");
  std::unique_ptr<VolumeSource> source =
      storeWide([spec, given] { return openReader(spec, given); }, given.convert);
  if (!given.affine) return source;
  glm::dvec3 spacing;
  for (int a = 0; a < 3; ++a) spacing[a] = glm::length(glm::dvec3((*given.affine)[a]));
  if (std::string why = spacingProblem(spacing, source->info().dims); !why.empty())
    throw UsageError("--affine: its columns give the spacing, and " + why);
  // --affine: another world, and the spacing its columns give.
  VolumeInfo info = source->info();
  info.affine = *given.affine;
  info.affineSource = "--affine";
  info.spacing = spacing;
  return std::make_unique<WithInfo>(std::move(source), std::move(info));
}

std::vector<std::string> volumeFiles(const std::string& spec) {
  if (isTiffSpec(spec)) return tiffStackFiles(spec);
  if (isDirectory(spec)) return volume_detail::dicomFolderFiles(spec);
  std::string file, dataset;
  if (splitHdf5Spec(spec, file, dataset)) return {file};
  if (isNrrdName(spec) || looksLikeNrrd(spec)) {
    // A detached header's voxels are an input too: no output may replace them.
    if (std::optional<std::string> data = volume_detail::nrrdDataFile(spec)) return {spec, *data};
    return {spec};
  }
  const std::string_view plain = withoutGz(spec);
  if (endsWith(plain, ".hdr") || endsWith(plain, ".img"))
    return {spec, volume_detail::pairPartner(spec, endsWith(plain, ".hdr"))};
  return {spec};
}

std::unique_ptr<VolumeSource> openVolume(const std::string& spec, const RawParams* raw) {
  VolumeOverrides given;
  if (raw) {
    if (raw->dims != glm::u32vec3(0)) given.dims = raw->dims;
    if (raw->wide != WideType::kNone)
      given.wideType = raw->wide;
    else
      given.type = raw->type;
    given.byteOrder = raw->byteOrder;
    given.headerBytes = raw->headerBytes;
    given.spacing = raw->spacing;
  }
  return openVolume(spec, given);
}

}  // namespace octvol
