// What the module's parts share: the open file a Python `octvol.Volume` holds, and
// the functions that fill the module (octvol_module.cpp: exceptions, open, info,
// voxels; render_call.cpp: render and turntable; build_call.cpp: build).
#pragma once

#include <pybind11/pybind11.h>

#include <memory>
#include <string>

#include "format/reader.h"

namespace octvol::python {

namespace py = pybind11;

// An open .octv file. Owns its mapping; arrays returned from it are copies, valid
// after it is gone. Calls may come from several Python threads at once: the file is
// read-only and every call builds its own renderer.
struct Volume {
  std::unique_ptr<format::OctvFile> file;
};

// Opens `path` (str or os.PathLike). Throws FormatError, IoError.
std::unique_ptr<Volume> openVolume(py::handle path);

void addRender(py::class_<Volume>& volume);
void addBuild(py::module_& m, py::class_<Volume>& volume);

}  // namespace octvol::python
