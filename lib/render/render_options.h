// What one render run does, typed: everything `octrender render`'s flags say,
// without their spelling. tools/octrender fills one from the command line and
// checks its flags; tests build one directly. renderFrames() (render_job.h) runs it.
#pragma once

#include <cstdint>
#include <glm/vec3.hpp>
#include <optional>
#include <string>
#include <string_view>

#include "lib/image/background.h"
#include "lib/rc/renderer.h"
#include "lib/render/level_of_detail.h"
#include "lib/tm/texture_format.h"

namespace octvol {

// The five renderers: the raycaster's three paths (lib/rc/renderer.h) and the texture
// mapper's two (lib/tm/tm_renderer.h).
enum class RenderMethod { kRc, kRcBrute, kReference, kTm, kTmBrute };

// "rc", "rc-brute", "reference", "tm", "tm-brute" (as the stats JSON records them).
const char* renderMethodName(RenderMethod method);
// The method of that name; nullopt for any other text.
std::optional<RenderMethod> renderMethodNamed(std::string_view name);
bool isTextureMapping(RenderMethod method);

struct RenderOptions {
  std::string file;    // the .octv file
  std::string output;  // .png, .tif, .tiff or .exr; a turntable writes OUT_0000.EXT, ...
  RenderMethod method = RenderMethod::kRc;

  // What is drawn. The transfer function comes from `transferFunctionFile` when it is
  // set, else it is `preset` over the file's value range; an empty preset is the
  // mode's default, defaultPreset(frame.mip).
  std::string transferFunctionFile;
  std::string preset;
  std::string selection;  // empty: the one covering the transfer function
  // Transfer functions and presets are in the file's real units (real_values.h);
  // presets span the window's centre -+ width / 2 when one is given.
  std::optional<glm::dvec2> window;  // centre, width (> 0)
  // Label maps: drawn with nearest-voxel ids and a colour table (`lut`; empty: a
  // generated palette) when `labels` is set, a table is given, or the file says it
  // holds labels (octbuild --labels) and no --tf, --preset or --window is given.
  bool labels = false;
  std::string lut;
  GradientOperator gradient = GradientOperator::kZuckerHummel;
  std::optional<glm::ivec3> subvolumeLo, subvolumeHi;  // voxels; lo inclusive, hi exclusive
  // The camera's axes: the file's world (RAS+: azimuth 0, elevation 0 faces the
  // subject) or, with --index-space, the stored axes as octvol drew them before 1.3.
  CameraSpace space = CameraSpace::kWorld;
  // Level of detail: which level of the file's resolution pyramid frames draw
  // (lib/render/level_of_detail.h; default auto). With `progressive`, the first
  // frame is written first from a coarser level (two levels coarser, or the
  // coarsest) and again from each finer one down to the chosen level.
  LodRequest lod;
  bool progressive = false;
  // Brick cache budget in MiB (RenderSetup::memoryBudget); 0: a share of physical memory.
  double memoryMB = 0;
  // Texture mapping only: the resident texture budget in MiB (0: unlimited), and what
  // a texel holds.
  double textureMemoryMB = 0;
  TextureFormat textureFormat = TextureFormat::kRgba8;

  // The first frame at the output size (camera, lighting, shading, MIP, early
  // termination). A turntable of `frames` frames turns the azimuth by orbitDeg * f /
  // frames; supersampling renders `supersample` times the width and height and
  // box-filters each frame down.
  FrameOptions frame;
  int frames = 1;  // 1..100000
  double orbitDeg = 360;
  int supersample = 1;  // 1..8, and the supersampled size at most 16384 a side

  // Measurement: each frame against an image of the output size, and against the
  // reference raycaster (which --stats implies for texture mapping).
  std::string compare;  // empty: none
  bool compareReference = false;
  bool stats = false;     // print the time split and counts of each frame and the setup
  std::string statsJson;  // write the statistics here as JSON; empty: none
  bool force = false;     // replace existing output files (images, --stats-json)
  int threads = 0;        // worker threads; 0: every core
  bool quiet = false;     // print nothing (errors are the caller's)

  // What frames are composited over before they are written (lib/image/background.h;
  // the Python module's arrays likewise): opaque black by default. Images in memory,
  // and what --compare-reference compares, stay premultiplied RGBA; --compare
  // composites both its image and the frame over it.
  Background background = Background::opaque(0, 0, 0);
};

// The preset a run draws without --tf or --preset: "surface", or with MIP "mip" (a
// grey ramp over the value range, black at the minimum to white at the maximum).
const char* defaultPreset(bool mip);

// --background TEXT: black, white, grey (or gray), transparent, #rrggbb, or r,g,b
// with each component in 0..1; names and hex digits in either case. Throws
// UsageError naming --background and the forms it takes.
Background parseBackground(const std::string& text);

}  // namespace octvol
