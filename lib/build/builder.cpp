#include "lib/build/builder.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <condition_variable>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <future>
#include <limits>
#include <mutex>
#include <nlohmann/json.hpp>
#include <optional>
#include <thread>

#include "format/error.h"
#include "format/morton.h"
#include "format/version.h"
#include "format/voxel_type.h"
#include "format/writer.h"
#include "lib/build/histogram_builder.h"
#include "lib/build/pyramid.h"
#include "lib/octree/leaf_grid.h"
#include "lib/octree/node_table.h"
#include "lib/select/block_spool.h"
#include "lib/select/region_selector.h"
#include "lib/util/slab_buffer.h"

namespace octvol {

namespace {

using Clock = std::chrono::steady_clock;

double secondsSince(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

int ceilLog2(uint64_t v) {
  int k = 0;
  while ((uint64_t(1) << k) < v) ++k;
  return k;
}

// What pass A learns about one brick of the slab.
struct BrickState {
  enum Kind : uint8_t { kFill, kConstant, kData } kind = kFill;
  uint64_t nanVoxels = 0;
};

struct RangeState {
  RangeSpec spec;
  SelectionStats stats;
  std::unique_ptr<BlockSpool> blocks;
};

// What every level's builder shares: the options, the writer, the report.
struct BuildShared {
  const BuildOptions& options;
  const VolumeInfo& info;
  format::Writer& writer;
  BuildReport& report;
  std::vector<RangeSpec> ranges;
  std::string scratchFolder;  // the output's folder: unnamed scratch files go there
  // The frames of the group of bricks being compressed, for every level: levels run
  // one at a time on one thread, so one set of buffers serves them all.
  std::vector<format::CompressedBrick> frames;
};

// Raw bricks compressed between two writes: bounds the frames held at once.
constexpr size_t kCompressGroupBytes = size_t(32) << 20;

// One level of the file: its leaves (octree creation), block selection for every
// range and its bricks, fed one slab at a time (processSlab), then its tables. What
// grows with the volume (the octree below the slab level, the blocks) goes to
// scratch files as it is made; the tables stream from them.
template <class T>
class LevelBuilder {
 public:
  LevelBuilder(BuildShared& shared, const format::VolumeLayout& layout, int level)
      : shared_(shared), options_(shared.options), layout_(layout), level_(level) {
    regionLog2_ = options_.ratios.maxLog2();
    brick_ = 1u << layout_.brickLog2;
    slab_ = std::max(brick_, 1u << regionLog2_);
    nodes_ = std::make_unique<NodeTableBuilder>(layout.dims, layout.leafLog2, layout.rootLog2,
                                                std::max(layout_.brickLog2, regionLog2_),
                                                shared.scratchFolder);
    for (const RangeSpec& r : shared.ranges)
      ranges_.push_back({r, {}, std::make_unique<BlockSpool>(shared.scratchFolder)});
    const glm::u32vec3 grid = layout_.brickGrid();
    const uint32_t layers = slab_ / brick_;
    const size_t brickVoxels = size_t(brick_) * brick_ * brick_;
    states_.resize(size_t(grid.x) * grid.y * layers);
    groupBricks_ = std::max<size_t>(1, kCompressGroupBytes / layout_.brickBytes());
    if (shared.frames.size() < std::min(groupBricks_, states_.size()))
      shared.frames.resize(std::min(groupBricks_, states_.size()));
    backgroundBrick_.assign(brickVoxels, T(options_.background));
    if (level == 0) histogram_.emplace(layout.type);
  }

  uint32_t slab() const { return slab_; }
  const format::VolumeLayout& layout() const { return layout_; }

  // Every pass over the slab of `view` that starts at slice z0 (a multiple of slab()).
  void processSlab(const SlabView<T>& view, uint32_t z0) {
    PhaseSeconds& sec = shared_.report.seconds;
    const glm::u32vec3 grid = layout_.brickGrid();
    const uint32_t layers = slab_ / brick_;
    auto t = Clock::now();
    const uint32_t bz0 = z0 / brick_, bz1 = std::min(grid.z, bz0 + layers);
    LeafGrid leaves(layout_.dims, layout_.leafLog2, z0, slab_);
    summariseBricks(view, bz0, bz1, leaves);
    nodes_->addSlab(leaves, z0);
    if (histogram_) countValues(view, bz0, bz1, leaves);
    sec.octree += secondsSince(t);

    t = Clock::now();
    selectRegions(view, leaves, z0);
    sec.select += secondsSince(t);

    compressAndWriteBricks(view, bz0, bz1);
  }

  // The level's node and selection tables, once every slab has been processed. The
  // node and block tables are streamed from the scratch files when the writer asks,
  // so this builder must outlive Writer::finish().
  format::Tables tables(LevelSummary& summary) {
    PhaseSeconds& sec = shared_.report.seconds;
    auto t = Clock::now();
    format::Tables tables;
    tables.streamedNodes = nodes_->table();
    tables.valueMin = nodes_->root().min;
    tables.valueMax = nodes_->root().max;
    if (histogram_) tables.histogram = histogram_->result();
    sec.octree += secondsSince(t);
    collectSelections(tables, summary.selections);
    summary.dims = layout_.dims;
    summary.bricks = layout_.brickCount();
    summary.storedBricks = storedBricks_;
    summary.nodes = tables.streamedNodes.count;
    return tables;
  }

 private:
  // Pass A: summarise each brick's leaves straight from the slab, and decide whether
  // it is stored at all (and whether it is one constant).
  void summariseBricks(const SlabView<T>& view, uint32_t bz0, uint32_t bz1, LeafGrid& leaves) {
    const glm::u32vec3 grid = layout_.brickGrid();
    const size_t count = size_t(grid.x) * grid.y * (bz1 - bz0);
    const uint32_t leaf = 1u << layout_.leafLog2;
    const T background = T(options_.background);
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, count), [&](const tbb::blocked_range<size_t>& r) {
          for (size_t i = r.begin(); i != r.end(); ++i) {
            const uint32_t bx = uint32_t(i % grid.x), by = uint32_t(i / grid.x % grid.y);
            const uint32_t layer = uint32_t(i / (size_t(grid.x) * grid.y));
            const glm::u32vec3 origin = glm::u32vec3(bx, by, bz0 + layer) * brick_;
            const glm::u32vec3 extent = glm::min(glm::u32vec3(brick_), layout_.dims - origin);
            BrickState& s = states_[i];
            s.nanVoxels = summariseOctant(view, origin, extent, leaves);
            // Constant when every leaf holds the same single value; fill when that value
            // is, bit for bit, the background.
            const LeafRange& first = leaves.at(origin.x / leaf, origin.y / leaf, origin.z / leaf);
            bool constant = s.nanVoxels == 0 && first.min == first.max;
            for (uint32_t z = 0; constant && z < extent.z; z += leaf)
              for (uint32_t y = 0; constant && y < extent.y; y += leaf)
                for (uint32_t x = 0; constant && x < extent.x; x += leaf) {
                  const LeafRange& l = leaves.at((origin.x + x) / leaf, (origin.y + y) / leaf,
                                                 (origin.z + z) / leaf);
                  constant = l.min == first.min && l.max == first.min;
                }
            bool fill = constant && first.min == float(background);
            if (fill && std::is_floating_point_v<T>)  // -0.0 equals 0.0 but is not the same bits
              for (uint32_t z = 0; fill && z < extent.z; ++z)
                for (uint32_t y = 0; fill && y < extent.y; ++y)
                  fill = std::memcmp(view.row(origin.y + y, origin.z + z) + origin.x,
                                     backgroundBrick_.data(), extent.x * sizeof(T)) == 0;
            s.kind = fill       ? BrickState::kFill
                     : constant ? BrickState::kConstant
                                : BrickState::kData;
          }
        });
    uint64_t nans = 0;  // NaN and +-Inf: one class under --nan
    for (size_t i = 0; i < count; ++i) nans += states_[i].nanVoxels;
    if (level_ > 0) return;  // coarser levels hold them only where level 0 does
    if (nans > 0 && options_.nan == NanPolicy::kReject)
      throwNonFinite(view, bz0 * brick_, std::min(bz1 * brick_, layout_.dims.z));
    shared_.report.nanVoxels += nans;
  }

  // Level 0's value histogram: the slab's bricks, counted at the bins of the range seen
  // so far and this slab's, which its leaves give (format 1.4). Fill and constant
  // bricks are counted without reading them.
  void countValues(const SlabView<T>& view, uint32_t bz0, uint32_t bz1, const LeafGrid& leaves) {
    float lo = std::numeric_limits<float>::infinity(), hi = -lo;
    const glm::u32vec3 d = leaves.dims();
    for (uint32_t z = 0; z < d.z; ++z)
      for (uint32_t y = 0; y < d.y; ++y)
        for (uint32_t x = 0; x < d.x; ++x) {
          const LeafRange& l = leaves.at(x, y, leaves.firstLeafZ() + z);
          lo = std::min(lo, l.min);  // a leaf of only NaN holds +inf, -inf
          hi = std::max(hi, l.max);
        }
    const glm::u32vec3 grid = layout_.brickGrid();
    const uint32_t leaf = 1u << layout_.leafLog2;
    std::vector<HistogramBuilder::Box> boxes(size_t(grid.x) * grid.y * (bz1 - bz0));
    for (size_t i = 0; i < boxes.size(); ++i) {
      HistogramBuilder::Box& b = boxes[i];
      b.origin = glm::u32vec3(uint32_t(i % grid.x), uint32_t(i / grid.x % grid.y),
                              bz0 + uint32_t(i / (size_t(grid.x) * grid.y))) *
                 brick_;
      b.extent = glm::min(glm::u32vec3(brick_), layout_.dims - b.origin);
      if (states_[i].kind == BrickState::kFill) b.value = options_.background;
      if (states_[i].kind == BrickState::kConstant)
        b.value = leaves.at(b.origin.x / leaf, b.origin.y / leaf, b.origin.z / leaf).min;
    }
    histogram_->addBoxes<T>(view, boxes, lo, hi);
  }

  // The error for NaN or Inf under --nan reject: how many of each in slices [z0, z1)
  // and where the first one is (the scan runs only on this path).
  [[noreturn]] void throwNonFinite(const SlabView<T>& view, uint32_t z0, uint32_t z1) {
    uint64_t nan = 0, inf = 0;
    glm::u32vec3 first(0);
    bool found = false;
    if constexpr (std::is_floating_point_v<T>) {
      for (uint32_t z = z0; z < z1; ++z)
        for (uint32_t y = 0; y < layout_.dims.y; ++y) {
          const T* row = view.row(y, z);
          for (uint32_t x = 0; x < layout_.dims.x; ++x) {
            if (std::isfinite(row[x])) continue;
            (std::isnan(row[x]) ? nan : inf) += 1;
            if (!found) first = {x, y, z}, found = true;
          }
        }
    }
    std::string what;
    if (nan) what = std::to_string(nan) + " NaN";
    if (inf) what += std::string(nan ? " and " : "") + std::to_string(inf) + " infinite (+-Inf)";
    throw InputError(shared_.info.description + " holds " +
                     (nan && inf ? "NaN and Inf"
                      : nan      ? "NaN"
                                 : "Inf") +
                     " voxels (" + what + " in slices " + std::to_string(z0) + ".." +
                     std::to_string(z1 - 1) + ", the first at x " + std::to_string(first.x) +
                     ", y " + std::to_string(first.y) + ", z " + std::to_string(first.z) +
                     "); pass --nan empty to store them losslessly and treat them as empty "
                     "(outside every range, ignored by min/max)");
  }

  // Pass B: block selection for every range, region by region.
  void selectRegions(const SlabView<T>& view, const LeafGrid& leaves, uint32_t z0) {
    const uint32_t r = 1u << regionLog2_;
    const glm::u32vec3 dims = layout_.dims;
    const glm::u32vec3 rgrid = (dims + glm::u32vec3(r - 1)) / r;
    const uint32_t rz0 = z0 / r, rz1 = std::min(rgrid.z, (z0 + slab_) / r);
    const size_t count = size_t(rgrid.x) * rgrid.y * (rz1 - rz0);
    if (classifiers_.empty())
      for (const RangeState& s : ranges_) classifiers_.emplace_back(s.spec.lo, s.spec.hi);
    // results[i * ranges + j]: region i, range j.
    std::vector<RegionBlocks> results(count * ranges_.size());
    std::vector<SelectionStats> stats(count * ranges_.size());
    tbb::enumerable_thread_specific<RegionSelector> selectors(options_.ratios);
    tbb::parallel_for(
        tbb::blocked_range<size_t>(0, count), [&](const tbb::blocked_range<size_t>& br) {
          RegionSelector& sel = selectors.local();
          for (size_t i = br.begin(); i != br.end(); ++i) {
            const glm::u32vec3 cell(uint32_t(i % rgrid.x), uint32_t(i / rgrid.x % rgrid.y),
                                    rz0 + uint32_t(i / (size_t(rgrid.x) * rgrid.y)));
            const glm::u32vec3 origin = cell * r;
            const auto [lo, hi] = shellRange(view, leaves, origin, z0);
            for (size_t j = 0; j < ranges_.size(); ++j) {
              const RangeSpec& spec = ranges_[j].spec;
              RegionBlocks& out = results[i * ranges_.size() + j];
              out.key = format::mortonKey(cell.x, cell.y, cell.z);  // depth-first order of regions
              if (hi < spec.lo || lo > spec.hi) continue;
              sel.select(view, origin, classifiers_[j], out.blocks, stats[i * ranges_.size() + j]);
            }
          }
        });
    std::vector<RegionBlocks> held;
    for (size_t j = 0; j < ranges_.size(); ++j) {
      held.clear();
      for (size_t i = 0; i < count; ++i) {
        RegionBlocks& rb = results[i * ranges_.size() + j];
        ranges_[j].stats.add(stats[i * ranges_.size() + j]);
        if (!rb.blocks.empty()) held.push_back(std::move(rb));
      }
      ranges_[j].blocks->addSlab(held);
    }
  }

  // The value range of the region at `origin` and its one-voxel shell, or a range
  // that holds it: it only skips the ranges a region misses, and a region it does not
  // skip selects no blocks when the true range would have skipped it, so the tables
  // are the same. Integer volumes take it from the slab's leaves around the region
  // (they reach up to a leaf beyond the shell) and read only the shell's z-planes
  // outside the slab. Float volumes scan the voxels, because the leaves leave out
  // +-Inf, which the selection rule sees; NaN compares false and drops out.
  std::pair<double, double> shellRange(const SlabView<T>& view, const LeafGrid& leaves,
                                       const glm::u32vec3& origin, uint32_t z0) const {
    const int64_t r = int64_t(1) << regionLog2_;
    const glm::i64vec3 dims(layout_.dims);
    const int64_t x0 = std::max<int64_t>(0, int64_t(origin.x) - 1);
    const int64_t x1 = std::min<int64_t>(dims.x, int64_t(origin.x) + r + 1);
    const int64_t y0 = std::max<int64_t>(0, int64_t(origin.y) - 1);
    const int64_t y1 = std::min<int64_t>(dims.y, int64_t(origin.y) + r + 1);
    const int64_t zA = std::max<int64_t>(0, int64_t(origin.z) - 1);
    const int64_t zB = std::min<int64_t>(dims.z, int64_t(origin.z) + r + 1);
    double lo = std::numeric_limits<double>::infinity(), hi = -lo;
    auto scan = [&](int64_t za, int64_t zb, int64_t ya, int64_t yb, int64_t xa, int64_t xb) {
      for (int64_t z = za; z < zb; ++z)
        for (int64_t y = ya; y < yb; ++y) {
          const T* row = view.row(y, z);
          T mn = std::numeric_limits<T>::max(), mx = std::numeric_limits<T>::lowest();
          for (int64_t x = xa; x < xb; ++x) {
            mn = row[x] < mn ? row[x] : mn;
            mx = row[x] > mx ? row[x] : mx;
          }
          lo = std::min(lo, double(mn));
          hi = std::max(hi, double(mx));
        }
    };
    if constexpr (std::is_floating_point_v<T>) {
      scan(int64_t(origin.z) - 1, int64_t(origin.z) + r + 1, int64_t(origin.y) - 1,
           int64_t(origin.y) + r + 1, x0, x1);  // rows clamp to the volume, as before
    } else {
      const int64_t s0 = z0, s1 = std::min<int64_t>(dims.z, int64_t(z0) + slab_);
      if (zA < s0) scan(zA, s0, y0, y1, x0, x1);
      if (zB > s1) scan(s1, zB, y0, y1, x0, x1);
      const int leaf = layout_.leafLog2;
      for (int64_t lz = std::max(zA, s0) >> leaf; lz <= (std::min(zB, s1) - 1) >> leaf; ++lz)
        for (int64_t ly = y0 >> leaf; ly <= (y1 - 1) >> leaf; ++ly)
          for (int64_t lx = x0 >> leaf; lx <= (x1 - 1) >> leaf; ++lx) {
            const LeafRange& l = leaves.at(uint32_t(lx), uint32_t(ly), uint32_t(lz));
            lo = std::min(lo, double(l.min));
            hi = std::max(hi, double(l.max));
          }
    }
    return {lo, hi};
  }

  // Passes C and D, a group of bricks at a time (kCompressGroupBytes of raw voxels):
  // gather and compress the group's stored bricks in parallel (padding = background),
  // then hand their frames to HDF5 in brick order.
  void compressAndWriteBricks(const SlabView<T>& view, uint32_t bz0, uint32_t bz1) {
    PhaseSeconds& sec = shared_.report.seconds;
    const glm::u32vec3 grid = layout_.brickGrid();
    const size_t count = size_t(grid.x) * grid.y * (bz1 - bz0);
    for (size_t g0 = 0; g0 < count; g0 += groupBricks_) {
      const size_t g1 = std::min(count, g0 + groupBricks_);
      auto t = Clock::now();
      tbb::parallel_for(tbb::blocked_range<size_t>(g0, g1),
                        [&](const tbb::blocked_range<size_t>& r) {
                          std::vector<T>& brick = gather_.local();
                          for (size_t i = r.begin(); i != r.end(); ++i)
                            if (states_[i].kind != BrickState::kFill) {
                              gatherBrick(view, bz0, i, brick);
                              format::compressBrick(brick.data(), layout_.brickBytes(),
                                                    layout_.zstdLevel, shared_.frames[i - g0]);
                            }
                        });
      sec.compress += secondsSince(t);
      t = Clock::now();
      for (size_t i = g0; i < g1; ++i) {
        if (states_[i].kind == BrickState::kFill) continue;
        const uint32_t bx = uint32_t(i % grid.x), by = uint32_t(i / grid.x % grid.y);
        const uint32_t bz = bz0 + uint32_t(i / (size_t(grid.x) * grid.y));
        shared_.writer.putBrick(level_, {bx, by, bz}, shared_.frames[i - g0],
                                states_[i].kind == BrickState::kConstant);
        ++storedBricks_;
      }
      sec.write += secondsSince(t);
    }
  }

  // The voxels of slab brick `slot` (of the slab whose first brick layer is bz0), x
  // fastest, padded with the background outside the volume.
  void gatherBrick(const SlabView<T>& view, uint32_t bz0, size_t slot, std::vector<T>& dst) {
    const glm::u32vec3 grid = layout_.brickGrid();
    const glm::u32vec3 brick(uint32_t(slot % grid.x), uint32_t(slot / grid.x % grid.y),
                             bz0 + uint32_t(slot / (size_t(grid.x) * grid.y)));
    const glm::u32vec3 origin = brick * brick_;
    const glm::u32vec3 extent = glm::min(glm::u32vec3(brick_), layout_.dims - origin);
    if (dst.size() != backgroundBrick_.size() || extent != glm::u32vec3(brick_))
      dst = backgroundBrick_;
    for (uint32_t z = 0; z < extent.z; ++z)
      for (uint32_t y = 0; y < extent.y; ++y)
        std::memcpy(dst.data() + (size_t(z) * brick_ + y) * brick_,
                    view.row(origin.y + y, origin.z + z) + origin.x, extent.x * sizeof(T));
  }

  void collectSelections(format::Tables& tables, std::vector<SelectionSummary>& summaries) {
    uint64_t blocks = 0;
    for (RangeState& s : ranges_) {
      format::SelectionRecord rec{};
      std::memcpy(rec.name, s.spec.name.data(), std::min(s.spec.name.size(), sizeof(rec.name) - 1));
      rec.lo = s.spec.lo;
      rec.hi = s.spec.hi;
      for (size_t k = 0; k < size_t(format::kRatioSlots); ++k) rec.ratio[k] = options_.ratios.r[k];
      rec.blockBegin = blocks;
      rec.blockCount = s.blocks->count();
      blocks += rec.blockCount;
      for (size_t k = 0; k < size_t(format::kRatioSlots); ++k)
        rec.blocksPerLog2[k] = s.stats.blocksPerLog2[k];
      rec.nonEmptyVoxels = s.stats.nonEmptyVoxels;
      rec.coveredVoxels = s.stats.coveredVoxels;
      tables.selections.push_back(rec);

      SelectionSummary sum;
      sum.name = s.spec.name;
      sum.lo = s.spec.lo;
      sum.hi = s.spec.hi;
      sum.blocksPerLog2 = s.stats.blocksPerLog2;
      sum.blocks = rec.blockCount;
      sum.nonEmptyVoxels = rec.nonEmptyVoxels;
      sum.coveredVoxels = rec.coveredVoxels;
      summaries.push_back(sum);
    }
    tables.streamedBlocks.count = blocks;
    tables.streamedBlocks.produce = [this](const format::StreamedTable::Sink& sink) {
      for (RangeState& s : ranges_) s.blocks->produce(sink);
    };
  }

  BuildShared& shared_;
  const BuildOptions& options_;
  const format::VolumeLayout layout_;
  const int level_;
  std::unique_ptr<NodeTableBuilder> nodes_;
  int regionLog2_ = 5;
  uint32_t brick_ = 32, slab_ = 32;
  std::vector<RangeState> ranges_;
  std::vector<RangeClassifier<T>> classifiers_;
  std::vector<T> backgroundBrick_;
  tbb::enumerable_thread_specific<std::vector<T>> gather_;  // one brick per thread
  std::vector<BrickState> states_;
  std::optional<HistogramBuilder> histogram_;  // level 0 only
  size_t groupBricks_ = 1;
  uint64_t storedBricks_ = 0;
};

// For a source that can prefetch: a thread that asks it for the volume's slices in
// the pieces octbuild reads them in (slab + 1 slices, then slab at a time), running up
// to two pieces ahead of what has been asked for, so that a slow moment of the disk
// is absorbed by two slabs' processing rather than one.
class ReadAhead {
 public:
  ReadAhead(VolumeSource& source, uint32_t slab)
      : source_(source), slab_(slab), slices_(source.info().dims.z), thread_([this] { run(); }) {}
  ~ReadAhead() {
    {
      std::lock_guard<std::mutex> lock(mutex_);
      stop_ = true;
    }
    changed_.notify_all();
    thread_.join();
  }
  ReadAhead(const ReadAhead&) = delete;
  ReadAhead& operator=(const ReadAhead&) = delete;

  // Returns once slices [0, end) have been prefetched, and lets the thread go on to
  // two pieces past `end`.
  void waitFor(uint32_t end) {
    std::unique_lock<std::mutex> lock(mutex_);
    allowed_ = std::max(allowed_, std::min<uint64_t>(slices_, uint64_t(end) + 2 * slab_));
    changed_.notify_all();
    changed_.wait(lock, [&] { return done_ >= end; });
  }

 private:
  void run() {
    uint32_t at = 0;
    while (at < slices_) {
      const uint32_t count = std::min<uint32_t>(at == 0 ? slab_ + 1 : slab_, slices_ - at);
      {
        std::unique_lock<std::mutex> lock(mutex_);
        changed_.wait(lock, [&] { return stop_ || at + count <= allowed_ || at == 0; });
        if (stop_) return;
      }
      try {
        source_.prefetch(at, count);
      } catch (...) {  // speed only: readSlab() reports what is wrong with the file
      }
      at += count;
      {
        std::lock_guard<std::mutex> lock(mutex_);
        done_ = at;
      }
      changed_.notify_all();
    }
  }

  VolumeSource& source_;
  const uint32_t slab_, slices_;
  std::mutex mutex_;
  std::condition_variable changed_;
  uint64_t allowed_ = 0;  // slices the thread may prefetch up to
  uint32_t done_ = 0;     // slices prefetched
  bool stop_ = false;
  std::thread thread_;  // last: starts once the rest is set
};

// Feeds level k >= 1: slices of level k-1 come in order, pairs of them make one slice
// of level k, and once a slab of level k is complete (with its halo) it is processed.
template <class T>
struct LevelFeed {
  glm::u32vec3 dims{0}, finer{0};  // of this level and of the one it is made from
  uint32_t slab = 32;
  SlabBuffer<T> buffer;        // position p holds slice z0 - 1 + p, as the reader's buffers
  const T* pending = nullptr;  // an even slice of the finer level, waiting for the odd one
  uint32_t z0 = 0;
  int64_t received = -1;  // the last slice made

  size_t slice() const { return size_t(dims.x) * dims.y; }
  T* slot(uint32_t z) { return buffer.data() + size_t(z + 1 - z0) * slice(); }
  uint32_t readySlice() const { return std::min(z0 + slab, dims.z - 1); }
  SlabView<T> view() const {
    SlabView<T> v;
    v.dims = dims;
    v.firstZ = z0 == 0 ? 0 : z0 - 1;
    v.data = buffer.data() + (z0 == 0 ? slice() : 0);
    v.slices = readySlice() - v.firstZ + 1;
    return v;
  }
  void advance() {
    std::memcpy(buffer.data(), buffer.data() + size_t(slab) * slice(), 2 * slice() * sizeof(T));
    z0 += slab;
  }
};

// Streams the volume once, in z-slabs, through level 0's builder; each slab's slices
// go on down the pyramid, every level processing its own slabs as they complete.
template <class T>
class PyramidBuilder {
 public:
  PyramidBuilder(VolumeSource& source, const std::string& outPath, const BuildOptions& options)
      : source_(source),
        options_(options),
        info_(source.info()),
        reduction_(effectiveReduction(options)) {
    format::VolumeLayout base;
    base.dims = info_.dims;
    base.type = info_.type;
    base.spacing = info_.spacing;
    base.sclSlope = info_.sclSlope;
    base.sclInter = info_.sclInter;
    base.affine = info_.affine;
    base.spaceUnit = info_.spaceUnit;
    base.background = options.background;
    base.brickLog2 = options.brickLog2;
    base.leafLog2 = 3;
    base.zstdLevel = options.zstdLevel;
    base.reduction = reduction_;
    base.content = options.labels ? format::ContentKind::kLabels : format::ContentKind::kIntensity;
    const int regionLog2 = options.ratios.maxLog2();
    const int count =
        options.levels > 0 ? options.levels : autoLevelCount(info_.dims, options.brickLog2);
    for (const glm::u32vec3& d : pyramidDims(info_.dims, count)) {
      format::VolumeLayout l = base;
      l.dims = d;
      l.spacing = base.spacing * double(uint64_t(1) << layouts_.size());
      const uint32_t maxDim = std::max({d.x, d.y, d.z});
      l.rootLog2 = std::max({ceilLog2(maxDim), l.brickLog2, regionLog2});
      layouts_.push_back(l);
    }
    writer_ = std::make_unique<format::Writer>(outPath, layouts_, options.overwrite);
    std::string folder = std::filesystem::path(outPath).parent_path().string();
    shared_ = std::make_unique<BuildShared>(BuildShared{options_,
                                                        info_,
                                                        *writer_,
                                                        report_,
                                                        effectiveRanges(options, info_.type),
                                                        folder.empty() ? "." : folder,
                                                        {}});
    for (size_t k = 0; k < layouts_.size(); ++k)
      levels_.push_back(std::make_unique<LevelBuilder<T>>(*shared_, layouts_[k], int(k)));
    slab_ = levels_[0]->slab();
    feeds_.resize(layouts_.size());
    for (size_t k = 1; k < layouts_.size(); ++k) {
      LevelFeed<T>& f = feeds_[k];
      f.dims = layouts_[k].dims;
      f.finer = layouts_[k - 1].dims;
      f.slab = levels_[k]->slab();
      f.buffer = SlabBuffer<T>((size_t(f.slab) + 2) * f.slice());
    }
  }

  BuildReport run() {
    const auto start = Clock::now();
    const glm::u32vec3 dims = info_.dims;
    const size_t slice = size_t(dims.x) * dims.y;
    // A source the kernel reads ahead for needs one buffer; others get a second,
    // filled by a reader thread while the current slab is processed.
    buffers_[0] = SlabBuffer<T>((size_t(slab_) + 2) * slice);
    if (!source_.canPrefetch()) buffers_[1] = SlabBuffer<T>(buffers_[0].size());

    for (uint32_t z0 = 0; z0 < dims.z; z0 += slab_) {
      auto t = Clock::now();
      const SlabView<T> view = loadSlab(z0);
      report_.seconds.read += secondsSince(t);
      levels_[0]->processSlab(view, z0);
      passOn(0, view, z0);
      if (options_.progress)
        options_.progress(std::min(1.0, double(uint64_t(z0) + slab_) / double(dims.z)));
    }
    for (size_t k = 1; k < feeds_.size(); ++k) OCTVOL_CHECK(feeds_[k].z0 >= feeds_[k].dims.z);

    buffers_ = {};  // the level builders stay: the tables stream from them
    for (LevelFeed<T>& f : feeds_) f.buffer = SlabBuffer<T>();
    std::vector<format::Tables> tables;
    for (size_t k = 0; k < levels_.size(); ++k) {
      report_.levels.emplace_back();
      tables.push_back(levels_[k]->tables(report_.levels.back()));
    }
    tables[0].nanVoxels = report_.nanVoxels;
    report_.selections = report_.levels[0].selections;

    auto t = Clock::now();
    tables[0].provenanceJson = provenance();
    writer_->finish(tables);
    writer_->commit();
    report_.seconds.write += secondsSince(t);

    report_.seconds.total = secondsSince(start);
    report_.inputBytes = info_.voxelCount() * sizeof(T);
    report_.fileBytes = writer_->fileBytes();
    report_.bricks = layouts_[0].brickCount();
    report_.storedBricks = report_.levels[0].storedBricks;
    report_.staleTemporariesRemoved = writer_->staleTemporariesRemoved();
    report_.nodes = tables[0].streamedNodes.count;
    report_.valueMin = tables[0].valueMin;
    report_.valueMax = tables[0].valueMax;
    return report_;
  }

 private:
  // Buffer position p holds slice z0 - 1 + p. Slices z0-1 and z0 carry over from
  // the previous slab's buffer (its last two positions); the rest are fresh, read
  // ahead by a second thread into the other buffer while this slab is processed.
  // The read phase counts only the time spent waiting for input.
  void readFresh(uint32_t z0, SlabBuffer<T>& buffer) {
    const size_t slice = size_t(info_.dims.x) * info_.dims.y;
    const uint32_t last = std::min<uint32_t>(z0 + slab_, info_.dims.z - 1);
    const uint32_t from = z0 == 0 ? 0 : z0 + 1;
    if (from <= last)
      source_.readSlab(from, last - from + 1, buffer.data() + size_t(from - z0 + 1) * slice);
  }

  SlabView<T> loadSlab(uint32_t z0) {
    return source_.canPrefetch() ? loadPrefetched(z0) : loadReadAhead(z0);
  }

  // One buffer: the slab's last two slices move to its front, and the fresh ones are
  // read from the page cache, where the read-ahead thread has put them (it runs up to
  // two slabs ahead); the ones just read are let go.
  SlabView<T> loadPrefetched(uint32_t z0) {
    const glm::u32vec3 dims = info_.dims;
    const size_t slice = size_t(dims.x) * dims.y;
    SlabBuffer<T>& buffer = buffers_[0];
    if (!readAhead_) readAhead_ = std::make_unique<ReadAhead>(source_, slab_);
    const uint32_t from = z0 == 0 ? 0 : z0 + 1;
    const uint32_t last = std::min<uint32_t>(z0 + slab_, dims.z - 1);
    readAhead_->waitFor(last + 1);
    if (z0 > 0)
      std::memmove(buffer.data(), buffer.data() + size_t(slab_) * slice, 2 * slice * sizeof(T));
    readFresh(z0, buffer);
    if (from <= last) source_.release(from, last - from + 1);
    return viewOf(buffer, z0);
  }

  SlabView<T> viewOf(const SlabBuffer<T>& buffer, uint32_t z0) const {
    const glm::u32vec3 dims = info_.dims;
    const size_t slice = size_t(dims.x) * dims.y;
    SlabView<T> v;
    v.dims = dims;
    v.firstZ = z0 == 0 ? 0 : z0 - 1;
    v.data = buffer.data() + (z0 == 0 ? slice : 0);
    v.slices = std::min<uint32_t>(z0 + slab_, dims.z - 1) - v.firstZ + 1;
    return v;
  }

  SlabView<T> loadReadAhead(uint32_t z0) {
    const glm::u32vec3 dims = info_.dims;
    const size_t slice = size_t(dims.x) * dims.y;
    SlabBuffer<T>& buffer = buffers_[current_];
    if (readThread_.valid())
      readThread_.get();  // rethrows what the reader threw
    else
      readFresh(z0, buffer);
    if (z0 > 0)
      std::memcpy(buffer.data(), buffers_[1 - current_].data() + size_t(slab_) * slice,
                  2 * slice * sizeof(T));
    if (uint32_t next = z0 + slab_; next < dims.z)
      readThread_ = std::async(std::launch::async, [this, next, &ahead = buffers_[1 - current_]] {
        readFresh(next, ahead);
      });
    current_ = 1 - current_;
    return viewOf(buffer, z0);
  }

  // Hands the slices of level k's slab at z0 (without its halo) to level k + 1.
  void passOn(size_t k, const SlabView<T>& view, uint32_t z0) {
    if (k + 1 >= feeds_.size()) return;
    const uint32_t end = std::min(z0 + levels_[k]->slab(), layouts_[k].dims.z);
    for (uint32_t z = z0; z < end; ++z) deliver(k + 1, view.row(0, z), z);
  }

  // Slice finerZ of level k - 1 arrives at level k; slabs of level k that it
  // completes are processed and passed on. A pair of slices lies in one slab of the
  // finer level (slabs are even), so `pending` points into a buffer still unchanged.
  void deliver(size_t k, const T* finerSlice, uint32_t finerZ) {
    LevelFeed<T>& f = feeds_[k];
    const bool last = finerZ + 1 == f.finer.z;
    if (finerZ % 2 == 0 && !last) {
      f.pending = finerSlice;
      return;
    }
    const uint32_t z = finerZ / 2;
    const auto t = Clock::now();
    if (finerZ % 2 == 0)
      reduceSlices<T>(finerSlice, nullptr, f.finer, reduction_, f.slot(z));
    else
      reduceSlices<T>(f.pending, finerSlice, f.finer, reduction_, f.slot(z));
    report_.seconds.reduce += secondsSince(t);
    f.received = z;
    while (f.z0 < f.dims.z && int64_t(f.readySlice()) <= f.received) {
      const SlabView<T> v = f.view();
      levels_[k]->processSlab(v, f.z0);
      passOn(k, v, f.z0);
      f.advance();
    }
  }

  std::string provenance() const {
    char when[32] = "";
    std::time_t now = std::time(nullptr);
    std::tm tm{};
    gmtime_r(&now, &tm);
    std::strftime(when, sizeof(when), "%Y-%m-%dT%H:%M:%SZ", &tm);
    nlohmann::json j;
    j["tool"] = "octbuild";
    j["version"] = octvolVersion();
    j["git_revision"] = octvolGitRevision();
    j["command_line"] = options_.commandLine;
    j["input"] = info_.description;
    j["input_format"] = info_.format;
    if (info_.affine) j["affine_source"] = info_.affineSource;
    j["created_utc"] = when;
    j["ratios"] = options_.ratios.toString();
    j["zstd_level"] = options_.zstdLevel;
    j["nan_policy"] = options_.nan == NanPolicy::kEmpty ? "empty" : "reject";
    j["levels"] = layouts_.size();
    if (layouts_.size() > 1) j["reduction"] = reductionName(reduction_);
    j["content"] = options_.labels ? "labels" : "intensity";
    return j.dump();
  }

  VolumeSource& source_;
  const BuildOptions& options_;
  const VolumeInfo info_;
  const format::Reduction reduction_;
  std::vector<format::VolumeLayout> layouts_;
  std::unique_ptr<format::Writer> writer_;
  BuildReport report_;
  std::unique_ptr<BuildShared> shared_;
  std::vector<std::unique_ptr<LevelBuilder<T>>> levels_;
  std::vector<LevelFeed<T>> feeds_;  // feeds_[k] for k >= 1
  uint32_t slab_ = 32;
  std::array<SlabBuffer<T>, 2> buffers_;  // this slab's and the one read ahead
  int current_ = 0;
  std::future<void> readThread_;  // for sources that cannot prefetch
  std::unique_ptr<ReadAhead> readAhead_;
};

template <class T>
BuildReport buildTyped(VolumeSource& source, const std::string& outPath,
                       const BuildOptions& options) {
  if (!format::representableAs(source.info().type, options.background))
    throw UsageError("--background " + std::to_string(options.background) + " is not a value a " +
                     format::voxelTypeName(source.info().type) + " voxel can hold");
  PyramidBuilder<T> builder(source, outPath, options);
  return builder.run();
}

}  // namespace

std::vector<RangeSpec> effectiveRanges(const BuildOptions& options, format::VoxelType type) {
  if (!options.ranges.empty()) return options.ranges;
  double lowest = -std::numeric_limits<double>::infinity();
  double highest = std::numeric_limits<double>::infinity();
  switch (type) {
    case format::VoxelType::kUInt8:
      lowest = 0, highest = 255;
      break;
    case format::VoxelType::kUInt16:
      lowest = 0, highest = 65535;
      break;
    case format::VoxelType::kInt16:
      lowest = -32768, highest = 32767;
      break;
    case format::VoxelType::kFloat32:
      break;
  }
  // A label map: every label but 0, the unlabelled voxels. The background decides only
  // which bricks are not stored; a label map's segments are what is rendered.
  if (options.labels) return {RangeSpec{"labels", 1, highest}};
  // Every value above the background; below it when the background is the largest
  // value the type holds.
  RangeSpec all;
  all.name = "all";
  const double bg = options.background;
  const bool integral = type != format::VoxelType::kFloat32;
  if (bg < highest) {
    all.lo = integral ? bg + 1 : std::nextafter(bg, highest);
    all.hi = highest;
  } else {
    all.lo = lowest;
    all.hi = integral ? bg - 1 : std::nextafter(bg, lowest);
  }
  return {all};
}

format::Reduction effectiveReduction(const BuildOptions& options) {
  if (options.reduction) return *options.reduction;
  return options.labels ? format::Reduction::kMode : format::Reduction::kMean;
}

BuildReport buildOctreeVolume(VolumeSource& source, const std::string& outPath,
                              const BuildOptions& given) {
  const VolumeInfo& info = source.info();
  // An input that says it holds labels (a NIfTI atlas's intent code, a label .octv)
  // is built as --labels builds it. --range is given in real units (HU for a CT);
  // selections are made, and stored, in the voxels' own.
  if (given.labels && given.intensity)
    throw UsageError("--labels and --intensity contradict each other; give one");
  BuildOptions options = given;
  options.labels = given.labels || (info.labels && !given.intensity);
  const std::string labelsFlag =
      given.labels ? "--labels" : info.description + " (which says it holds labels)";
  const format::ValueScaling scaling = format::valueScaling(info.sclSlope, info.sclInter);
  for (RangeSpec& r : options.ranges) r = storedRange(r, scaling);
  // Wide input types (int32, uint32, float64) reach the builder only converted
  // (openVolume() wraps them); their slabs would not fit buffers of `info.type`.
  OCTVOL_CHECK(info.wide == WideType::kNone);
  validateDims(info.dims, info.type, info.description);
  options.ratios.validate();
  if (options.brickLog2 < 3 || options.brickLog2 > 7)
    throw UsageError("--brick must be 8, 16, 32, 64 or 128");
  if (options.zstdLevel < 1 || options.zstdLevel > 22)
    throw UsageError("--level must lie in 1..22 (zstd levels)");
  const int most = std::min(maxLevelCount(info.dims), format::kMaxLevels);
  if (options.levels < 0 || options.levels > most)
    throw UsageError("--levels " + std::to_string(options.levels) + ": a " +
                     std::to_string(info.dims.x) + "x" + std::to_string(info.dims.y) + "x" +
                     std::to_string(info.dims.z) + " volume has 1.." + std::to_string(most) +
                     " levels (the last one voxel); give a number in that range, or auto");
  if (options.labels && info.type == format::VoxelType::kFloat32)
    throw UsageError(labelsFlag + ": " + info.description +
                     " holds float32 voxels, and a label map needs integer labels: store the "
                     "volume as uint8, uint16 or int16 (int32, uint32 or float64 input: "
                     "--convert uint16 or int16)");
  if (options.labels && options.reduction && *options.reduction != format::Reduction::kMode)
    throw UsageError(std::string("--reduce ") + reductionName(*options.reduction) + " with " +
                     labelsFlag +
                     ": a label map's levels are made by mode (a mean of two labels names a "
                     "third segment, a max favours the higher label); leave --reduce out or "
                     "give --reduce mode" +
                     (given.labels ? "" : ", or --intensity to build it as intensities"));
  std::vector<std::string> names;
  for (const RangeSpec& r : effectiveRanges(options, info.type)) {
    if (std::find(names.begin(), names.end(), r.name) != names.end())
      throw UsageError("--range: the name '" + r.name + "' is used twice");
    names.push_back(r.name);
  }
  switch (info.type) {
    case format::VoxelType::kUInt8:
      return buildTyped<uint8_t>(source, outPath, options);
    case format::VoxelType::kUInt16:
      return buildTyped<uint16_t>(source, outPath, options);
    case format::VoxelType::kInt16:
      return buildTyped<int16_t>(source, outPath, options);
    case format::VoxelType::kFloat32:
      return buildTyped<float>(source, outPath, options);
  }
  throw InputError("unknown voxel type");
}

}  // namespace octvol
