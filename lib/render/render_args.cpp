#include "lib/render/render_args.h"

#include <algorithm>
#include <cmath>

#include "format/error.h"
#include "lib/util/number_list.h"

namespace octvol {

namespace {

// The flags that choose the renderer and what it draws. Throws UsageError.
void setupFromArgs(const RenderArgs& a, RenderOptions& o) {
  const std::optional<RenderMethod> method = renderMethodNamed(a.method);
  if (!method)
    throw UsageError("--method '" + a.method +
                     "': expected rc, rc-brute, reference, tm or tm-brute");
  o.method = *method;
  const bool tm = isTextureMapping(o.method);
  if (!tm && (a.textureMemoryMB != 0 || a.textureFormat != "rgba8"))
    throw UsageError("--texture-memory and --texture-format apply to --method tm or tm-brute only");
  if (!(a.textureMemoryMB >= 0) || a.textureMemoryMB > 1e9)
    throw UsageError("--texture-memory must be 0 (unlimited) or a positive number of MB");
  o.textureMemoryMB = a.textureMemoryMB;
  if (a.textureFormat == "rgba8")
    o.textureFormat = TextureFormat::kRgba8;
  else if (a.textureFormat == "rgba16")
    o.textureFormat = TextureFormat::kRgba16;
  else if (a.textureFormat == "value")
    o.textureFormat = TextureFormat::kValue;
  else
    throw UsageError("--texture-format '" + a.textureFormat + "': expected rgba8, rgba16 or value");
  if (tm && a.mip) throw UsageError("--mip is drawn by the raycaster only; use --method rc");
  if (tm && a.raySpacing != "1")
    throw UsageError("--ray-spacing applies to the raycaster (rc, rc-brute, reference) only");
  if (tm && a.exactShading)
    throw UsageError(
        "--exact-shading applies to the raycaster (rc, rc-brute, reference); tm always shades "
        "by the formula, in its shader");
  if (!a.tf.empty() && !a.preset.empty()) throw UsageError("give --tf or --preset, not both");
  o.transferFunctionFile = a.tf;
  if (!a.preset.empty()) o.preset = a.preset;
  o.selection = a.selection;
  o.labels = a.labels;
  o.lut = a.lut;
  if ((a.labels || !a.lut.empty()) && (!a.tf.empty() || !a.preset.empty() || !a.window.empty()))
    throw UsageError(
        "--labels and --lut colour a label map by its ids; --tf, --preset and --window "
        "classify intensities: give one or the other");
  if ((a.labels || !a.lut.empty()) && a.mip)
    throw UsageError("--mip draws intensities; a label map is drawn composited (drop --mip)");
  if ((a.labels || !a.lut.empty()) && tm && a.textureFormat == "value")
    throw UsageError(
        "a label map's textures hold colours: drop --texture-format value (rgba8 or rgba16)");
  if (!a.window.empty()) {
    if (!a.tf.empty())
      throw UsageError("--window places a preset; a --tf file says its own values");
    const auto v = parseNumbers(a.window, 2, "--window");
    if (!(v[1] > 0) || !std::isfinite(v[0]) || !std::isfinite(v[1]))
      throw UsageError("--window '" + a.window +
                       "': expected CENTRE,WIDTH in the file's real units with a positive "
                       "width, e.g. 400,1800 for bone in CT");
    o.window = glm::dvec2(v[0], v[1]);
  }
  if (a.gradient == "zh")
    o.gradient = GradientOperator::kZuckerHummel;
  else if (a.gradient == "central")
    o.gradient = GradientOperator::kCentralDifference;
  else
    throw UsageError("--gradient '" + a.gradient + "': expected zh or central");
  if (!a.subvolume.empty()) {
    const auto v = parseNumbers(a.subvolume, 6, "--subvolume");
    // Corners past the volume are clamped to it (by the renderer, which knows its
    // dims): here only to what an int holds, so 1e10 means "to the far side".
    int c[6];
    for (int i = 0; i < 6; ++i) {
      if (v[size_t(i)] != std::floor(v[size_t(i)]))
        throw UsageError("--subvolume '" + a.subvolume +
                         "': corners must be whole voxel indices x0,y0,z0:x1,y1,z1");
      c[i] = int(std::clamp(v[size_t(i)], -2147483647.0, 2147483647.0));
    }
    o.subvolumeLo = glm::ivec3(c[0], c[1], c[2]);
    o.subvolumeHi = glm::ivec3(c[3], c[4], c[5]);
  }
  if (a.memoryMB) o.memoryMB = *a.memoryMB;
  if (a.lod != "auto") {
    const auto v = parseNumbers(a.lod, 1, "--lod");
    if (!(v[0] >= 0 && v[0] < 32) || v[0] != std::floor(v[0]))
      throw UsageError("--lod must be auto or a level number (0: full resolution)");
    o.lod.level = int(v[0]);
  }
  o.lod.bias = a.lodBias;
  if (a.lod != "auto" && a.lodBias != 1.0)
    throw UsageError("--lod-bias applies to --lod auto only");
  o.progressive = a.progressive;
  o.space = a.indexSpace ? CameraSpace::kIndex : CameraSpace::kWorld;
}

// The view and frame flags, at the output size (before --supersample).
FrameOptions frameFromArgs(const RenderArgs& a) {
  FrameOptions frame;
  const glm::u32vec2 size = parseImageSize(a.size);
  frame.camera.width = size.x;
  frame.camera.height = size.y;
  frame.camera.azimuthDeg = a.azimuth;
  frame.camera.elevationDeg = a.elevation;
  frame.camera.rollDeg = a.roll;
  if (!a.direction.empty()) {
    const auto d = parseNumbers(a.direction, 3, "--direction");
    frame.camera.direction = glm::dvec3(d[0], d[1], d[2]);
  }
  if (!a.up.empty()) {
    const auto u = parseNumbers(a.up, 3, "--up");
    frame.camera.up = glm::dvec3(u[0], u[1], u[2]);
    if (u[0] == 0 && u[1] == 0 && u[2] == 0) throw UsageError("--up must not be the zero vector");
  }
  if (!a.pan.empty()) {
    const auto p = parseNumbers(a.pan, 2, "--pan");
    frame.camera.pan = glm::dvec2(p[0], p[1]);
  }
  if (a.clip.size() > FrameOptions::kMaxClipPlanes)
    throw UsageError("--clip is given " + std::to_string(a.clip.size()) + " times; at most " +
                     std::to_string(FrameOptions::kMaxClipPlanes) + " planes");
  for (const std::string& c : a.clip) frame.clip.push_back(parseClipPlane(c));
  frame.camera.zoom = a.zoom;
  frame.camera.fieldOfViewDeg = a.perspective;
  frame.camera.eyeDistance = a.distance;
  frame.camera.step = a.step;
  frame.shading = !a.noShading;
  frame.exactShading = a.exactShading;
  frame.mip = a.mip;
  frame.earlyTermination = !a.noEarlyTermination;
  frame.lighting.depthCue = float(a.depthCue);
  if (a.raySpacing == "auto") {
    frame.rays.spacing = 0;
  } else {
    const auto v = parseNumbers(a.raySpacing, 1, "--ray-spacing");
    if (!(v[0] >= 1 && v[0] <= 64))
      throw UsageError("--ray-spacing must be auto or a number of pixels in 1..64");
    frame.rays.spacing = v[0];
  }
  if (!(a.refine >= 0 && a.refine <= 255))
    throw UsageError("--refine must lie in 0..255 (a difference in 1/255 units)");
  frame.rays.refine = float(a.refine / 255.0);
  return frame;
}

}  // namespace

RenderOptions optionsFromArgs(const RenderArgs& a) {
  if (a.frames < 1 || a.frames > 100000) throw UsageError("--frames must lie in 1..100000");
  if (a.threads < 0) throw UsageError("--threads must be 0 (every core) or more");
  if (a.supersample < 1 || a.supersample > 8) throw UsageError("--supersample must lie in 1..8");
  if (a.memoryMB && !(*a.memoryMB > 0 && *a.memoryMB <= 1e9))
    throw UsageError("--memory must be a positive number of MiB, at most 1e9");
  RenderOptions o;
  o.file = a.file;
  o.output = a.output;
  setupFromArgs(a, o);
  o.frame = frameFromArgs(a);
  const int n = a.supersample;
  if (o.frame.camera.width * n > 16384 || o.frame.camera.height * n > 16384)
    throw UsageError("--size '" + a.size + "' times --supersample " + std::to_string(n) +
                     " exceeds 16384 pixels a side");
  o.frames = a.frames;
  o.orbitDeg = a.orbit;
  o.supersample = n;
  o.compare = a.compare;
  o.compareReference = a.compareReference;
  o.stats = a.stats;
  o.statsJson = a.statsJson;
  o.force = a.force;
  o.threads = a.threads;
  o.quiet = a.quiet;
  o.background = parseBackground(a.background);
  return o;
}

}  // namespace octvol
