// The Python module `octvol`: open a .octv file, read its description and voxels,
// render it as octrender does, and build one as octbuild does, from a file or a
// NumPy array. A thin layer: keyword arguments become the flags' values
// (arguments.h) and each call is one library call, made without the GIL.
//
// Errors: the library's exception types (format/error.h) become octvol.Error and its
// subclasses, with the library's message:
//   octvol.UsageError(Error, ValueError)  a keyword's value out of range, a bad
//                                         combination (octrender's and octbuild's
//                                         flag errors)
//   octvol.InputError(Error, ValueError)  an input volume that cannot be used
//   octvol.FormatError(Error)             a .octv file that is not ours, damaged,
//                                         truncated or of an unknown version
//   octvol.IoError(Error, OSError)        the operating system refused
// A misspelt or inapplicable keyword, or a value of the wrong Python type, raises
// TypeError; a NumPy dtype .octv does not store raises TypeError naming the
// conversion to use.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>

#include <cmath>
#include <nlohmann/json.hpp>

#include "format/error.h"
#include "format/voxel_type.h"
#include "lib/build/export.h"
#include "lib/build/file_info.h"
#include "lib/util/number_list.h"
#include "python/arguments.h"
#include "python/volume.h"

namespace octvol::python {

namespace {

// The exception classes, created once when the module is imported.
struct Exceptions {
  PyObject *error, *usage, *input, *format, *io;
};
Exceptions exceptions;

PyObject* newException(py::module_& m, const char* name, PyObject* bases, const char* doc) {
  const std::string qualified = std::string("octvol.") + name;
  PyObject* type = PyErr_NewExceptionWithDoc(qualified.c_str(), doc, bases, nullptr);
  if (!type) throw py::error_already_set();
  m.add_object(name, py::handle(type));
  return type;
}

void addExceptions(py::module_& m) {
  Exceptions& e = exceptions;
  e.error = newException(m, "Error", PyExc_Exception, "Base of the errors octvol reports.");
  const auto pair = [&](PyObject* other) {
    return py::make_tuple(py::handle(e.error), py::handle(other)).release().ptr();
  };
  e.usage = newException(m, "UsageError", pair(PyExc_ValueError),
                         "An argument's value out of range or a combination that makes no sense "
                         "(octrender's and octbuild's flag errors).");
  e.input = newException(m, "InputError", pair(PyExc_ValueError),
                         "An input volume that cannot be used: wrong size, bad header, NaN.");
  e.format = newException(m, "FormatError", e.error,
                          "A .octv file that is not ours, is damaged, truncated or of an unknown "
                          "version.");
  e.io = newException(m, "IoError", pair(PyExc_OSError),
                      "The operating system refused: open, read, write, rename, mmap.");
  py::register_exception_translator([](std::exception_ptr p) {
    try {
      if (p) std::rethrow_exception(p);
    } catch (const UsageError& x) {
      PyErr_SetString(exceptions.usage, x.what());
    } catch (const InputError& x) {
      PyErr_SetString(exceptions.input, x.what());
    } catch (const FormatError& x) {
      PyErr_SetString(exceptions.format, x.what());
    } catch (const IoError& x) {
      PyErr_SetString(exceptions.io, x.what());
    } catch (const Error& x) {
      PyErr_SetString(exceptions.error, x.what());
    }
  });
}

py::dtype dtypeOf(VoxelType type) {
  switch (type) {
    case VoxelType::kUInt8:
      return py::dtype::of<uint8_t>();
    case VoxelType::kUInt16:
      return py::dtype::of<uint16_t>();
    case VoxelType::kInt16:
      return py::dtype::of<int16_t>();
    case VoxelType::kFloat32:
      return py::dtype::of<float>();
  }
  throw FormatError("unknown voxel type");
}

// subvolume=((x0, y0, z0), (x1, y1, z1)) or "x0,y0,z0:x1,y1,z1", in the level's voxels,
// lo inclusive, hi exclusive, within the level.
void parseBox(py::handle value, const glm::u32vec3& dims, glm::u32vec3& lo, glm::u32vec3& hi) {
  const std::string text = listText(value, "subvolume");
  const std::vector<double> v = parseNumbers(text, 6, "subvolume");
  const std::string whole =
      std::to_string(dims.x) + "," + std::to_string(dims.y) + "," + std::to_string(dims.z);
  for (int a = 0; a < 3; ++a) {
    const double l = v[size_t(a)], h = v[size_t(a + 3)];
    if (l != std::floor(l) || h != std::floor(h))
      throw UsageError("subvolume '" + text +
                       "': corners must be whole voxel indices x0,y0,z0:x1,y1,z1");
    if (!(l >= 0 && l < h && h <= dims[a]))
      throw UsageError("subvolume '" + text + "': expected 0 <= lo < hi <= the level's dims (" +
                       whole + ") on every axis, lo inclusive, hi exclusive");
    lo[a] = uint32_t(l);
    hi[a] = uint32_t(h);
  }
}

py::array voxels(const Volume& v, int level, py::handle subvolume) {
  const format::OctvFile& f = *v.file;
  if (level < 0 || level >= f.levelCount())
    throw UsageError("level " + std::to_string(level) + ": " + f.path() + " has " +
                     std::to_string(f.levelCount()) + " level(s), 0.." +
                     std::to_string(f.levelCount() - 1));
  const format::OctvFile& l = f.levelOf(level);
  glm::u32vec3 lo(0), hi = l.dims();
  if (!subvolume.is_none()) parseBox(subvolume, l.dims(), lo, hi);
  const glm::u32vec3 box = hi - lo;
  py::array out(dtypeOf(l.voxelType()), {size_t(box.z), size_t(box.y), size_t(box.x)});
  void* dst = out.mutable_data();
  {
    py::gil_scoped_release unlocked;
    readVoxels(l, lo, hi, dst);
    l.checkIntact();  // zeros read from a file cut short are not its voxels
  }
  return out;
}

py::object info(const Volume& v) {
  const std::string text = describeFileJson(*v.file).dump();
  return py::module_::import("json").attr("loads")(text);
}

}  // namespace

std::unique_ptr<Volume> openVolume(py::handle path) {
  const std::string p = textArg(path, "path");
  auto v = std::make_unique<Volume>();
  py::gil_scoped_release unlocked;
  v->file = format::OctvFile::open(p);
  return v;
}

}  // namespace octvol::python

PYBIND11_MODULE(octvol, m) {
  using namespace octvol::python;
  m.doc() =
      "octvol: octree volumes (.octv) from Python. open() a file, read its info and voxels "
      "(NumPy arrays shaped (z, y, x), x fastest), render() it as octrender does, build() one "
      "from a NumPy array or a volume file as octbuild does.";
  addExceptions(m);
  py::class_<Volume> volume(m, "Volume", "An open .octv file (octvol.open()).");
  volume
      .def_property_readonly(
          "path", [](const Volume& v) { return v.file->path(); }, "the file's path")
      .def_property_readonly("info", &info,
                             "what `octbuild info --json` prints, as a dict: dims (x, y, z), "
                             "voxel_type, spacing, value_range, levels, selections, provenance...")
      .def("voxels", &voxels, py::arg("level") = 0, py::arg("subvolume") = py::none(),
           "The stored voxels of pyramid level `level` (0: full resolution) as a NumPy array "
           "in the file's voxel type (uint8, uint16, int16 or float32), shape (z, y, x), C "
           "order: x varies fastest, so a[z, y, x] is voxel (x, y, z). Values are as stored; "
           "info['scaling'] gives physical = stored * slope + intercept. `subvolume`: "
           "((x0, y0, z0), (x1, y1, z1)) or 'x0,y0,z0:x1,y1,z1' in the level's voxels, lo "
           "inclusive, hi exclusive.")
      .def("__repr__", [](const Volume& v) {
        const glm::u32vec3 d = v.file->dims();
        return "<octvol.Volume '" + v.file->path() + "' " + std::to_string(d.x) + "x" +
               std::to_string(d.y) + "x" + std::to_string(d.z) + " " +
               octvol::format::voxelTypeName(v.file->voxelType()) + ", " +
               std::to_string(v.file->levelCount()) + " level(s)>";
      });
  m.def("open", &openVolume, py::arg("path"),
        "Opens a .octv file (str or os.PathLike) and returns an octvol.Volume. Raises "
        "octvol.FormatError or octvol.IoError.");
  addRender(volume);
  addBuild(m, volume);
}
