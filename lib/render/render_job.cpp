#include "lib/render/render_job.h"

#include <tbb/global_control.h>

#include <cctype>
#include <chrono>
#include <cstdio>
#include <filesystem>
#include <memory>

#include "format/error.h"
#include "format/reader.h"
#include "format/run_files.h"
#include "lib/image/background.h"
#include "lib/image/downsample.h"
#include "lib/image/image.h"
#include "lib/image/metrics.h"
#include "lib/rc/renderer.h"
#include "lib/render/frame_renderer.h"
#include "lib/render/frame_report.h"
#include "lib/render/frame_writer.h"
#include "lib/render/level_of_detail.h"
#include "lib/render/real_values.h"
#include "lib/render/supersample.h"
#include "lib/shade/label_classifier.h"
#include "lib/tm/tm_renderer.h"
#include "lib/util/text_file.h"

namespace octvol {

// "out.png" -> "out_0003.png" for frame 3 of several.
std::string framePath(const std::string& output, int frame, int frames) {
  if (frames == 1) return output;
  std::filesystem::path p(output);
  char num[16];
  std::snprintf(num, sizeof(num), "_%04d", frame);
  return (p.parent_path() / (p.stem().string() + num + p.extension().string())).string();
}

void checkImageExtension(const std::string& output) {
  std::string e;
  for (char c : std::filesystem::path(output).extension().string())
    e += char(std::tolower(static_cast<unsigned char>(c)));
  if (e != ".png" && e != ".tif" && e != ".tiff" && e != ".exr")
    throw UsageError("-o " + output + ": the extension must be .png, .tif, .tiff or .exr");
}

RenderSetup renderSetup(const RenderOptions& o, const format::OctvFile& file) {
  RenderSetup setup;
  setup.method = o.method == RenderMethod::kRcBrute     ? RcMethod::kBrute
                 : o.method == RenderMethod::kReference ? RcMethod::kReference
                                                        : RcMethod::kTemplate;
  if (o.labels || !o.lut.empty() ||
      (file.labels() && o.transferFunctionFile.empty() && o.preset.empty() && !o.window &&
       !o.frame.mip)) {
    setup.labels = labelColours(o, file);
    setup.transferFunction = LabelClassifier::support(*setup.labels);
  } else {
    setup.transferFunction = runTransferFunction(o, file);
  }
  setup.selection = o.selection;
  setup.gradient = o.gradient;
  setup.subvolumeLo = o.subvolumeLo;
  setup.subvolumeHi = o.subvolumeHi;
  setup.space = o.space;
  // Any positive budget, however small, is a budget (0 means the default).
  if (o.memoryMB > 0) setup.memoryBudget = std::max<uint64_t>(1, uint64_t(o.memoryMB * 1048576.0));
  return setup;
}

Image compareImageOf(const RenderOptions& o) {
  const CameraSpec& c = o.frame.camera;
  Image image = readImage(o.compare);
  if (image.width() != c.width || image.height() != c.height)
    throw UsageError("--compare " + o.compare + " is " + std::to_string(image.width()) + "x" +
                     std::to_string(image.height()) + " but the frames are " +
                     std::to_string(c.width) + "x" + std::to_string(c.height) + " (--size)");
  compositeOver(image, o.background);
  return image;
}

ImageDifference compareAsWritten(const Image& frame, const Image& compareTo,
                                 const Background& background) {
  if (background.transparent) return compareImages(frame, compareTo);
  return compareImages(compositedOver(frame, background), compareTo);
}

void addRunFigures(const RenderOptions& o, const format::OctvFile& file, const LodChoice& lod,
                   int ruleLevel, const CameraSpec& camera, double openSeconds,
                   double framesSeconds, double firstHandedOver, const FrameWriter& writer,
                   FrameReport& report, RunFigures& run) {
  const format::OctvFile& level = file.levelOf(lod.level);
  run.file = o.file;
  run.level = lod.level;
  run.levels = file.levelCount();
  run.lod = o.lod.level ? std::to_string(*o.lod.level) : "auto";
  run.voxelPixels = lod.voxelPixels;
  run.ruleLevel = ruleLevel;
  run.method = renderMethodName(o.method);
  run.openSeconds = openSeconds;
  run.supersample = o.supersample;
  run.octreeBytes = level.header().nodes.bytes;
  run.voxels = uint64_t(level.dims().x) * level.dims().y * level.dims().z;
  run.imageBytes = uint64_t(camera.width) * camera.height * 16;
  run.framesSeconds = framesSeconds;
  run.writeWaitSeconds = writer.drainSeconds();
  const std::vector<FrameWriter::FrameTimes> times = writer.times();
  for (size_t f = 0; f < times.size(); ++f) {
    report.addWriteTimes(int(f), times[f].writeSeconds, times[f].writeCpuSeconds,
                         times[f].waitSeconds);
    run.writeSeconds += times[f].writeSeconds;
    run.writeCpuSeconds += times[f].writeCpuSeconds;
    run.writeWaitSeconds += times[f].waitSeconds;
  }
  // The chosen level's first image is complete once the writer has written it.
  if (o.progressive && !times.empty())
    run.refinements.push_back(
        {lod.level, firstHandedOver + times[0].waitSeconds + times[0].writeSeconds});
}

namespace {

// Frames handed to the writer and not yet written: one is written while the next
// renders (measured in bench/turntable_bench.py).
constexpr int kFramesInFlight = 1;

// --progressive: frame 0 from coarser levels first, each written to the first
// frame's path as soon as it is drawn (atomically: a reader sees one whole image),
// from two levels above `chosen` (or the coarsest) down to the one above it.
std::vector<RunFigures::Refinement> renderPreviews(const RenderOptions& o,
                                                   const format::OctvFile& file,
                                                   const RenderSetup& full, int chosen,
                                                   const FrameOptions& frame,
                                                   std::chrono::steady_clock::time_point t0,
                                                   const RenderConsole& console) {
  std::vector<RunFigures::Refinement> done;
  const int first = std::min(file.levelCount() - 1, chosen + 2);
  Image rendered, img;
  for (int k = first; k > chosen; --k) {
    const RenderSetup setup = setupForLevel(file, full, k);
    FrameOptions fr = frame;
    if (isTextureMapping(o.method)) {
      TmRenderer r(file.levelOf(k), tmSetup(o, setup));
      r.render(fr, o.supersample > 1 ? rendered : img);
    } else {
      Renderer r(file.levelOf(k), setup);
      r.render(fr, o.supersample > 1 ? rendered : img);
    }
    if (o.supersample > 1) img = downsample(rendered, o.supersample);
    const std::string path = framePath(o.output, 0, o.frames);
    // The first preview creates the file (or replaces it with --force); each later
    // image replaces this run's own.
    writeImage(img, path, {.overwrite = o.force || !done.empty(), .background = o.background});
    const double at = std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
    done.push_back({k, at});
    if (!o.quiet)
      console.tell(path + ": level " + std::to_string(k) + " drawn and written after " +
                   std::to_string(int(1e3 * at)) + " ms; refining");
  }
  return done;
}

}  // namespace

void renderFrames(const RenderOptions& o, const RenderConsole& console) {
  OCTVOL_CHECK(o.frames >= 1 && o.supersample >= 1 && o.supersample <= 8);
  // Every file the run writes is checked now, against the files it reads and each
  // other, so that a bad one costs no rendering and no output destroys an input.
  format::RunFiles files(o.force);
  files.addInput(o.file, "the volume rendered");
  files.addInput(o.compare, "the --compare image");
  files.addInput(o.transferFunctionFile, "the --tf transfer function");
  for (int f = 0; f < o.frames; ++f)
    files.addOutput(framePath(o.output, f, o.frames),
                    o.frames > 1 ? "-o (frame " + std::to_string(f) + ")" : std::string("-o"));
  if (!o.statsJson.empty()) files.addOutput(o.statsJson, "--stats-json");
  checkImageExtension(o.output);
  if (console.progress) console.progress->framesDone(0, o.frames);
  std::unique_ptr<tbb::global_control> threads;
  if (o.threads > 0)
    threads = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                    size_t(o.threads));
  const auto t0 = std::chrono::steady_clock::now();
  auto file = format::OctvFile::open(o.file);
  const double openSeconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();

  const RenderSetup fullSetup = renderSetup(o, *file);
  const bool tm = isTextureMapping(o.method);
  const Image compareTo = o.compare.empty() ? Image() : compareImageOf(o);
  const int n = o.supersample;
  FrameRenderer renderer(o, *file, fullSetup, console);
  const FrameOptions frame = renderer.frameAt(0);
  const LodChoice& lod = renderer.lod();
  const format::OctvFile& level = file->levelOf(lod.level);

  RunFigures run;
  if (o.progressive)
    run.refinements = renderPreviews(o, *file, fullSetup, lod.level, frame, t0, console);
  const SetupStats& ss = renderer.setupStats();
  if (!o.quiet)
    if (const auto remark = selectionRemark(ss, o.stats)) console.tell(*remark);
  // The accuracy yardstick: the whole-volume raycaster with the same settings.
  std::unique_ptr<Renderer> reference;
  if (o.compareReference || (tm && o.stats)) {
    RenderSetup rs = setupForLevel(*file, fullSetup, lod.level);
    rs.method = RcMethod::kReference;
    reference = std::make_unique<Renderer>(level, rs);
  }

  FrameReport report(console, o.stats && !o.quiet);
  // Frame f's file is encoded and written on the writer's thread while frame f+1
  // renders; the progress display hears of a frame once its file is complete.
  // Frame 0's file is this run's own once a preview has written it.
  const std::string firstPath = framePath(o.output, 0, o.frames);
  const bool previewed = !run.refinements.empty();
  FrameWriter writer(kFramesInFlight, [&](const Image& image, const std::string& path) {
    writeImage(
        image, path,
        {.overwrite = o.force || (previewed && path == firstPath), .background = o.background});
  });
  int reported = 0;
  auto reportWritten = [&](int written) {
    while (console.progress && reported < written)
      console.progress->framesDone(++reported, o.frames);
  };
  Image img, truth, rendered;  // rendered: the supersampled reference before downsampling
  const auto framesStart = std::chrono::steady_clock::now();
  auto firstHandedOver = framesStart;
  for (int f = 0; f < o.frames; ++f) {
    const FrameOptions fr = renderer.frameAt(f);
    WorkCounter* work = console.progress ? &console.progress->frameWork : nullptr;
    if (work) {
      work->start(0);
      console.progress->frameStarted(f, o.frames);
    }
    renderer.render(f, img, &report, work);
    if (reference) {
      // The truth marches every ray to its end, as texture mapping does, and for
      // texture mapping (which shades by the formula in its shader) shades exactly.
      FrameOptions all = fr;
      all.earlyTermination = false;
      all.rays = RayDensity{};  // and one ray per pixel
      if (tm) all.exactShading = true;
      reference->render(all, n > 1 ? rendered : truth);
      if (n > 1) truth = downsample(rendered, n);
      report.addDifference("reference", "the reference raycaster", compareImages(img, truth),
                           !o.quiet && (o.stats || o.compareReference));
    }
    if (!o.compare.empty())
      report.addDifference("compare", o.compare, compareAsWritten(img, compareTo, o.background),
                           !o.quiet);
    // Compared above, before the writer takes the image (it gives back a buffer to reuse).
    if (f == 0) firstHandedOver = std::chrono::steady_clock::now();
    writer.write(img, framePath(o.output, f, o.frames));
    reportWritten(writer.framesWritten());
  }
  writer.finish();
  const double framesSeconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - framesStart).count();
  reportWritten(o.frames);

  addRunFigures(o, *file, lod, renderer.ruleLevel(), frame.camera, openSeconds, framesSeconds,
                std::chrono::duration<double>(firstHandedOver - t0).count(), writer, report, run);
  if (tm) run.textureBytes = renderer.textureBytes();
  if (o.stats && !o.quiet) {
    report.printSetup(run, ss);
    report.printWriting(run, o.frames);
  }
  if (!o.statsJson.empty())
    writeTextAtomically(o.statsJson, report.json(run, ss).dump(2) + "\n", o.force);
}

}  // namespace octvol
