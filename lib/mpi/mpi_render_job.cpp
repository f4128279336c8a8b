#include "lib/mpi/mpi_render_job.h"

#include <tbb/global_control.h>

#include <algorithm>
#include <chrono>
#include <memory>
#include <numeric>

#include "format/error.h"
#include "format/reader.h"
#include "format/run_files.h"
#include "lib/image/downsample.h"
#include "lib/image/metrics.h"
#include "lib/mpi/rank_failure.h"
#include "lib/rc/renderer.h"
#include "lib/render/frame_report.h"
#include "lib/render/frame_writer.h"
#include "lib/render/level_of_detail.h"
#include "lib/render/render_job.h"
#include "lib/render/supersample.h"
#include "lib/util/peak_rss.h"
#include "lib/util/text_file.h"

namespace octvol::mpi {

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// One rank's figures, gathered on rank 0 (all doubles: one MPI type). Per frame, then
// summed over the run.
struct RankFigures {
  double renderSeconds = 0, compositeSeconds = 0;
  double bytesSent = 0, messages = 0, pixelsComposited = 0;
  double bricksLoaded = 0, blockTiles = 0, samples = 0;
  // The part (fixed for the run) and the process.
  double blocks = 0, cost = 0, peakRssMiB = 0;

  void add(const RankFigures& f) {
    renderSeconds += f.renderSeconds, compositeSeconds += f.compositeSeconds;
    bytesSent += f.bytesSent, messages += f.messages, pixelsComposited += f.pixelsComposited;
    bricksLoaded += f.bricksLoaded, blockTiles += f.blockTiles, samples += f.samples;
    blocks = f.blocks, cost = f.cost, peakRssMiB = std::max(peakRssMiB, f.peakRssMiB);
  }
};
constexpr int kFigures = int(sizeof(RankFigures) / sizeof(double));
static_assert(sizeof(RankFigures) == kFigures * sizeof(double));

std::vector<RankFigures> gather(MPI_Comm comm, int rank, int ranks, const RankFigures& mine) {
  std::vector<RankFigures> all(rank == 0 ? size_t(ranks) : 0);
  MPI_Gather(&mine, kFigures, MPI_DOUBLE, rank == 0 ? all.data() : nullptr, kFigures, MPI_DOUBLE, 0,
             comm);
  return all;
}

// max / mean of one figure over the ranks (1 when all are 0).
double imbalance(const std::vector<RankFigures>& ranks, double RankFigures::*field) {
  double most = 0, sum = 0;
  for (const RankFigures& r : ranks) most = std::max(most, r.*field), sum += r.*field;
  return sum > 0 ? most / (sum / double(ranks.size())) : 1.0;
}

void refuseWhatPartsCannotDraw(const RenderOptions& o) {
  if (isTextureMapping(o.method))
    throw UsageError("--method " + std::string(renderMethodName(o.method)) +
                     ": texture mapping renders on one process (octrender render); across "
                     "processes use rc, rc-brute or reference");
  if (o.frame.rays.spacing != 1)
    throw UsageError(
        "--ray-spacing: rays sparser than pixels need the whole image to choose the "
        "pixels that cast their own rays; across processes use --ray-spacing 1");
}

// Without --memory, the ranks on one machine share its default budget (a quarter
// of its memory), rather than each taking a quarter.
uint64_t defaultBudgetPerRank(MPI_Comm comm) {
  MPI_Comm node;
  MPI_Comm_split_type(comm, MPI_COMM_TYPE_SHARED, 0, MPI_INFO_NULL, &node);
  int local = 1;
  MPI_Comm_size(node, &local);
  MPI_Comm_free(&node);
  return std::max<uint64_t>(1, defaultMemoryBudget() / uint64_t(std::max(local, 1)));
}

// The MIP result composited raw (renderer.h), coloured by the transfer function.
void classifyMaxima(const TransferFunction& tf, Image& image) {
  std::vector<float>& d = image.data();
  for (size_t i = 0; i < d.size(); i += 4) classifyMaximum(tf, d[i], d[i + 3], &d[i]);
}

// One raycaster drawing this rank's part, and the frame composited from every part.
class PartRenderer {
 public:
  PartRenderer(const format::OctvFile& file, RenderSetup setup, int rank, int ranks)
      : tf_(setup.transferFunction) {
    setup.share = BlockShare{rank, ranks};
    renderer_ = std::make_unique<Renderer>(file, std::move(setup));
  }
  Renderer& renderer() { return *renderer_; }
  // Collective: this rank's part (inside together(), so a failure reaches every
  // rank), then the composite; `whole` is the frame on rank 0.
  void render(MPI_Comm comm, int rank, const FrameOptions& frame, ImageCompositor& compositor,
              Image& whole, FrameStats& stats, RankFigures& figures,
              WorkCounter* progress = nullptr) {
    together(comm, [&] { renderer_->render(frame, part_, &stats, progress); });
    figures.renderSeconds += stats.wallSeconds;  // its own work, not the wait for others
    CompositeStats cs;
    compositor.composite(part_, renderer_->partOrder(frame.camera), frame.mip, whole, cs);
    if (rank == 0 && frame.mip) classifyMaxima(tf_, whole);
    figures.compositeSeconds += cs.seconds;
    figures.bytesSent += double(cs.bytesSent);
    figures.messages += double(cs.messages);
    figures.pixelsComposited += double(cs.pixelsComposited);
    figures.bricksLoaded += double(stats.cache.bricksLoaded);
    figures.blockTiles += double(stats.blocksProjected);
    figures.samples += double(stats.samples);
  }

 private:
  TransferFunction tf_;
  std::unique_ptr<Renderer> renderer_;
  Image part_;
};

void printRanks(const RenderConsole& console, const std::vector<RankFigures>& ranks, int frames,
                CompositeSchedule schedule) {
  console.print(
      "ranks: %d (the frame and setup lines are rank 0's part), composited by %s; "
      "imbalance (max/mean): render %.2f, blocks %.2f, "
      "cost %.2f, samples %.2f\n",
      int(ranks.size()), scheduleName(schedule), imbalance(ranks, &RankFigures::renderSeconds),
      imbalance(ranks, &RankFigures::blocks), imbalance(ranks, &RankFigures::cost),
      imbalance(ranks, &RankFigures::samples));
  for (size_t r = 0; r < ranks.size(); ++r) {
    const RankFigures& f = ranks[r];
    console.print(
        "rank %zu: %.0f blocks, %.0f bricks loaded, %.0f samples; render %.1f ms, "
        "composite %.1f ms, sent %.2f MB in %.0f messages (per frame); peak RSS "
        "%.0f MiB\n",
        r, f.blocks, f.bricksLoaded, f.samples, 1e3 * f.renderSeconds / frames,
        1e3 * f.compositeSeconds / frames, f.bytesSent / frames / 1e6, f.messages / frames,
        f.peakRssMiB);
  }
}

nlohmann::json ranksJson(const std::vector<RankFigures>& ranks, int frames,
                         CompositeSchedule schedule) {
  nlohmann::json per = nlohmann::json::array();
  for (size_t r = 0; r < ranks.size(); ++r) {
    const RankFigures& f = ranks[r];
    per.push_back({{"rank", r},
                   {"blocks", uint64_t(f.blocks)},
                   {"part_cost", f.cost},
                   {"bricks_loaded", uint64_t(f.bricksLoaded)},
                   {"block_tiles", uint64_t(f.blockTiles)},
                   {"samples", uint64_t(f.samples)},
                   {"render_ms", 1e3 * f.renderSeconds / frames},
                   {"composite_ms", 1e3 * f.compositeSeconds / frames},
                   {"bytes_sent", f.bytesSent / frames},
                   {"messages", f.messages / frames},
                   {"pixels_composited", f.pixelsComposited / frames},
                   {"peak_rss_mib", f.peakRssMiB}});
  }
  return {{"ranks", ranks.size()},
          {"composite", scheduleName(schedule)},
          {"imbalance",
           {{"render", imbalance(ranks, &RankFigures::renderSeconds)},
            {"blocks", imbalance(ranks, &RankFigures::blocks)},
            {"cost", imbalance(ranks, &RankFigures::cost)},
            {"samples", imbalance(ranks, &RankFigures::samples)}}},
          {"per_rank", per}};
}

// --progressive: frame 0 from coarser levels first, each composited and written to
// the first frame's path by rank 0 as soon as it is drawn, from two levels above
// `chosen` (or the coarsest) down to the one above it (as renderFrames() does).
std::vector<RunFigures::Refinement> renderPreviews(
    const RenderOptions& o, const format::OctvFile& file, const RenderSetup& full, int chosen,
    const FrameOptions& frame, ImageCompositor& compositor, MPI_Comm comm, Clock::time_point t0,
    const RenderConsole& console) {
  int rank = 0, ranks = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &ranks);
  std::vector<RunFigures::Refinement> done;
  const int first = std::min(file.levelCount() - 1, chosen + 2);
  Image rendered, img;
  for (int k = first; k > chosen; --k) {
    std::unique_ptr<PartRenderer> r;
    together(comm, [&] {
      r = std::make_unique<PartRenderer>(file.levelOf(k), setupForLevel(file, full, k), rank,
                                         ranks);
    });
    FrameStats st;
    RankFigures unused;
    r->render(comm, rank, frame, compositor, o.supersample > 1 ? rendered : img, st, unused);
    together(comm, [&] {
      if (rank != 0) return;
      if (o.supersample > 1) img = downsample(rendered, o.supersample);
      const std::string path = framePath(o.output, 0, o.frames);
      writeImage(img, path, {.overwrite = o.force || !done.empty(), .background = o.background});
      done.push_back({k, since(t0)});
      if (!o.quiet)
        console.tell(path + ": level " + std::to_string(k) + " drawn and written after " +
                     std::to_string(int(1e3 * done.back().seconds)) + " ms; refining");
    });
  }
  return done;
}

}  // namespace

void renderFramesMpi(const RenderOptions& o, CompositeSchedule requested, MPI_Comm comm,
                     const RenderConsole& console) {
  OCTVOL_CHECK(o.frames >= 1 && o.supersample >= 1 && o.supersample <= 8);
  int rank = 0, ranks = 1;
  MPI_Comm_rank(comm, &rank);
  MPI_Comm_size(comm, &ranks);
  const bool lead = rank == 0;
  const CompositeSchedule schedule = scheduleFor(requested, ranks);
  ImageCompositor compositor(comm, schedule);
  together(comm, [&] { refuseWhatPartsCannotDraw(o); });  // every rank refuses alike

  // Rank 0 writes: its outputs are checked against the inputs before anything renders.
  together(comm, [&] {
    if (!lead) return;
    format::RunFiles files(o.force);
    files.addInput(o.file, "the volume rendered");
    files.addInput(o.compare, "the --compare image");
    files.addInput(o.transferFunctionFile, "the --tf transfer function");
    for (int f = 0; f < o.frames; ++f)
      files.addOutput(framePath(o.output, f, o.frames),
                      o.frames > 1 ? "-o (frame " + std::to_string(f) + ")" : std::string("-o"));
    if (!o.statsJson.empty()) files.addOutput(o.statsJson, "--stats-json");
    checkImageExtension(o.output);
  });
  if (lead && console.progress) console.progress->framesDone(0, o.frames);
  std::unique_ptr<tbb::global_control> threads;
  if (o.threads > 0)
    threads = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                    size_t(o.threads));
  const auto t0 = Clock::now();
  const int n = o.supersample;
  FrameOptions frame = o.frame;
  frame.camera = supersampledCamera(o.frame.camera, n);

  std::unique_ptr<format::OctvFile> file;
  std::unique_ptr<PartRenderer> rc, reference;
  Image compareTo;
  LodChoice lod;
  double openSeconds = 0;
  RankFigures mine;
  RenderSetup full;
  const uint64_t rankBudget = defaultBudgetPerRank(comm);  // collective: outside together()
  together(comm, [&] {
    file = format::OctvFile::open(o.file);
    openSeconds = since(t0);
    full = renderSetup(o, *file);
    if (full.memoryBudget == 0) full.memoryBudget = rankBudget;
    lod = chooseLevel(*file, frame.camera, o.lod);
    rc = std::make_unique<PartRenderer>(file->levelOf(lod.level),
                                        setupForLevel(*file, full, lod.level), rank, ranks);
  });
  const int ruleLevel = lod.level;
  // Progressive frames draw the level whose bricks every rank's part holds whole
  // in its budget (as one process does with its whole scene).
  const uint64_t budget = full.memoryBudget ? full.memoryBudget : defaultMemoryBudget();
  while (o.progressive && lod.level + 1 < file->levelCount()) {
    int over = rc->renderer().sceneBytes() > budget;
    MPI_Allreduce(MPI_IN_PLACE, &over, 1, MPI_INT, MPI_MAX, comm);
    if (!over) break;
    if (lead && !o.quiet)
      console.tell("level " + std::to_string(lod.level) +
                   "'s bricks exceed a rank's memory budget (" + std::to_string(budget >> 20) +
                   " MiB): frames draw level " + std::to_string(lod.level + 1));
    ++lod.level;
    lod.voxelPixels *= 2;
    together(comm, [&] {
      rc = std::make_unique<PartRenderer>(file->levelOf(lod.level),
                                          setupForLevel(*file, full, lod.level), rank, ranks);
    });
  }
  together(comm, [&] {
    const format::OctvFile& level = file->levelOf(lod.level);
    if (o.compareReference) {
      RenderSetup rs = setupForLevel(*file, full, lod.level);
      rs.method = RcMethod::kReference;
      reference = std::make_unique<PartRenderer>(level, rs, rank, ranks);
    }
    if (lead && !o.compare.empty()) compareTo = compareImageOf(o);
    const BlockPartition& parts = *rc->renderer().partition();
    mine.blocks = double(rc->renderer().setupStats().projectedBlocks);
    mine.cost = parts.cost(rank);
  });
  const SetupStats& ss = rc->renderer().setupStats();
  if (lead && !o.quiet)
    if (const auto remark = selectionRemark(ss, o.stats)) console.tell(*remark);

  RunFigures run;
  if (o.progressive)
    run.refinements =
        renderPreviews(o, *file, full, lod.level, frame, compositor, comm, t0, console);
  const std::string firstPath = framePath(o.output, 0, o.frames);
  const bool previewed = !run.refinements.empty();
  FrameReport report(console, lead && o.stats && !o.quiet);
  FrameWriter writer(1, [&](const Image& image, const std::string& path) {
    writeImage(
        image, path,
        {.overwrite = o.force || (previewed && path == firstPath), .background = o.background});
  });
  int reported = 0;
  auto reportWritten = [&](int written) {
    while (console.progress && reported < written)
      console.progress->framesDone(++reported, o.frames);
  };
  std::vector<RankFigures> perRank(lead ? size_t(ranks) : 0);
  Image img, truth, rendered;
  const auto framesStart = Clock::now();
  auto firstHandedOver = framesStart;
  for (int f = 0; f < o.frames; ++f) {
    FrameOptions fr = frame;
    fr.camera.azimuthDeg = o.frame.camera.azimuthDeg + o.orbitDeg * f / o.frames;
    FrameStats st;
    RankFigures figures;
    // Rank 0's display follows its own part's tiles.
    WorkCounter* work = lead && console.progress ? &console.progress->frameWork : nullptr;
    if (work) {
      work->start(0);
      console.progress->frameStarted(f, o.frames);
    }
    rc->render(comm, rank, fr, compositor, n > 1 ? rendered : img, st, figures, work);
    together(comm, [&] {
      file->checkIntact();  // zeros read from a file cut short are no image
      if (lead && n > 1) img = downsample(rendered, n);
    });
    if (reference) {
      FrameOptions all = fr;
      all.earlyTermination = false;  // the truth marches every ray to its end
      FrameStats rst;
      RankFigures unused;
      reference->render(comm, rank, all, compositor, n > 1 ? rendered : truth, rst, unused);
      together(comm, [&] {
        if (lead && n > 1) truth = downsample(rendered, n);
      });
    }
    figures.blocks = mine.blocks, figures.cost = mine.cost, figures.peakRssMiB = peakRssMiB();
    const std::vector<RankFigures> frameRanks = gather(comm, rank, ranks, figures);
    together(comm, [&] {
      if (!lead) return;
      for (int r = 0; r < ranks; ++r) perRank[size_t(r)].add(frameRanks[size_t(r)]);
      report.addFrame(f, st);  // rank 0's own part
      if (reference)
        report.addDifference("reference", "the reference raycaster", compareImages(img, truth),
                             !o.quiet && (o.stats || o.compareReference));
      if (!o.compare.empty())
        report.addDifference("compare", o.compare, compareAsWritten(img, compareTo, o.background),
                             !o.quiet);
      if (f == 0) firstHandedOver = Clock::now();
      writer.write(img, framePath(o.output, f, o.frames));
      reportWritten(writer.framesWritten());
    });
  }
  together(comm, [&] {
    if (!lead) return;
    writer.finish();
    reportWritten(o.frames);
    addRunFigures(o, *file, lod, ruleLevel, frame.camera, openSeconds, since(framesStart),
                  std::chrono::duration<double>(firstHandedOver - t0).count(), writer, report, run);
    if (o.stats && !o.quiet) {
      report.printSetup(run, ss);
      printRanks(console, perRank, o.frames, schedule);
      report.printWriting(run, o.frames);
    }
    if (!o.statsJson.empty()) {
      nlohmann::json j = report.json(run, ss);
      j.update(ranksJson(perRank, o.frames, schedule));
      writeTextAtomically(o.statsJson, j.dump(2) + "\n", o.force);
    }
  });
}

}  // namespace octvol::mpi
