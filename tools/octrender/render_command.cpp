// octrender render: flags to RenderOptions, one call to renderFrames().
#include "octrender/render_command.h"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdio>

#include "common/number_list.h"
#include "common/progress_bar.h"
#include "format/error.h"
#include "lib/render/render_job.h"

namespace octvol::tools {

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
  frame.camera.zoom = a.zoom;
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
  return o;
}

namespace {

// On a terminal, once a run has taken a second: frames done of N, and while the
// first frame loads its data, that it does.
class FrameProgressBar final : public RenderProgress {
 public:
  FrameProgressBar(const std::string& output, bool enabled)
      : bar_("octrender " + output, enabled, std::chrono::seconds(1)) {}
  void framesDone(int done, int total) override {
    bar_.update(double(done) / total,
                done == 0 ? std::string("loading data")
                          : std::to_string(done) + " of " + std::to_string(total) + " frames");
  }
  void stepAside() override { bar_.clear(); }

 private:
  ProgressBar bar_;
};

}  // namespace

CLI::App* addRenderCommand(CLI::App& app, RenderArgs& a) {
  CLI::App* cmd = app.add_subcommand(
      "render",
      "Render a .octv file (parallel projection) by raycasting or 3D texture mapping to PNG,\n"
      "TIFF or EXR.");
  cmd->add_option("file", a.file, "the .octv file")->required();
  cmd->add_option("-o,--output", a.output, "image to write: .png, .tif or .exr (float RGBA)")
      ->required();
  cmd->add_flag("-f,--force", a.force,
                "replace output files that exist (the image or frames, --stats-json)");
  cmd->add_option("--method", a.method,
                  "rc (raycasting with templates), rc-brute (ray/block intersection per\n"
                  "block), reference (whole-volume raycaster, no octree), tm (3D texture\n"
                  "mapping with Z-plane templates, through OSMesa) or tm-brute (plane/block\n"
                  "intersection per plane)")
      ->capture_default_str();
  cmd->add_option("--tf", a.tf, "transfer function file (see lib/shade/TRANSFER_FUNCTIONS.md)");
  cmd->add_option("--preset", a.preset,
                  "built-in transfer function over the file's value range: surface, bone,\n"
                  "translucent, ramp (default: surface)");
  cmd->add_option("--selection", a.selection,
                  "stored selection to render (default: one covering the transfer function)");
  cmd->add_option("--size", a.size, "image size WxH")->capture_default_str();
  cmd->add_option("--azimuth", a.azimuth, "degrees about the up axis")->capture_default_str();
  cmd->add_option("--elevation", a.elevation, "degrees above the horizon")->capture_default_str();
  cmd->add_option("--roll", a.roll, "degrees about the view axis")->capture_default_str();
  cmd->add_option("--direction", a.direction,
                  "viewing direction x,y,z (instead of azimuth/elevation)");
  cmd->add_option("--up", a.up, "up vector x,y,z (default 0,0,1)");
  cmd->add_option("--zoom", a.zoom, "1: the volume's bounding sphere fits the image")
      ->capture_default_str();
  cmd->add_option("--pan", a.pan, "shift the image by x,y pixels");
  cmd->add_option("--step", a.step, "sample spacing along rays, in voxels")->capture_default_str();
  cmd->add_option("--subvolume", a.subvolume,
                  "render only voxels x0,y0,z0:x1,y1,z1 (lo inclusive, hi exclusive)");
  cmd->add_option("--gradient", a.gradient, "zh (Zucker-Hummel) or central")->capture_default_str();
  cmd->add_option("--depth-cue", a.depthCue, "darken with depth, 0..1")->capture_default_str();
  cmd->add_option("--ray-spacing", a.raySpacing,
                  "pixels between cast rays: 1 (one per pixel, exact), auto (the data's projected "
                  "voxel size), or a number; pixels between rays are blended from the four around "
                  "them, or cast their own ray where those differ by more than --refine")
      ->capture_default_str();
  cmd->add_option("--refine", a.refine,
                  "with --ray-spacing: a pixel casts its own ray where its four rays differ by "
                  "more than this, in 1/255 (0: wherever they differ at all)")
      ->capture_default_str();
  cmd->add_option("--lod", a.lod,
                  "level of detail: auto (the coarsest level of the file's pyramid whose voxel is "
                  "no larger than a pixel), 0 (full resolution) or a level K")
      ->capture_default_str();
  cmd->add_option("--lod-bias", a.lodBias,
                  "with --lod auto: the largest voxel, in pixels, a level may have (2: one level "
                  "coarser, 0.5: one finer)")
      ->capture_default_str();
  cmd->add_flag("--progressive", a.progressive,
                "write the first frame from coarser levels first (two levels up, then each finer "
                "one), each image replacing the last, before the chosen level's; and draw a "
                "coarser level than --lod's where its bricks exceed the --memory budget");
  cmd->add_flag("--no-shading", a.noShading, "classify only, no lighting");
  cmd->add_flag("--exact-shading", a.exactShading,
                "rc, rc-brute, reference: light each sample by the Phong formula itself,\n"
                "as earlier versions did, instead of reading its highlights from the\n"
                "frame's table over normals (the default: 9-13% faster, colours within\n"
                "3e-4)");
  cmd->add_flag("--mip", a.mip, "maximum intensity projection");
  cmd->add_flag("--no-early-termination", a.noEarlyTermination, "march every ray to its end");
  cmd->add_option("--frames", a.frames, "render a turntable of N frames (OUT_0000.png, ...)")
      ->capture_default_str();
  cmd->add_option("--orbit", a.orbit, "degrees of azimuth the turntable covers")
      ->capture_default_str();
  cmd->add_option("--texture-memory", a.textureMemoryMB,
                  "tm: texture memory budget in MB, least recently used blocks evicted\n"
                  "(default 0: unlimited)")
      ->capture_default_str();
  cmd->add_option("--memory", a.memoryMB,
                  "brick cache budget in MiB: decompressed bricks and their gradients are kept\n"
                  "up to this, least recently used evicted; default: a share of physical\n"
                  "memory (printed by --stats)");
  cmd->add_option("--texture-format", a.textureFormat,
                  "tm: rgba8 or rgba16, classified colours interpolated (the paper's\n"
                  "pre-classification; rgba16 has finer opacities), or value: voxel values\n"
                  "interpolated and classified per sample in the shader, as rc does\n"
                  "(post-classification: rc's image on thin structures and steep ramps)")
      ->capture_default_str();
  cmd->add_flag("--stats", a.stats,
                "print the time split (paper Table 1 for rc, Table 2 for tm) and counts;\n"
                "for tm also the error against the reference raycaster");
  cmd->add_flag("--compare-reference", a.compareReference,
                "print each frame's RMSE, PSNR and SSIM against the reference raycaster");
  cmd->add_option("--supersample", a.supersample,
                  "render N*W x N*H pixels with the same camera and average each N x N block\n"
                  "(1..8; frame statistics are those of the large render)")
      ->capture_default_str();
  cmd->add_option("--compare", a.compare,
                  "after each frame print its RMSE, PSNR, SSIM and largest difference against\n"
                  "this image (same size, any format; e.g. a ground truth EXR)");
  cmd->add_option("--stats-json", a.statsJson,
                  "write the same as JSON here, with memory figures (octree, image and template\n"
                  "bytes) and, with --compare, compare_* per frame");
  cmd->add_option("-j,--threads", a.threads, "worker threads (default: every core)");
  cmd->add_flag("-q,--quiet", a.quiet, "print nothing but errors");
  return cmd;
}

int runWithConsole(const RenderArgs& a, bool speak,
                   const std::function<void(const RenderOptions&, const RenderConsole&)>& run) {
  const RenderOptions options = optionsFromArgs(a);
  FrameProgressBar progress(a.output, speak && !a.quiet);
  RenderConsole console;
  if (speak) {
    console.out = stdout;
    console.note = [](const std::string& s) { std::fprintf(stderr, "octrender: %s\n", s.c_str()); };
    console.progress = &progress;
  }
  run(options, console);
  return 0;
}

int runRender(const RenderArgs& a) {
  return runWithConsole(a, true,
                        [](const RenderOptions& o, const RenderConsole& c) { renderFrames(o, c); });
}

}  // namespace octvol::tools
