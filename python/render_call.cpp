// Volume.render() and Volume.turntable(): octrender render's flags as keyword
// arguments (named like the flags, '-' as '_'), through the same RenderArgs and
// optionsFromArgs() the tool uses, drawn by the FrameRenderer renderFrames() draws
// with, and composited over the same --background: the array holds exactly the
// floats octrender writes to an .exr.
#include <pybind11/numpy.h>
#include <pybind11/pybind11.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <memory>
#include <vector>

#include "lib/image/background.h"
#include "lib/image/image.h"
#include "lib/render/frame_renderer.h"
#include "lib/render/render_args.h"
#include "lib/render/render_job.h"
#include "python/arguments.h"
#include "python/volume.h"

namespace octvol::python {

namespace {

// The flags of `octrender render` that mean something for frames returned as arrays.
KeywordTable renderKeywords(RenderArgs& a) {
  const auto text = [](std::string& field, const char* key) {
    return [&field, key](py::handle v) { field = textArg(v, key); };
  };
  const auto list = [](std::string& field, const char* key) {
    return [&field, key](py::handle v) { field = listText(v, key); };
  };
  const auto real = [](double& field, const char* key) {
    return [&field, key](py::handle v) { field = realArg(v, key); };
  };
  // None unsets the field (the tool's default).
  const auto optionalReal = [](std::optional<double>& field, const char* key) {
    return [&field, key](py::handle v) {
      if (v.is_none())
        field.reset();
      else
        field = realArg(v, key);
    };
  };
  const auto flag = [](bool& field, const char* key) {
    return [&field, key](py::handle v) { field = flagArg(v, key); };
  };
  const auto whole = [](int& field, const char* key) {
    return [&field, key](py::handle v) { field = intArg(v, key); };
  };
  return {
      {"method", text(a.method, "method")},
      {"tf", text(a.tf, "tf")},
      {"preset", text(a.preset, "preset")},
      {"selection", text(a.selection, "selection")},
      {"window", list(a.window, "window")},
      {"lut", text(a.lut, "lut")},
      {"labels", flag(a.labels, "labels")},
      {"size", list(a.size, "size")},
      {"azimuth", real(a.azimuth, "azimuth")},
      {"elevation", real(a.elevation, "elevation")},
      {"roll", real(a.roll, "roll")},
      {"direction", list(a.direction, "direction")},
      {"up", list(a.up, "up")},
      {"zoom", real(a.zoom, "zoom")},
      {"perspective", real(a.perspective, "perspective")},
      {"distance", optionalReal(a.distance, "distance")},
      {"pan", list(a.pan, "pan")},
      {"step", real(a.step, "step")},
      {"subvolume", list(a.subvolume, "subvolume")},
      {"gradient", text(a.gradient, "gradient")},
      {"depth_cue", real(a.depthCue, "depth_cue")},
      {"ray_spacing", list(a.raySpacing, "ray_spacing")},
      {"refine", real(a.refine, "refine")},
      {"lod", list(a.lod, "lod")},
      {"lod_bias", real(a.lodBias, "lod_bias")},
      {"no_shading", flag(a.noShading, "no_shading")},
      {"exact_shading", flag(a.exactShading, "exact_shading")},
      {"mip", flag(a.mip, "mip")},
      {"index_space", flag(a.indexSpace, "index_space")},
      {"clip",
       [&a](py::handle v) {
         // One plane (nx, ny, nz, d) or a sequence of them ("...:...": one per plane).
         const std::string planes = listText(v, "clip");
         a.clip.clear();
         size_t start = 0;
         while (start <= planes.size()) {
           const size_t end = std::min(planes.find(':', start), planes.size());
           a.clip.push_back(planes.substr(start, end - start));
           start = end + 1;
         }
       }},
      {"no_early_termination", flag(a.noEarlyTermination, "no_early_termination")},
      {"texture_memory", real(a.textureMemoryMB, "texture_memory")},
      {"texture_format", text(a.textureFormat, "texture_format")},
      {"memory", optionalReal(a.memoryMB, "memory")},
      {"supersample", whole(a.supersample, "supersample")},
      {"threads", whole(a.threads, "threads")},
      {"background", list(a.background, "background")},
  };
}

// octrender's flags that write or print, which a call returning arrays does not do.
const std::map<std::string, std::string>& refusedRenderKeywords() {
  static const std::map<std::string, std::string> refused = {
      {"output", "the image is returned as an array; save it with any image library"},
      {"force", "nothing is written"},
      {"quiet", "nothing is printed"},
      {"stats", "nothing is printed"},
      {"stats_json", "nothing is written"},
      {"compare", "compare the returned array in NumPy"},
      {"compare_reference", "render with method='reference' and compare the arrays"},
      {"progressive", "its coarser images are written to the output file, and there is none"},
  };
  return refused;
}

// An H x W x 4 float32 array over `image`'s pixels, which it takes over (no copy).
py::array toArray(Image&& image) {
  auto* pixels = new std::vector<float>(std::move(image.data()));
  py::capsule owner(pixels, [](void* p) { delete static_cast<std::vector<float>*>(p); });
  const size_t w = image.width(), h = image.height();
  return py::array_t<float>({h, w, size_t(4)}, {w * 16, size_t(16), sizeof(float)}, pixels->data(),
                            owner);
}

// Frames 0..frames-1 of the run `kwargs` describe (one, unless a turntable).
std::vector<Image> renderRun(const Volume& v, const py::kwargs& kwargs, const std::string& function,
                             int frames, py::handle orbit) {
  RenderArgs a;
  a.file = v.file->path();
  auto refused = refusedRenderKeywords();
  refused.emplace("frames", "use Volume.turntable(frames, orbit=360, ...) for several frames");
  refused.emplace("orbit", "use Volume.turntable(frames, orbit=360, ...) for several frames");
  applyKeywords(kwargs, renderKeywords(a), refused, function);
  a.frames = frames;
  if (!orbit.is_none()) a.orbit = realArg(orbit, "orbit");
  const RenderOptions o = optionsFromArgs(a);
  std::vector<Image> images(size_t(o.frames));
  py::gil_scoped_release unlocked;
  std::unique_ptr<tbb::global_control> threads;
  if (o.threads > 0)
    threads = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                    size_t(o.threads));
  FrameRenderer renderer(o, *v.file, renderSetup(o, *v.file));
  for (int f = 0; f < o.frames; ++f) {
    renderer.render(f, images[size_t(f)]);
    compositeOver(images[size_t(f)], o.background);  // as the frame is written
  }
  return images;
}

}  // namespace

void addRender(py::class_<Volume>& volume) {
  volume.def(
      "render",
      [](const Volume& v, const py::kwargs& kwargs) {
        std::vector<Image> images = renderRun(v, kwargs, "render()", 1, py::none());
        return toArray(std::move(images[0]));
      },
      "Renders one frame as `octrender render` does and returns it as an H x W x 4 float32 "
      "array (rows top first; RGBA, premultiplied alpha): the values octrender writes to an "
      ".exr. Like octrender, the frame is composited over background='black' (opaque: alpha "
      "1); background='transparent' keeps the renderer's own alpha, and 'white', 'grey', "
      "'#rrggbb' or (r, g, b) in 0..1 name other colours. Keywords are octrender's flags, '-' "
      "written '_': method='rc', preset='surface' (with mip, 'mip': a grey ramp), "
      "tf=PATH, window=(C, W), labels, lut=PATH, selection=NAME, size=(W, H) or 'WxH', "
      "azimuth=30, elevation=20, roll=0, "
      "direction=(x, y, z), up=(x, y, z), zoom=1, perspective=0 (a field of view in degrees), "
      "distance (the perspective eye's, in bounding-sphere radii), "
      "pan=(x, y), step=1.0, subvolume=((x0, y0, "
      "z0), (x1, y1, z1)), gradient='zh', depth_cue=0, ray_spacing=1, refine=32, lod='auto', "
      "lod_bias=1, no_shading, exact_shading, mip, index_space, clip=(nx, ny, nz, d) or a "
      "sequence of them, no_early_termination, texture_memory, "
      "texture_format, memory=MiB, supersample=1, threads=0. Raises octvol.UsageError "
      "(a ValueError) for a bad value, TypeError for an unknown keyword.");
  volume.def(
      "turntable",
      [](const Volume& v, int frames, py::handle orbit, const py::kwargs& kwargs) {
        std::vector<Image> images = renderRun(v, kwargs, "turntable()", frames, orbit);
        py::list out;
        for (Image& image : images) out.append(toArray(std::move(image)));
        return out;
      },
      py::arg("frames"), py::arg("orbit") = py::none(),
      "Renders a turntable as `octrender render --frames N --orbit DEG` does: frame f turns "
      "the azimuth by orbit * f / frames (orbit 360 by default). Returns a list of frames "
      "arrays, each as render() returns; takes render()'s keywords. One renderer draws every "
      "frame, so bricks loaded for one are reused by the next.");
}

}  // namespace octvol::python
