// Choosing a reader from the input's name, and the dimension checks they all share.
#include <sys/stat.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>

#include "format/error.h"
#include "format/voxel_type.h"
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

// A source whose info differs from the one it wraps (the user's --spacing).
class InfoOverride final : public VolumeSource {
 public:
  InfoOverride(std::unique_ptr<VolumeSource> inner, const VolumeInfo& info)
      : inner_(std::move(inner)), info_(info) {}
  const VolumeInfo& info() const override { return info_; }
  void readSlab(uint32_t z0, uint32_t nz, void* dst) override { inner_->readSlab(z0, nz, dst); }

 private:
  std::unique_ptr<VolumeSource> inner_;
  VolumeInfo info_;
};

std::unique_ptr<VolumeSource> withSpacing(std::unique_ptr<VolumeSource> source,
                                          const RawParams* raw) {
  if (!raw || raw->spacing == glm::dvec3(1.0)) return source;
  VolumeInfo info = source->info();
  info.spacing = raw->spacing;
  return std::make_unique<InfoOverride>(std::move(source), info);
}

}  // namespace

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

std::unique_ptr<VolumeSource> openVolume(const std::string& spec, const RawParams* raw) {
  std::string file, dataset;
  if (splitHdf5Spec(spec, file, dataset)) return withSpacing(openHdf5Volume(file, dataset), raw);
  if (endsWith(spec, ".nii") || endsWith(spec, ".nii.gz"))
    return withSpacing(openNiftiVolume(spec), raw);
  if (isHdf5Name(spec))
    throw InputError(spec + " is an HDF5 file; name the dataset as " + spec +
                     ":/path/to/dataset (h5ls -r " + spec + " lists them)");

  if (!raw || raw->dims == glm::u32vec3(0)) {
    // A missing file is the likelier mistake than a missing flag; say that first.
    struct stat st {};
    if (::stat(spec.c_str(), &st) != 0)
      throw IoError("cannot open " + spec + ": " + std::strerror(errno) + "; check the path");
    throw InputError(spec +
                     " is not NIfTI (.nii, .nii.gz) or HDF5 (file.h5:/dataset); to read it as "
                     "a raw volume pass --dims and --type (and --header if it has one)");
  }
  return openRawVolume(spec, *raw);
}

}  // namespace octvol
