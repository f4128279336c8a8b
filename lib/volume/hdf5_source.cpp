// A 3D dataset in an HDF5 file, read one hyperslab per slab.
//
// HDF5 does the byte-order conversion: each slab is read with the native memory type
// of the voxel type, whatever the file type's order. Everything that can be wrong with
// the dataset (rank, type, missing filter plugin) is found at open, not mid-build.
#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <glm/common.hpp>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>
#include <optional>
#include <vector>

#include "format/error.h"
#include "format/hdf5_util.h"
#include "format/space_unit.h"
#include "format/zstd_filter.h"
#include "lib/volume/volume_source.h"

namespace octvol {

namespace {

constexpr hsize_t kMaxAxis = hsize_t(1) << 31;

std::string shapeText(const hsize_t* dims, int rank) {
  std::string out = "(";
  for (int i = 0; i < rank; ++i) out += (i ? ", " : "") + std::to_string(dims[i]);
  return out + ")";
}

// The file type as a short name for messages: int32, float64, string, ...
std::string typeName(hid_t type) {
  const H5T_class_t cls = H5Tget_class(type);
  const std::string bits = std::to_string(H5Tget_size(type) * 8);
  switch (cls) {
    case H5T_INTEGER:
      return (H5Tget_sign(type) == H5T_SGN_NONE ? "uint" : "int") + bits;
    case H5T_FLOAT:
      return "float" + bits;
    case H5T_STRING:
      return "string";
    case H5T_BITFIELD:
      return "bitfield";
    case H5T_OPAQUE:
      return "opaque";
    case H5T_COMPOUND:
      return "compound";
    case H5T_REFERENCE:
      return "reference";
    case H5T_ENUM:
      return "enum";
    case H5T_VLEN:
      return "variable-length";
    case H5T_ARRAY:
      return "array";
    default:
      return "unknown";
  }
}

// Our voxel type for the file type, by class, size and sign; nothing else fits.
bool voxelTypeOf(hid_t type, VoxelType& out) {
  const H5T_class_t cls = H5Tget_class(type);
  const size_t size = H5Tget_size(type);
  if (cls == H5T_INTEGER) {
    const bool isSigned = H5Tget_sign(type) != H5T_SGN_NONE;
    if (size == 1 && !isSigned) return out = VoxelType::kUInt8, true;
    if (size == 2 && !isSigned) return out = VoxelType::kUInt16, true;
    if (size == 2 && isSigned) return out = VoxelType::kInt16, true;
  } else if (cls == H5T_FLOAT && size == 4) {
    return out = VoxelType::kFloat32, true;
  }
  return false;
}

// A wider type than the format stores, which openVolume() narrows or refuses.
bool wideTypeOf(hid_t type, WideType& out) {
  const H5T_class_t cls = H5Tget_class(type);
  const size_t size = H5Tget_size(type);
  if (cls == H5T_INTEGER && size == 4)
    return out = H5Tget_sign(type) != H5T_SGN_NONE ? WideType::kInt32 : WideType::kUInt32, true;
  if (cls == H5T_FLOAT && size == 8) return out = WideType::kFloat64, true;
  return false;
}

hid_t memTypeOf(WideType t) {
  switch (t) {
    case WideType::kInt32:
      return H5T_NATIVE_INT32;
    case WideType::kUInt32:
      return H5T_NATIVE_UINT32;
    case WideType::kFloat64:
      return H5T_NATIVE_DOUBLE;
    case WideType::kNone:
      break;
  }
  return H5T_NATIVE_UINT8;
}

hid_t memTypeOf(VoxelType t) {
  switch (t) {
    case VoxelType::kUInt8:
      return H5T_NATIVE_UINT8;
    case VoxelType::kUInt16:
      return H5T_NATIVE_UINT16;
    case VoxelType::kInt16:
      return H5T_NATIVE_INT16;
    case VoxelType::kFloat32:
      return H5T_NATIVE_FLOAT;
  }
  return H5T_NATIVE_UINT8;
}

// Reads a 3-number attribute of the dataset into v; false if there is none.
bool readTriple(hid_t dataset, const char* name, const std::string& where, double v[3]) {
  const htri_t exists = H5Aexists(dataset, name);
  if (exists <= 0) {
    h5::errorStack();  // a failed lookup is "not there", not an error
    return false;
  }
  const std::string what = where + ": attribute " + name;
  h5::Handle attr =
      h5::own<InputError>(H5Aopen(dataset, name, H5P_DEFAULT), H5Aclose, "cannot open " + what);
  h5::Handle space = h5::ownSpace(H5Aget_space(attr), "cannot read " + what);
  h5::Handle type = h5::ownType(H5Aget_type(attr), "cannot read " + what);
  const H5T_class_t cls = H5Tget_class(type);
  if ((cls != H5T_INTEGER && cls != H5T_FLOAT) || H5Sget_simple_extent_npoints(space) != 3)
    throw InputError(what + " should hold 3 numbers but is " + typeName(type) + " with " +
                     std::to_string(H5Sget_simple_extent_npoints(space)) +
                     " elements; fix it or pass --spacing");
  h5::check<InputError>(H5Aread(attr, H5T_NATIVE_DOUBLE, v), "cannot read " + what);
  return true;
}

std::string numberText(double v) {
  char text[32];
  std::snprintf(text, sizeof text, "%g", v);
  return text;
}

// Where HDF5 looks for a virtual dataset's source file `name` (H5Pset_virtual_prefix):
// as given when absolute; else under HDF5_VDS_PREFIX (${ORIGIN} being the virtual
// file's folder), then the virtual file's folder, then the working directory. The
// first that exists, or "" when none does.
std::string findVirtualSource(const std::string& name, const std::string& vdsPath) {
  namespace fs = std::filesystem;
  const fs::path folder = fs::absolute(fs::path(vdsPath)).parent_path();
  std::vector<fs::path> candidates;
  if (fs::path(name).is_absolute()) {
    candidates.push_back(name);
  } else {
    if (const char* prefix = std::getenv("HDF5_VDS_PREFIX"); prefix && *prefix) {
      std::string p = prefix;
      if (p.rfind("${ORIGIN}", 0) == 0) p = folder.string() + p.substr(9);
      candidates.push_back(fs::path(p) / name);
    }
    candidates.push_back(folder / name);
    candidates.push_back(fs::current_path() / name);
  }
  for (const fs::path& c : candidates) {
    std::error_code ec;
    if (fs::is_regular_file(c, ec)) return c.string();
  }
  return {};
}

class Hdf5Source final : public VolumeSource {
 public:
  Hdf5Source(const std::string& path, const std::string& datasetPath,
             const std::optional<glm::dvec3>& spacing)
      : path_(path), where_(path + ":" + datasetPath) {
    h5::quietErrors();
    // Our own zstd filter (octbuild's /voxels) needs no HDF5_PLUGIN_PATH.
    if (octvol_register_zstd_filter() != 0)
      throw InputError("cannot register the zstd HDF5 filter: " + h5::errorStack());
    // HDF5 says little about why a file cannot be opened; the OS says it exactly.
    const int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd < 0)
      throw IoError("cannot open " + path + ": " + std::strerror(errno) + "; check the path");
    ::close(fd);
    if (H5Fis_hdf5(path.c_str()) <= 0) {
      h5::errorStack();
      throw InputError(path + " is not an HDF5 file");
    }
    file_ = h5::own<InputError>(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose,
                                "cannot open HDF5 file " + path);
    dataset_ = h5::own<InputError>(
        H5Dopen2(file_, datasetPath.c_str(), H5P_DEFAULT), H5Dclose,
        path + " has no dataset " + datasetPath + " (h5ls -r " + path + " lists what it holds)");
    fileSpace_ = h5::ownSpace(H5Dget_space(dataset_), "cannot read the shape of " + where_);

    readShape();
    readType();
    checkFilters();
    checkVirtualSources();
    if (spacing) {
      info_.spacing = *spacing;  // the user's, checked by openVolume; no affine then
    } else {
      readSpacing();
      readWorld(datasetPath);
    }
    info_.format = "HDF5";
    info_.description =
        "HDF5 " + std::filesystem::path(path).filename().string() + ":" + datasetPath;
  }

  const VolumeInfo& info() const override { return info_; }

  void readSlab(uint32_t z0, uint32_t nz, void* dst) override {
    OCTVOL_CHECK(uint64_t(z0) + nz <= info_.dims.z);
    hsize_t start[4] = {0, 0, 0, 0};
    hsize_t count[4] = {1, 1, 1, 1};
    start[zAxis_] = z0;
    count[zAxis_] = nz;
    count[zAxis_ + 1] = info_.dims.y;
    count[zAxis_ + 2] = info_.dims.x;
    const std::string what = "cannot read slices " + std::to_string(z0) + ".." +
                             std::to_string(z0 + nz - 1) + " of " + where_;
    h5::check<InputError>(
        H5Sselect_hyperslab(fileSpace_, H5S_SELECT_SET, start, nullptr, count, nullptr), what);
    const hsize_t n = hsize_t(nz) * info_.dims.y * info_.dims.x;
    h5::Handle memSpace = h5::ownSpace(H5Screate_simple(1, &n, nullptr), what);
    h5::check<InputError>(
        H5Dread(dataset_,
                info_.wide != WideType::kNone ? memTypeOf(info_.wide) : memTypeOf(info_.type),
                memSpace, fileSpace_, H5P_DEFAULT, dst),
        what);
  }

 private:
  // Rank 3 is (z, y, x); rank 4 may carry one extra axis of size 1 in front or behind.
  void readShape() {
    if (H5Sget_simple_extent_type(fileSpace_) != H5S_SIMPLE)
      throw InputError(where_ + " is a scalar or empty dataset; a volume needs rank 3 (z, y, x)");
    const int rank = H5Sget_simple_extent_ndims(fileSpace_);
    hsize_t dims[H5S_MAX_RANK] = {};
    if (rank < 0 || rank > H5S_MAX_RANK || H5Sget_simple_extent_dims(fileSpace_, dims, nullptr) < 0)
      throw InputError("cannot read the shape of " + where_ + ": " + h5::errorStack());
    if (rank == 4 && dims[0] == 1) {
      zAxis_ = 1;
    } else if (rank == 4 && dims[3] == 1) {
      zAxis_ = 0;
    } else if (rank != 3) {
      throw InputError(where_ + " has rank " + std::to_string(rank) + " with shape " +
                       shapeText(dims, rank) +
                       "; a volume needs rank 3, stored (z, y, x) with x fastest");
    }
    for (int i = 0; i < 3; ++i) {
      if (dims[zAxis_ + i] > kMaxAxis)
        throw InputError(where_ + " has shape " + shapeText(dims, rank) +
                         ", beyond the format's limit of 2^31 per axis");
    }
    info_.dims = glm::u32vec3(uint32_t(dims[zAxis_ + 2]), uint32_t(dims[zAxis_ + 1]),
                              uint32_t(dims[zAxis_]));
  }

  void readType() {
    h5::Handle type =
        h5::own<InputError>(H5Dget_type(dataset_), H5Tclose, "cannot read the type of " + where_);
    if (!voxelTypeOf(type, info_.type) && !wideTypeOf(type, info_.wide))
      throw InputError(where_ + " holds " + typeName(type) +
                       " voxels, which are not supported; the supported types are uint8, "
                       "uint16, int16 and float32 (and int32, uint32, float64 where their "
                       "values fit one of those); convert the dataset to one of them");
    validateDims(info_.dims, info_.type, where_);
  }

  // A compressed dataset whose filter is missing would fail on the first slab; say
  // so now, with the fix.
  void checkFilters() {
    h5::Handle dcpl = h5::own<InputError>(H5Dget_create_plist(dataset_), H5Pclose,
                                          "cannot read the storage of " + where_);
    const int filters = H5Pget_nfilters(dcpl);
    for (int i = 0; i < filters; ++i) {
      unsigned flags = 0, config = 0;
      size_t values = 0;
      char name[64] = {};
      const H5Z_filter_t id =
          H5Pget_filter2(dcpl, unsigned(i), &flags, &values, nullptr, sizeof name, name, &config);
      if (id < 0 || (flags & H5Z_FLAG_OPTIONAL)) continue;
      if (H5Zfilter_avail(id) <= 0) {
        h5::errorStack();
        throw InputError(where_ + " is stored with HDF5 filter " + std::to_string(id) +
                         (name[0] ? std::string(" (") + name + ")" : std::string()) +
                         ", which this HDF5 library lacks; set HDF5_PLUGIN_PATH to a folder "
                         "holding its plugin");
      }
    }
  }

  // A virtual dataset reads its voxels from other files; one that HDF5 cannot find
  // reads as the fill value, with no error, so a build would quietly make an empty
  // volume. Every mapping's source file (and dataset in it) must be there.
  void checkVirtualSources() {
    h5::Handle dcpl = h5::own<InputError>(H5Dget_create_plist(dataset_), H5Pclose,
                                          "cannot read the storage of " + where_);
    if (H5Pget_layout(dcpl) != H5D_VIRTUAL) return;
    size_t count = 0;
    h5::check<InputError>(H5Pget_virtual_count(dcpl, &count),
                          "cannot read the mappings of virtual dataset " + where_);
    std::vector<std::string> missing;
    for (size_t i = 0; i < count; ++i) {
      const std::string file = virtualString(dcpl, i, H5Pget_virtual_filename);
      const std::string dataset = virtualString(dcpl, i, H5Pget_virtual_dsetname);
      // "." is this file; a name with printf-style patterns (%b) names many files,
      // which only the unlimited mappings HDF5 resolves lazily use.
      if (file == "." || file.find('%') != std::string::npos) continue;
      const std::string found = findVirtualSource(file, path_);
      if (found.empty()) {
        missing.push_back(file + " (not found beside " + path_ + ")");
        continue;
      }
      if (dataset.find('%') != std::string::npos) continue;
      const hid_t f = H5Fopen(found.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
      if (f < 0) {
        h5::errorStack();
        missing.push_back(found + " (not an HDF5 file HDF5 can open)");
        continue;
      }
      h5::Handle source(f, H5Fclose);
      if (H5Oexists_by_name(source, dataset.c_str(), H5P_DEFAULT) <= 0) {
        h5::errorStack();
        missing.push_back(found + ":" + dataset + " (no such dataset)");
      }
    }
    if (missing.empty()) return;
    std::string list;
    for (size_t i = 0; i < missing.size() && i < 5; ++i) list += (i ? ", " : "") + missing[i];
    if (missing.size() > 5) list += " and " + std::to_string(missing.size() - 5) + " more";
    throw InputError(where_ + " is a virtual dataset whose source data is missing: " + list +
                     "; HDF5 would read the fill value there. Put the source files where the "
                     "virtual dataset expects them (beside it, or set HDF5_VDS_PREFIX)");
  }

  static std::string virtualString(hid_t dcpl, size_t i,
                                   ssize_t (*get)(hid_t, size_t, char*, size_t)) {
    const ssize_t n = get(dcpl, i, nullptr, 0);
    if (n < 0) {
      h5::errorStack();
      return {};
    }
    std::string out(size_t(n) + 1, '\0');
    get(dcpl, i, out.data(), out.size());
    out.resize(size_t(n));
    return out;
  }

  // "spacing_xyz" (octbuild's own) and "spacing" are (x, y, z) like VolumeInfo;
  // "element_size_um" (ilastik, Fiji) is (z, y, x) like the dataset's axes, in
  // micrometres. Zero, NaN, Inf or an absurd size is refused, not replaced by 1:
  // --spacing is the fix.
  void readSpacing() {
    double v[3];
    const char* name = nullptr;
    if (readTriple(dataset_, "spacing_xyz", where_, v)) {
      info_.spacing = glm::abs(glm::dvec3(v[0], v[1], v[2]));
      name = "spacing_xyz";
    } else if (readTriple(dataset_, "spacing", where_, v)) {
      info_.spacing = glm::abs(glm::dvec3(v[0], v[1], v[2]));
      name = "spacing";
    } else if (readTriple(dataset_, "element_size_um", where_, v)) {
      info_.spacing = glm::abs(glm::dvec3(v[2], v[1], v[0]));
      info_.spaceUnit = SpaceUnit::kMicrometre;
      name = "element_size_um";
    } else {
      return;
    }
    if (const std::string why = spacingProblem(info_.spacing, info_.dims); !why.empty())
      throw InputError(where_ + ": attribute " + name + " (" + numberText(v[0]) + ", " +
                       numberText(v[1]) + ", " + numberText(v[2]) +
                       ") cannot be the voxel spacing: " + why +
                       "; pass --spacing X,Y,Z with the real spacing");
  }

  // An "affine" attribute (4x4 or 3x4 numbers, row-major, index (x, y, z) to world)
  // on the dataset, or for /voxels on the file (octbuild writes it there, with
  // "oriented" and "space_unit"): the world the volume lies in.
  void readWorld(const std::string& datasetPath) {
    const bool octvVoxels = datasetPath == "/voxels" || datasetPath == "voxels";
    hid_t holder = dataset_;
    if (H5Aexists(dataset_, "affine") <= 0) {
      h5::errorStack();
      if (!octvVoxels || H5Aexists(file_, "affine") <= 0 ||
          readString(file_, "oriented").value_or("yes") != "yes") {
        h5::errorStack();
        readUnit(octvVoxels ? file_ : dataset_);
        return;
      }
      holder = file_;
    }
    const std::string what = where_ + ": attribute affine";
    h5::Handle attr = h5::own<InputError>(H5Aopen(holder, "affine", H5P_DEFAULT), H5Aclose,
                                          "cannot open " + what);
    h5::Handle space = h5::ownSpace(H5Aget_space(attr), "cannot read " + what);
    h5::Handle type = h5::ownType(H5Aget_type(attr), "cannot read " + what);
    const hssize_t n = H5Sget_simple_extent_npoints(space);
    const H5T_class_t cls = H5Tget_class(type);
    if ((cls != H5T_INTEGER && cls != H5T_FLOAT) || (n != 16 && n != 12))
      throw InputError(what + " should hold a 4x4 or 3x4 matrix of numbers but is " +
                       typeName(type) + " with " + std::to_string(n) +
                       " elements; fix it or pass --spacing (which drops it)");
    double v[16] = {};
    h5::check<InputError>(H5Aread(attr, H5T_NATIVE_DOUBLE, v), "cannot read " + what);
    glm::dmat4 a(1.0);
    for (int r = 0; r < 3; ++r)
      for (int c = 0; c < 4; ++c) {
        if (!std::isfinite(v[4 * r + c]))
          throw InputError(what + " holds a value that is not finite; fix it or pass --spacing");
        a[c][r] = v[4 * r + c];
      }
    if (!(std::abs(glm::determinant(glm::dmat3(a))) > 0))
      throw InputError(what +
                       " is singular (its 3x3 part has determinant 0); fix it or pass "
                       "--spacing");
    info_.affine = a;
    info_.affineSource = "HDF5 attribute affine";
    readUnit(holder);
  }

  void readUnit(hid_t holder) {
    if (std::optional<std::string> unit = readString(holder, "space_unit"))
      if (std::optional<SpaceUnit> u = format::parseSpaceUnit(*unit)) info_.spaceUnit = *u;
  }

  // A string attribute's text, or nullopt when it is absent or not a string.
  static std::optional<std::string> readString(hid_t holder, const char* name) {
    if (H5Aexists(holder, name) <= 0) {
      h5::errorStack();
      return std::nullopt;
    }
    h5::Handle attr = h5::own<InputError>(H5Aopen(holder, name, H5P_DEFAULT), H5Aclose,
                                          std::string("cannot open attribute ") + name);
    h5::Handle type = h5::ownType(H5Aget_type(attr), std::string("attribute ") + name);
    if (H5Tget_class(type) != H5T_STRING || H5Tis_variable_str(type) != 0) return std::nullopt;
    const size_t size = H5Tget_size(type);
    if (size == 0 || size > 4096) return std::nullopt;
    std::string text(size, '\0');
    h5::Handle mem = h5::ownType(H5Tcopy(H5T_C_S1), "H5Tcopy");
    H5Tset_size(mem, size);
    if (H5Aread(attr, mem, text.data()) < 0) {
      h5::errorStack();
      return std::nullopt;
    }
    text.resize(std::strlen(text.c_str()));
    return text;
  }

  std::string path_;   // the file
  std::string where_;  // "file.h5:/dataset", for messages
  h5::Handle file_;
  h5::Handle dataset_;
  h5::Handle fileSpace_;
  int zAxis_ = 0;  // index of the z axis among the dataset's dims
  VolumeInfo info_;
};

}  // namespace

std::unique_ptr<VolumeSource> openHdf5Volume(const std::string& path, const std::string& dataset,
                                             const std::optional<glm::dvec3>& spacing) {
  return std::make_unique<Hdf5Source>(path, dataset, spacing);
}

}  // namespace octvol
