// octvol.build(): octbuild's flags as keyword arguments, through the same BuildFlags
// conversion and the same Builder (buildOctreeVolume) the tool uses, from a volume
// file (any input octbuild reads) or a NumPy array (as a MemoryVolume).
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <tbb/global_control.h>

#include <memory>

#include "format/error.h"
#include "format/run_files.h"
#include "format/voxel_type.h"
#include "lib/build/build_flags.h"
#include "lib/build/builder.h"
#include "lib/volume/memory_volume.h"
#include "python/arguments.h"
#include "python/volume.h"

namespace octvol::python {

namespace {

// The array's voxel type, or a TypeError naming the conversion that would store it.
VoxelType arrayType(const py::array& a) {
  const py::dtype d = a.dtype();
  const char kind = d.kind();
  const size_t bytes = size_t(d.itemsize());
  if (kind == 'u' && bytes == 1) return VoxelType::kUInt8;
  if (kind == 'u' && bytes == 2) return VoxelType::kUInt16;
  if (kind == 'i' && bytes == 2) return VoxelType::kInt16;
  if (kind == 'f' && bytes == 4) return VoxelType::kFloat32;
  const std::string name = py::str(py::handle(d));
  std::string convert;
  if (kind == 'b')
    convert = "a.astype(np.uint8)";
  else if (kind == 'i' && bytes == 1)
    convert = "a.astype(np.int16)";
  else if (kind == 'u' || kind == 'i')
    convert =
        "a.astype(np.uint16) or a.astype(np.int16) if its values fit, else "
        "a.astype(np.float32) (whole numbers exact up to 2^24)";
  else if (kind == 'f')
    convert = "a.astype(np.float32)";
  if (convert.empty())
    throw py::type_error("octvol.build(): an array of dtype " + name +
                         " holds no scalar voxels; .octv stores uint8, uint16, int16 or float32");
  throw py::type_error("octvol.build(): .octv stores uint8, uint16, int16 or float32 voxels, not " +
                       name + ": convert with " + convert);
}

// `a` as a C-ordered array of T in host order (a copy only where it is not one).
template <typename T>
py::array hostArray(const py::array& a) {
  return py::array_t<T, py::array::c_style | py::array::forcecast>::ensure(a);
}

// affine=: a 4 x 4 index-to-world matrix (RAS+, voxel centres, 0-based (x, y, z)).
glm::dmat4 affineArg(py::handle value) {
  const auto m = py::array_t<double, py::array::c_style | py::array::forcecast>::ensure(value);
  if (!m || m.ndim() != 2 || m.shape(0) != 4 || m.shape(1) != 4)
    throw UsageError("affine must be a 4 x 4 matrix (index (x, y, z, 1) to world)");
  glm::dmat4 out;
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) out[c][r] = m.at(r, c);  // glm is column-major
  return out;
}

// A (lo, hi) pair as --range spells it: "lo:hi".
std::string rangeText(py::handle pair) {
  const py::list items = py::module_::import("builtins").attr("list")(pair);
  if (items.size() != 2)
    throw py::type_error("ranges: a range is a str '[NAME=]LO:HI' or a (lo, hi) pair");
  return listText(items[0], "ranges") + ":" + listText(items[1], "ranges");
}

// What the provenance records as the command: the call, spelt out.
std::string callText(const std::string& input, py::handle out, const py::kwargs& kwargs) {
  std::string text = "octvol.build(" + input + ", " + std::string(py::repr(out));
  for (const auto& [key, value] : kwargs)
    text += ", " + std::string(py::str(key)) + "=" + std::string(py::repr(value));
  return text + ")";
}

py::object build(py::handle source, py::handle out, const py::kwargs& kwargs) {
  BuildFlags flags;
  int threads = 0;
  std::optional<glm::dmat4> affine;
  const auto text = [](auto& field, const char* key) {
    return [&field, key](py::handle v) { field = textArg(v, key); };
  };
  KeywordTable table = {
      {"ranges",
       [&](py::handle v) {
         // A str, or a list of them: each as --range takes it ("[NAME=]LO:HI"); a
         // (lo, hi) pair is "lo:hi", a dict {name: (lo, hi)} is "name=lo:hi".
         flags.ranges.clear();
         if (py::isinstance<py::str>(v)) {
           flags.ranges.push_back(textArg(v, "ranges"));
         } else if (py::isinstance<py::dict>(v)) {
           for (const auto& [name, range] : py::reinterpret_borrow<py::dict>(v))
             flags.ranges.push_back(textArg(name, "ranges") + "=" + rangeText(range));
         } else {
           for (py::handle r : py::reinterpret_borrow<py::iterable>(v))
             flags.ranges.push_back(py::isinstance<py::str>(r) ? textArg(r, "ranges")
                                                               : rangeText(r));
         }
       }},
      {"ratios", text(flags.ratios, "ratios")},
      {"brick", [&](py::handle v) { flags.brick = intArg(v, "brick"); }},
      {"level", [&](py::handle v) { flags.level = intArg(v, "level"); }},
      {"levels", [&](py::handle v) { flags.levels = listText(v, "levels"); }},
      {"reduce", text(flags.reduce, "reduce")},
      {"background", [&](py::handle v) { flags.background = realArg(v, "background"); }},
      {"nan", text(flags.nan, "nan")},
      {"labels", [&](py::handle v) { flags.labels = flagArg(v, "labels"); }},
      {"intensity", [&](py::handle v) { flags.intensity = flagArg(v, "intensity"); }},
      {"force", [&](py::handle v) { flags.force = flagArg(v, "force"); }},
      {"threads", [&](py::handle v) { threads = intArg(v, "threads"); }},
      {"spacing", [&](py::handle v) { flags.spacing = listText(v, "spacing"); }},
      {"affine",
       [&](py::handle v) {
         if (!v.is_none()) affine = affineArg(v);
       }},
      {"dims", [&](py::handle v) { flags.dims = listText(v, "dims"); }},
      {"type", [&](py::handle v) { flags.type = textArg(v, "type"); }},
      {"endian", [&](py::handle v) { flags.endian = textArg(v, "endian"); }},
      {"header", [&](py::handle v) { flags.header = wholeArg(v, "header"); }},
  };
  applyKeywords(kwargs, table,
                {{"output", "give the .octv path as the second argument"},
                 {"range", "the keyword is ranges= (a str or a list of them)"},
                 {"quiet", "nothing is printed"},
                 {"stats_json", "the file's description is Volume.info"}},
                "octvol.build()");
  const std::string output = textArg(out, "out");
  const bool isArray = py::isinstance<py::array>(source);
  flags.commandLine =
      callText(isArray ? "<NumPy array>" : std::string(py::repr(source)), out, kwargs);
  BuildOptions opt = buildOptionsFromFlags(flags);
  if (threads < 0) throw UsageError("threads must be 0 (every core) or more");
  std::unique_ptr<VolumeSource> volume;
  py::array voxels;  // an array input, kept alive while the build reads it
  format::RunFiles files(flags.force);
  if (isArray) {
    if (flags.dims || flags.type || flags.endian || flags.header)
      throw UsageError(
          "dims, type, endian and header describe a raw file; an array states its "
          "own shape and dtype");
    const py::array a = py::reinterpret_borrow<py::array>(source);
    if (a.ndim() != 3)
      throw UsageError("octvol.build(): the array must have 3 axes, (z, y, x), not " +
                       std::to_string(a.ndim()));
    VolumeInfo info;
    info.type = arrayType(a);
    switch (info.type) {
      case VoxelType::kUInt8:
        voxels = hostArray<uint8_t>(a);
        break;
      case VoxelType::kUInt16:
        voxels = hostArray<uint16_t>(a);
        break;
      case VoxelType::kInt16:
        voxels = hostArray<int16_t>(a);
        break;
      case VoxelType::kFloat32:
        voxels = hostArray<float>(a);
        break;
    }
    for (int axis = 0; axis < 3; ++axis)
      if (a.shape(axis) > (py::ssize_t(1) << 31))
        throw InputError("the array's axis " + std::to_string(axis) + " has " +
                         std::to_string(a.shape(axis)) + " voxels, beyond the format's 2^31");
    info.dims = glm::u32vec3(uint32_t(a.shape(2)), uint32_t(a.shape(1)), uint32_t(a.shape(0)));
    if (flags.spacing) info.spacing = parseSpacing(*flags.spacing);
    info.affine = affine;
    if (affine) info.affineSource = "NumPy";
    info.format = "NumPy";
    info.description = "NumPy array " + std::to_string(info.dims.x) + "x" +
                       std::to_string(info.dims.y) + "x" + std::to_string(info.dims.z) + " " +
                       format::voxelTypeName(info.type) + " (x, y, z)";
    files.addOutput(output, "out");
    volume = std::make_unique<MemoryVolume>(voxels.data(), info);
  } else {
    if (affine)
      throw UsageError(
          "affine applies to a NumPy array; a volume file's orientation is read "
          "from the file");
    const std::string input = textArg(source, "source");
    for (const std::string& f : volumeFiles(input)) files.addInput(f, "the input volume");
    files.addOutput(output, "out");
    const VolumeOverrides given = volumeOverridesFromFlags(flags);
    py::gil_scoped_release unlocked;
    volume = openVolume(input, given);
  }
  {
    py::gil_scoped_release unlocked;
    std::unique_ptr<tbb::global_control> control;
    if (threads > 0)
      control = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                      size_t(threads));
    buildOctreeVolume(*volume, output, opt);
  }
  return py::cast(openVolume(py::str(output)));
}

}  // namespace

void addBuild(py::module_& m, py::class_<Volume>& /*volume*/) {
  m.def("build", &build, py::arg("source"), py::arg("out"),
        "Builds the .octv file `out` as octbuild does and returns it opened (octvol.Volume). "
        "`source`: a NumPy array shaped (z, y, x) (x fastest, as Volume.voxels() returns) of "
        "uint8, uint16, int16 or float32, or the path of a volume octbuild reads (raw, NIfTI, "
        "HDF5 'file.h5:/dataset', ...). Keywords are octbuild's flags: ranges='[NAME=]LO:HI' (real "
        "units) "
        "or a list of them (or (lo, hi) pairs, or a dict {name: (lo, hi)}), ratios, brick=32, "
        "level=3, levels='auto', reduce='mean' (mode with labels), labels=False (a label map: "
        "integer voxels, levels by mode, default selection 'labels' of 1 up; the default for an "
        "input that says it holds labels), intensity=False (not a label map, whatever the "
        "input says), background=0, "
        "nan='reject', force=False, "
        "threads=0, spacing=(x, y, z); for an array also affine= (4 x 4, index (x, y, z, 1) "
        "to world, RAS+); for a raw file dims, type, endian, header. Raises octvol.UsageError "
        "or octvol.InputError (ValueErrors), octvol.IoError (an OSError), TypeError for an "
        "unknown keyword or a dtype .octv does not store.");
}

}  // namespace octvol::python
