#include "lib/rc/renderer.h"

#include <tbb/combinable.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/global_control.h>
#include <tbb/parallel_for.h>
#include <tbb/task_arena.h>
#if defined(__x86_64__) || defined(__i386__)
#include <x86intrin.h>
#endif

#include <algorithm>
#include <array>
#include <chrono>
#include <cstring>
#include <glm/common.hpp>
#include <glm/vector_relational.hpp>
#include <numeric>

#include "format/error.h"
#include "format/voxel_type.h"
#include "lib/blocks/block_scene.h"
#include "lib/rc/ray_march.h"
#include "lib/rc/rc_template.h"
#include "lib/rc/sparse_rays.h"

namespace octvol {

namespace {

using Clock = std::chrono::steady_clock;
constexpr int kTile = 32;

// Early termination: a ray stops once it has less than 1/512 of its light left to
// gather, under half of one 8-bit step (1/255). What it leaves out then changes no
// channel by more than 1/255, and the same holds for a ray marched in parts by
// several processes, each part stopping on its own (lib/image/composite.h): so an
// image composited from parts matches the one-process image within 1/255.
constexpr float kOpaque = 1.0f - 1.0f / 512.0f;

double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// Phase accounting inside tiles reads a tick counter thousands of times a frame:
// the x86 time-stamp counter costs a fraction of a clock call. Ticks become seconds
// by the frame's own ratio of wall time to ticks.
inline uint64_t ticks() {
#if defined(__x86_64__) || defined(__i386__)
  return __rdtsc();
#else
  return uint64_t(Clock::now().time_since_epoch().count());
#endif
}

// One block as this frame projects it.
struct BlockJob {
  uint32_t block;       // index into the scene's blocks
  uint32_t brick;       // the brick holding it
  ClipBox box;          // its box, clipped
  PixelRect rect;       // pixels it may cover, clipped to the image
  glm::ivec3 shift;     // template displacement (kTemplate)
  bool placed = false;  // shift is set, and until templates are chosen rect is a window
  const RcTemplate* tmpl = nullptr;
};

struct PixelSpan {
  uint16_t x, y;  // within the tile
  KInterval k;
};

struct ThreadSums {
  uint64_t projection = 0, sampling = 0;  // ticks()
  uint64_t projected = 0, skipped = 0, samples = 0, rays = 0;
};

}  // namespace

void RayDensity::validate() const {
  if (!(spacing >= 0) || !std::isfinite(spacing))
    throw UsageError("the ray spacing must be a finite number of pixels >= 0 (0: auto)");
  if (!(refine >= 0) || !std::isfinite(refine))
    throw UsageError("the refinement threshold must be a finite number >= 0");
}

double RayDensity::pixels(const ViewGrid& grid) const {
  const double s = spacing > 0 ? spacing : grid.pixelsPerVoxel;
  return std::max(1.0, s);
}

void classifyMaximum(const TransferFunction& tf, float taken, float value, float* out) {
  const std::array<float, 4> c = taken > 0 ? tf.at(value) : std::array<float, 4>{0, 0, 0, 0};
  out[0] = c[0] * c[3], out[1] = c[1] * c[3], out[2] = c[2] * c[3], out[3] = c[3];
}

const char* rcMethodName(RcMethod m) {
  switch (m) {
    case RcMethod::kTemplate:
      return "rc";
    case RcMethod::kBrute:
      return "rc-brute";
    case RcMethod::kReference:
      return "reference";
  }
  return "?";
}

struct Renderer::Impl {
  const LevelFrame levelFrame;  // level 0's dims and world map, and the level drawn
  RenderSetup setup;
  std::unique_ptr<BlockScene> scene;
  // Scratch reused by every frame, one per thread.
  mutable tbb::enumerable_thread_specific<std::vector<PixelSpan>> spanScratch;
  // A sparse frame's rays and its mask of pixels cast again, reused by later frames.
  Image sparseImage;
  std::vector<uint8_t> sparseMask;
  // Where the frame being rendered counts its tiles (null: not counted).
  WorkCounter* progress = nullptr;

  Impl(const format::OctvFile& f, RenderSetup s) : levelFrame(f, s.space), setup(std::move(s)) {}

  // Composites the tile at (tx, ty) into the image, reading voxels of type T. With a
  // mask, only the pixels it marks cast rays and are written.
  template <class T>
  void renderTile(const FrameContext& ctx, const FrameOptions& frame,
                  const std::vector<BlockJob>& jobs, const std::vector<uint32_t>& list, int tx,
                  int ty, const uint8_t* mask, Image& image, ThreadSums& sums,
                  std::vector<PixelSpan>& spans) const {
    const ViewGrid& g = *ctx.grid;
    BrickCache& cache = scene->cache();
    const int x0 = tx * kTile, y0 = ty * kTile;
    const int w = std::min(kTile, int(g.width) - x0), h = std::min(kTile, int(g.height) - y0);
    auto cast = [&](int x, int y) {
      return !mask || mask[size_t(y0 + y) * g.width + size_t(x0 + x)];
    };
    PixelAccum acc[kTile * kTile];
    bool skip[kTile * kTile];  // pixels this pass does not cast
    int live = 0;              // pixels cast and not yet opaque
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        skip[y * kTile + x] = !cast(x, y);
        live += !skip[y * kTile + x];
      }
    if (live == 0) return;
    sums.rays += uint64_t(live);
    const bool stopEarly = frame.earlyTermination && !frame.mip;
    auto done = [&](int x, int y) {
      const int n = y * kTile + x;
      return skip[n] || (stopEarly && acc[n].a >= ctx.opaque);
    };
    auto opaque = [&](const PixelAccum& p) { return stopEarly && p.a >= ctx.opaque; };
    // Consecutive blocks often share a brick: keep it pinned across them.
    BrickCache::Pin pin;
    uint32_t pinned = 0;
    for (size_t n = 0; n < list.size(); ++n) {
      if (stopEarly && live == 0) {
        sums.skipped += list.size() - n;
        break;
      }
      const BlockJob& job = jobs[list[n]];
      ++sums.projected;
      // Block projection: which samples of each covered pixel lie in the block.
      uint64_t t = ticks();
      spans.clear();
      const int ia = std::max(job.rect.lo.x, x0), ib = std::min(job.rect.hi.x, x0 + w - 1);
      const int ja = std::max(job.rect.lo.y, y0), jb = std::min(job.rect.hi.y, y0 + h - 1);
      auto keep = [&](int i, int j, KInterval k) {
        trim(g, i, j, job.box, k);
        if (!k.empty()) spans.push_back({uint16_t(i - x0), uint16_t(j - y0), k});
      };
      for (int j = ja; j <= jb; ++j) {
        if (job.tmpl) {
          // job.rect lies inside the template's rectangle shifted by job.shift.
          const RcTemplate::Entry* e = &job.tmpl->at(ia - job.shift.x, j - job.shift.y);
          for (int i = ia; i <= ib; ++i, ++e) {
            if (e->span.empty() || done(i - x0, j - y0)) continue;
            if (e->certain)  // hit at every offset: paste, trim the ends
              keep(i, j, {e->span.k0 + job.shift.z, e->span.k1 + job.shift.z});
            else  // the rim: the block may or may not be hit here
              keep(i, j, intersectRay(g, i, j, job.box));
          }
        } else {
          for (int i = ia; i <= ib; ++i)
            if (!done(i - x0, j - y0)) keep(i, j, intersectRay(g, i, j, job.box));
        }
      }
      sums.projection += ticks() - t;
      if (spans.empty()) continue;
      // Resampling, shading, compositing, from the block's brick (loaded here when
      // the frame's prefetch could not hold it).
      t = ticks();
      if (!pin || pinned != job.brick) {
        pin.reset();
        pin = cache.acquire(job.brick);
        pinned = job.brick;
      }
      const BrickSampler<T> sampler(pin, cache);
      for (const PixelSpan& s : spans) {
        PixelAccum& p = acc[s.y * kTile + s.x];
        sums.samples += march(ctx, sampler, x0 + s.x, y0 + s.y, s.k.k0, s.k.k1, p);
        if (opaque(p)) --live;
      }
      sums.sampling += ticks() - t;
    }
    for (int y = 0; y < h; ++y)
      for (int x = 0; x < w; ++x) {
        if (skip[y * kTile + x]) continue;
        const PixelAccum& p = acc[y * kTile + x];
        float* out = image.pixel(uint32_t(x0 + x), uint32_t(y0 + y));
        if (frame.mip && setup.share) {
          out[0] = p.r, out[1] = 0, out[2] = 0, out[3] = p.a;  // raw, for compositing
        } else if (frame.mip) {
          classifyMaximum(setup.transferFunction, p.r, p.a, out);
        } else {
          out[0] = p.r, out[1] = p.g, out[2] = p.b, out[3] = p.a;
        }
      }
  }

  // One pass of a frame over ctx.grid: templates, footprints, the prefetch, the
  // tiles. With a mask (one byte per pixel), only marked pixels cast rays and are
  // written. Adds its times and counts to `st`.
  void renderPass(const FrameContext& ctx, const FrameOptions& frame, const uint8_t* mask,
                  Image& image, FrameStats& st) const {
    const ViewGrid& grid = *ctx.grid;
    const int tilesX = int(grid.width + kTile - 1) / kTile,
              tilesY = int(grid.height + kTile - 1) / kTile;
    std::vector<BlockJob> jobs;
    std::vector<std::vector<uint32_t>> tileLists(size_t(tilesX) * tilesY);
    constexpr int kSizes = 8;  // block edges 1 .. 128 (a block never exceeds a brick)
    std::vector<std::unique_ptr<RcTemplate>> templates(kSizes);
    BrickCache& cache = scene->cache();
    const std::vector<format::BlockRecord>& records = scene->blocks();
    const std::vector<uint32_t> order = scene->frontToBack(raysOf(grid));
    const PixelRect imageRect{glm::ivec2(0), glm::ivec2(int(grid.width) - 1, int(grid.height) - 1)};
    // The reference intersects every brick-sized block with every ray (no template);
    // so does every path under perspective, whose rays share no direction for a
    // template to hold: rc's frame is then rc-brute's (same blocks, same intervals).
    const bool templated = setup.method == RcMethod::kTemplate && !grid.perspective;
    // Each size's full template rectangle; a size whose rectangle reaches the clamp
    // (a zoom far beyond any image) gets no template.
    std::array<PixelRect, kSizes> full{};
    std::array<bool, kSizes> placeable{};
    if (templated) {
      std::array<bool, kSizes> present{};
      for (const auto& r : records) {
        OCTVOL_CHECK(r.log2Size < kSizes);
        present[r.log2Size] = true;
      }
      for (int n = 0; n < kSizes; ++n) {
        if (!present[size_t(n)]) continue;
        full[size_t(n)] = RcTemplate::fullRect(grid, n);
        const PixelRect& f = full[size_t(n)];
        placeable[size_t(n)] =
            f.lo.x > -kFarPixel && f.lo.y > -kFarPixel && f.hi.x < kFarPixel && f.hi.y < kFarPixel;
      }
    }
    // The reference takes every brick, but a block that is background throughout
    // (see BlockScene::backgroundOnly), where the background classifies to alpha 0,
    // adds exactly nothing to a composited pixel: it is not projected, so a volume
    // of mostly unstored bricks is not streamed through the cache brick by brick.
    bool skipBackground = false;
    if (!frame.mip) {
      Classifier::Lookup at;
      const float background = float(scene->file().header().background);
      skipBackground = !ctx.classify->locate(background, at) || ctx.classify->alpha(at) <= 0.0f;
    }
    // Each block's footprint (in parallel): for a template, the window of its
    // template the image shows (template coordinates); otherwise its pixels.
    auto t = Clock::now();
    jobs.resize(order.size());
    tbb::parallel_for(size_t(0), order.size(), [&](size_t n) {
      const format::BlockRecord& r = records[order[n]];
      BlockJob& job = jobs[n];
      job.block = order[n];
      job.brick = scene->brickOf(order[n]);
      job.box = blockBox(r, scene->clip());
      if (skipBackground && scene->backgroundOnly(order[n])) return;  // rect stays empty
      if (ctx.clip && ctx.clip->removes(job.box.lo, job.box.hi)) return;
      std::optional<glm::ivec3> shift;
      if (templated && placeable[r.log2Size]) shift = placeBlock(grid, r);
      if (shift) {
        job.shift = *shift;
        const PixelRect& f = full[r.log2Size];
        job.rect.lo = glm::max(f.lo, imageRect.lo - glm::ivec2(job.shift));
        job.rect.hi = glm::min(f.hi, imageRect.hi - glm::ivec2(job.shift));
        job.placed = true;
      } else {
        job.rect = boxFootprint(grid, job.box);
      }
    });
    st.projectionSeconds += since(t);
    if (templated) {
      // Templates over the windows their blocks show, smallest blocks first, while
      // they hold no more entries in all than the image has pixels; blocks of a size
      // left without one intersect their rays instead (the same samples).
      t = Clock::now();
      std::array<PixelRect, kSizes> window{};
      for (const BlockJob& job : jobs) {
        if (!job.placed || job.rect.empty()) continue;
        PixelRect& w = window[records[job.block].log2Size];
        if (w.empty()) {
          w = job.rect;
        } else {
          w.lo = glm::min(w.lo, job.rect.lo);
          w.hi = glm::max(w.hi, job.rect.hi);
        }
      }
      uint64_t room = uint64_t(grid.width) * grid.height;
      for (int n = 0; n < kSizes; ++n) {
        const uint64_t entries = RcTemplate::entries(window[size_t(n)]);
        if (entries == 0 || entries > room) continue;
        room -= entries;
        templates[size_t(n)] = std::make_unique<RcTemplate>(grid, n, window[size_t(n)]);
        st.templateBytes += templates[size_t(n)]->bytes();
      }
      st.templateSeconds += since(t);
      t = Clock::now();
      tbb::parallel_for(size_t(0), jobs.size(), [&](size_t n) {
        BlockJob& job = jobs[n];
        if (!job.placed) return;
        job.tmpl = templates[records[job.block].log2Size].get();
        if (job.rect.empty()) return;  // outside the image
        if (job.tmpl) {
          job.rect.lo += glm::ivec2(job.shift);
          job.rect.hi += glm::ivec2(job.shift);
        } else {
          job.rect = boxFootprint(grid, job.box);
        }
      });
      st.projectionSeconds += since(t);
    }
    // The bricks of the blocks that reach the image, front to back: as many as the
    // budget holds are loaded now, in parallel; tiles load the rest when they reach
    // them.
    t = Clock::now();
    {
      std::vector<uint32_t> wanted;
      for (const BlockJob& job : jobs)
        if (!job.rect.empty()) wanted.push_back(job.block);
      cache.prefetch(scene->bricksOf(wanted));
    }
    st.prefetchSeconds += since(t);
    t = Clock::now();
    for (uint32_t n = 0; n < jobs.size(); ++n) {
      const BlockJob& job = jobs[n];
      if (job.rect.empty()) continue;
      for (int ty = job.rect.lo.y / kTile; ty <= job.rect.hi.y / kTile; ++ty)
        for (int tx = job.rect.lo.x / kTile; tx <= job.rect.hi.x / kTile; ++tx)
          tileLists[size_t(ty) * tilesX + tx].push_back(n);
    }
    st.projectionSeconds += since(t);

    if (image.width() != grid.width || image.height() != grid.height) {
      OCTVOL_CHECK(!mask);                     // a masked pass fills in an image of its own size
      image = Image(grid.width, grid.height);  // every pixel is written below
    }
    tbb::combinable<ThreadSums> sums;
    const auto tilesStart = Clock::now();
    const uint64_t ticksStart = ticks();
    format::withVoxelType(cache.voxelType(), [&](auto tag) {
      using T = decltype(tag);
      tbb::parallel_for(0, tilesX * tilesY, [&](int tile) {
        renderTile<T>(ctx, frame, jobs, tileLists[size_t(tile)], tile % tilesX, tile / tilesX, mask,
                      image, sums.local(), spanScratch.local());
        if (progress) progress->add();
      });
    });
    const uint64_t tileTicks = ticks() - ticksStart;
    const double secondsPerTick = tileTicks ? since(tilesStart) / double(tileTicks) : 0.0;
    sums.combine_each([&](const ThreadSums& s) {
      st.projectionSeconds += double(s.projection) * secondsPerTick;
      st.samplingSeconds += double(s.sampling) * secondsPerTick;
      st.blocksProjected += s.projected;
      st.blocksSkipped += s.skipped;
      st.samples += s.samples;
      st.pixelRays += s.rays;
    });
  }
};

Renderer::Renderer(const format::OctvFile& file, RenderSetup setup)
    : impl_(std::make_unique<Impl>(file, std::move(setup))) {
  Impl& m = *impl_;
  const auto start = Clock::now();
  BlockSceneSetup bs = sceneSetupFor(m.setup);
  bs.wholeVolume = m.setup.method == RcMethod::kReference;
  bs.share = m.setup.share;
  m.scene = std::make_unique<BlockScene>(file, bs);
  setupStats_.selectionNote = m.scene->note();
  setupStats_.selectionCoversSupport = m.scene->coversSupport();
  setupStats_.blocks = m.scene->selectedBlocks();
  setupStats_.projectedBlocks = m.scene->blocks().size();
  setupStats_.cache = m.scene->cache().stats();
  setupStats_.openSeconds = since(start);
}

Renderer::~Renderer() = default;

const BlockPartition* Renderer::partition() const { return impl_->scene->partition(); }

std::vector<int> Renderer::partOrder(const CameraSpec& camera) const {
  const BlockPartition* p = partition();
  OCTVOL_CHECK(p);
  return p->frontToBack(raysOf(impl_->levelFrame.viewGrid(camera)));
}

uint64_t Renderer::sceneBytes() const {
  const BlockScene& scene = *impl_->scene;
  std::vector<uint32_t> all(scene.blocks().size());
  std::iota(all.begin(), all.end(), 0u);
  return uint64_t(scene.bricksOf(all).size()) * scene.cache().brickBytes();
}

Image Renderer::render(const FrameOptions& frame, FrameStats* stats) {
  Image image;
  render(frame, image, stats);
  return image;
}

void Renderer::render(const FrameOptions& frame, Image& image, FrameStats* stats,
                      WorkCounter* progress) {
  Impl& m = *impl_;
  m.progress = progress;
  const auto start = Clock::now();
  FrameStats local;
  FrameStats& st = stats ? *stats : local;
  st = FrameStats{};
  frame.rays.validate();
  const ViewGrid grid = m.levelFrame.viewGrid(frame.camera);
  const Classifier classify(m.setup.transferFunction, m.levelFrame.step(frame.camera.step));
  FrameContext ctx;
  ctx.grid = &grid;
  ctx.classify = &classify;
  std::optional<FrameShading> shading;
  if (frame.shading) {
    frame.lighting.validate();
    const auto t = Clock::now();
    shading.emplace(frame.lighting, grid.towardsViewer, grid.viewFromVolumeGradient,
                    grid.worldFromVolumeGradient,
                    frame.exactShading ? ShadingEvaluation::kExact : ShadingEvaluation::kTable);
    st.shadingSeconds = since(t);
    ctx.shading = &*shading;
  }
  std::optional<LabelClassifier> labels;
  if (m.setup.labels) {
    if (frame.mip)
      throw UsageError("--mip draws intensities; a label map is drawn composited (drop --mip)");
    labels.emplace(*m.setup.labels, m.levelFrame.step(frame.camera.step));
    ctx.labels = &*labels;
  }
  const std::optional<RayClip> clip = frameClip(frame.clip, m.levelFrame.levelWorld);
  if (clip) ctx.clip = &*clip;
  ctx.mip = frame.mip;
  ctx.opaque = frame.earlyTermination ? kOpaque : 2.0f;
  ctx.prepareSkips();
  BrickCache& cache = m.scene->cache();
  const CacheStats before = cache.stats();

  st.raySpacing = frame.rays.pixels(grid);
  // Which pixels cast their own rays depends on the whole image, which no part sees.
  if (m.setup.share && st.raySpacing > 1)
    throw UsageError(
        "rays sparser than pixels (--ray-spacing) need the whole image to choose "
        "the pixels that cast their own rays; across processes use --ray-spacing 1");
  // Progress: the tiles of every pass (a sparse frame's refinement pass walks all of
  // the full grid's tiles, or none, which then count at once).
  const auto tilesOf = [](const ViewGrid& g) {
    return uint64_t((g.width + kTile - 1) / kTile) * ((g.height + kTile - 1) / kTile);
  };
  const uint64_t frameTiles = tilesOf(grid);
  if (progress)
    progress->start(frameTiles +
                    (st.raySpacing > 1 ? tilesOf(sparserGrid(grid, st.raySpacing)) : 0));
  if (st.raySpacing > 1) {
    // The sparse rays (same view, same samples along each), then the pixels whose
    // four rays disagree, each on its own ray of the full grid.
    const ViewGrid sparse = sparserGrid(grid, st.raySpacing);
    FrameContext sparseCtx = ctx;
    sparseCtx.grid = &sparse;
    Image& rays = m.sparseImage;
    m.renderPass(sparseCtx, frame, nullptr, rays, st);
    st.sparseRays = st.pixelRays;
    st.pixelRays = 0;
    std::vector<uint8_t>& mask = m.sparseMask;
    const auto t = Clock::now();
    const uint64_t marked = blendSparseRays(rays, st.raySpacing, frame.rays.refine, grid.width,
                                            grid.height, image, mask);
    st.blendSeconds = since(t);
    if (marked > 0) m.renderPass(ctx, frame, mask.data(), image, st);
    if (marked == 0 && progress) progress->add(frameTiles);
  } else {
    m.renderPass(ctx, frame, nullptr, image, st);
  }
  st.threads = int(std::min<size_t>(
      size_t(tbb::this_task_arena::max_concurrency()),
      tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism)));
  const CacheStats after = cache.stats();
  st.cache = after.since(before);
  setupStats_.cache = after;
  st.wallSeconds = since(start);
}

}  // namespace octvol
