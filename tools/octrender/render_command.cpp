// octrender render: one call to build a Renderer, one render() per frame.
#include "octrender/render_command.h"

#include <sys/resource.h>
#include <tbb/global_control.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "common/text_output.h"
#include "format/error.h"
#include "format/reader.h"
#include "lib/image/downsample.h"
#include "lib/image/image.h"
#include "lib/image/metrics.h"
#include "lib/rc/renderer.h"
#include "lib/tm/tm_renderer.h"
#include "octrender/frame_report.h"

namespace octvol::tools {

namespace {

std::vector<double> parseNumbers(const std::string& text, size_t n, const std::string& flag) {
  std::string s = text;
  for (char& c : s)
    if (c == ',' || c == 'x' || c == ':') c = ' ';
  std::istringstream is(s);
  std::vector<double> v;
  double d;
  while (is >> d) v.push_back(d);
  std::string rest;
  is.clear();
  if (v.size() != n || (is >> rest))
    throw UsageError(flag + " '" + text + "': expected " + std::to_string(n) + " numbers");
  for (double x : v)
    if (!std::isfinite(x)) throw UsageError(flag + " '" + text + "': numbers must be finite");
  return v;
}

// "out.png" -> "out_0003.png" for frame 3 of several.
std::string framePath(const std::string& output, int frame, int frames) {
  if (frames == 1) return output;
  std::filesystem::path p(output);
  char num[16];
  std::snprintf(num, sizeof(num), "_%04d", frame);
  return (p.parent_path() / (p.stem().string() + num + p.extension().string())).string();
}

double peakRssMiB() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return double(ru.ru_maxrss) / 1024.0;
}

bool isTextureMapping(const RenderArgs& a) { return a.method == "tm" || a.method == "tm-brute"; }

// The flags that choose the renderer and what it draws; for tm, the raycaster's
// setup that TmSetup copies. Throws UsageError.
RenderSetup setupFromArgs(const RenderArgs& a, const format::FileHeader& h) {
  RenderSetup setup;
  const bool tm = isTextureMapping(a);
  if (a.method == "rc" || tm)
    setup.method = RcMethod::kTemplate;
  else if (a.method == "rc-brute")
    setup.method = RcMethod::kBrute;
  else if (a.method == "reference")
    setup.method = RcMethod::kReference;
  else
    throw UsageError("--method '" + a.method +
                     "': expected rc, rc-brute, reference, tm or tm-brute");
  if (!tm && (a.textureMemoryMB != 0 || a.textureFormat != "rgba8"))
    throw UsageError("--texture-memory and --texture-format apply to --method tm or tm-brute only");
  if (!(a.textureMemoryMB >= 0) || a.textureMemoryMB > 1e9)
    throw UsageError("--texture-memory must be 0 (unlimited) or a positive number of MB");
  if (a.textureFormat != "rgba16" && a.textureFormat != "rgba8" && a.textureFormat != "value")
    throw UsageError("--texture-format '" + a.textureFormat + "': expected rgba8, rgba16 or value");
  if (tm && a.mip) throw UsageError("--mip is drawn by the raycaster only; use --method rc");
  if (!a.tf.empty() && !a.preset.empty()) throw UsageError("give --tf or --preset, not both");
  setup.transferFunction = !a.tf.empty()
                               ? TransferFunction::load(a.tf)
                               : TransferFunction::preset(a.preset.empty() ? "surface" : a.preset,
                                                          h.valueMin, h.valueMax);
  setup.selection = a.selection;
  if (a.gradient == "zh")
    setup.gradient = GradientOperator::kZuckerHummel;
  else if (a.gradient == "central")
    setup.gradient = GradientOperator::kCentralDifference;
  else
    throw UsageError("--gradient '" + a.gradient + "': expected zh or central");
  if (!a.subvolume.empty()) {
    const auto v = parseNumbers(a.subvolume, 6, "--subvolume");
    setup.subvolumeLo = glm::ivec3(int(v[0]), int(v[1]), int(v[2]));
    setup.subvolumeHi = glm::ivec3(int(v[3]), int(v[4]), int(v[5]));
  }
  return setup;
}

// The view and frame flags, at the output size (before --supersample).
FrameOptions frameFromArgs(const RenderArgs& a) {
  FrameOptions frame;
  const auto size = parseNumbers(a.size, 2, "--size");
  if (size[0] != std::floor(size[0]) || size[1] != std::floor(size[1]))
    throw UsageError("--size '" + a.size + "': width and height must be whole numbers");
  if (size[0] < 1 || size[1] < 1 || size[0] > 16384 || size[1] > 16384)
    throw UsageError("--size '" + a.size + "': each side must lie in 1..16384");
  frame.camera.width = uint32_t(size[0]);
  frame.camera.height = uint32_t(size[1]);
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
  frame.mip = a.mip;
  frame.earlyTermination = !a.noEarlyTermination;
  frame.lighting.depthCue = float(a.depthCue);
  return frame;
}

// The texture mapper's setup: the raycaster's choices plus the texture flags.
TmSetup tmSetupFrom(const RenderArgs& a, const RenderSetup& setup) {
  TmSetup ts;
  ts.method = a.method == "tm" ? TmMethod::kTemplate : TmMethod::kBrute;
  ts.transferFunction = setup.transferFunction;
  ts.selection = setup.selection;
  ts.gradient = setup.gradient;
  ts.subvolumeLo = setup.subvolumeLo;
  ts.subvolumeHi = setup.subvolumeHi;
  ts.textureMemory = uint64_t(a.textureMemoryMB * 1048576.0);
  ts.textureFormat = a.textureFormat == "rgba8"    ? TextureFormat::kRgba8
                     : a.textureFormat == "rgba16" ? TextureFormat::kRgba16
                                                   : TextureFormat::kValue;
  ts.threads = a.threads;
  return ts;
}

void checkImageExtension(const std::string& output) {
  std::string e;
  for (char c : std::filesystem::path(output).extension().string())
    e += char(std::tolower(static_cast<unsigned char>(c)));
  if (e != ".png" && e != ".tif" && e != ".tiff" && e != ".exr")
    throw UsageError("-o " + output + ": the extension must be .png, .tif, .tiff or .exr");
}

}  // namespace

CLI::App* addRenderCommand(CLI::App& app, RenderArgs& a) {
  CLI::App* cmd = app.add_subcommand(
      "render",
      "Render a .octv file (parallel projection) by raycasting or 3D texture mapping to PNG,\n"
      "TIFF or EXR.");
  cmd->add_option("file", a.file, "the .octv file")->required();
  cmd->add_option("-o,--output", a.output, "image to write: .png, .tif or .exr (float RGBA)")
      ->required();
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
  cmd->add_flag("--no-shading", a.noShading, "classify only, no lighting");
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

int runRender(const RenderArgs& a) {
  if (a.frames < 1 || a.frames > 100000) throw UsageError("--frames must lie in 1..100000");
  if (a.threads < 0) throw UsageError("--threads must be 0 (every core) or more");
  if (a.supersample < 1 || a.supersample > 8) throw UsageError("--supersample must lie in 1..8");
  // Paths written at the end are checked now, so that a bad one costs no rendering.
  if (!a.statsJson.empty()) checkWritable(a.statsJson, "--stats-json");
  std::unique_ptr<tbb::global_control> threads;
  if (a.threads > 0)
    threads = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                    size_t(a.threads));
  const auto t0 = std::chrono::steady_clock::now();
  auto file = format::OctvFile::open(a.file);
  const double openSeconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  const format::FileHeader& h = file->header();
  const RenderSetup setup = setupFromArgs(a, h);
  const bool tm = isTextureMapping(a);
  FrameOptions frame = frameFromArgs(a);
  // Supersampling: N times the pixels over the same view; makeViewGrid shrinks the
  // pixel by N, so the N x N sub-pixel centres average to the output pixel's centre.
  const int n = a.supersample;
  if (frame.camera.width * n > 16384 || frame.camera.height * n > 16384)
    throw UsageError("--size '" + a.size + "' times --supersample " + std::to_string(n) +
                     " exceeds 16384 pixels a side");
  Image compareTo;
  if (!a.compare.empty()) {
    compareTo = readImage(a.compare);
    if (compareTo.width() != frame.camera.width || compareTo.height() != frame.camera.height)
      throw UsageError("--compare " + a.compare + " is " + std::to_string(compareTo.width()) + "x" +
                       std::to_string(compareTo.height()) + " but the frames are " +
                       std::to_string(frame.camera.width) + "x" +
                       std::to_string(frame.camera.height) + " (--size)");
  }
  frame.camera.width *= uint32_t(n);
  frame.camera.height *= uint32_t(n);
  frame.camera.pan *= double(n);
  // Checked before the (possibly long) setup.
  checkImageExtension(a.output);

  // One of two renderers; the frame loop below is the same for both.
  std::unique_ptr<Renderer> rc;
  std::unique_ptr<TmRenderer> tmr;
  if (tm) {
    tmr = std::make_unique<TmRenderer>(*file, tmSetupFrom(a, setup));
  } else {
    rc = std::make_unique<Renderer>(*file, setup);
  }
  const SetupStats& ss = tm ? tmr->setupStats() : rc->setupStats();
  if (!a.quiet && (a.stats || ss.selectionNote.find("derived") != std::string::npos))
    std::fprintf(stderr, "octrender: %s\n", ss.selectionNote.c_str());
  // The accuracy yardstick: the whole-volume raycaster with the same settings.
  std::unique_ptr<Renderer> reference;
  if (a.compareReference || (tm && a.stats)) {
    RenderSetup rs = setup;
    rs.method = RcMethod::kReference;
    reference = std::make_unique<Renderer>(*file, rs);
  }
  const bool print = a.stats && !a.quiet;

  nlohmann::json frames = nlohmann::json::array();
  Image img, truth, rendered;  // rendered: the supersampled frame before downsampling
  uint64_t templateBytes = 0;
  for (int f = 0; f < a.frames; ++f) {
    FrameOptions fr = frame;
    fr.camera.azimuthDeg = a.azimuth + a.orbit * f / a.frames;
    nlohmann::json j;
    if (tm) {
      TmFrameStats st;
      tmr->render(fr, n > 1 ? rendered : img, &st);
      templateBytes = st.templateBytes;
      j = frameJson(st);
      if (print) printFrame(f, st);
    } else {
      FrameStats st;
      rc->render(fr, n > 1 ? rendered : img, &st);
      templateBytes = st.templateBytes;
      j = frameJson(st);
      if (print) printFrame(f, st);
    }
    if (n > 1) img = downsample(rendered, n);
    writeImage(img, framePath(a.output, f, a.frames));
    if (reference) {
      // The truth marches every ray to its end, as texture mapping does.
      FrameOptions all = fr;
      all.earlyTermination = false;
      reference->render(all, n > 1 ? rendered : truth);
      if (n > 1) truth = downsample(rendered, n);
      reportDifference(j, "reference", f, "the reference raycaster", compareImages(img, truth),
                       !a.quiet && (a.stats || a.compareReference));
    }
    if (!a.compare.empty())
      reportDifference(j, "compare", f, a.compare, compareImages(img, compareTo), !a.quiet);
    frames.push_back(j);
  }
  if (print)
    std::printf(
        "setup: open %.2f ms, selection %.2f ms; brick cache: budget %.0f MiB, peak %.1f MiB "
        "(%.2f bytes per voxel of the volume), %llu bricks loaded, %llu evicted, %llu gradient "
        "tiles, %llu raw bricks read (%.1f MiB decompressed), %.2f ms loading (CPU); %llu "
        "blocks (%llu projected)%s; peak RSS %.0f MiB\n",
        1e3 * openSeconds, 1e3 * ss.openSeconds, double(ss.cache.budgetBytes) / 1048576.0,
        double(ss.cache.peakResidentBytes) / 1048576.0,
        double(ss.cache.peakResidentBytes) / (double(h.dims[0]) * h.dims[1] * h.dims[2]),
        (unsigned long long)ss.cache.bricksLoaded, (unsigned long long)ss.cache.bricksEvicted,
        (unsigned long long)ss.cache.gradientTiles, (unsigned long long)ss.cache.bricksDecompressed,
        double(ss.cache.bytesDecompressed) / 1048576.0, 1e3 * ss.cache.loadSeconds,
        (unsigned long long)ss.blocks, (unsigned long long)ss.projectedBlocks,
        tm ? (", " + std::to_string(tmr->textureBytes() >> 20) + " MiB of textures").c_str() : "",
        peakRssMiB());
  if (!a.statsJson.empty()) {
    nlohmann::json j = {{"file", a.file},
                        {"method", a.method},
                        {"selection", ss.selectionNote},
                        {"open_ms", 1e3 * openSeconds},
                        {"extract_ms", 1e3 * ss.cache.loadSeconds},
                        {"bricks_decompressed", ss.cache.bricksDecompressed},
                        {"bytes_decompressed", ss.cache.bytesDecompressed},
                        {"blocks", ss.blocks},
                        {"projected_blocks", ss.projectedBlocks},
                        {"bytes_held", ss.cache.peakResidentBytes},
                        {"memory_budget_bytes", ss.cache.budgetBytes},
                        {"cache_peak_bytes", ss.cache.peakResidentBytes},
                        {"bricks_loaded", ss.cache.bricksLoaded},
                        {"bricks_evicted", ss.cache.bricksEvicted},
                        {"gradient_tiles", ss.cache.gradientTiles},
                        {"peak_rss_mib", peakRssMiB()},
                        {"supersample", n},
                        {"octree_bytes", h.nodes.bytes},
                        {"image_bytes", uint64_t(frame.camera.width) * frame.camera.height * 16},
                        {"template_bytes", templateBytes},
                        {"frames", frames}};
    if (tm) j["texture_bytes"] = tmr->textureBytes();
    writeTextAtomically(a.statsJson, j.dump(2) + "\n");
  }
  return 0;
}

}  // namespace octvol::tools
