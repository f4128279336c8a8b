// The renderers' one store of voxels: decompressed bricks in the file's own voxel
// type, each padded with the apron its samples need, plus what is derived from them,
// under one byte budget with least-recently-used eviction.
//
// Design. A sample at p blends the 8 voxels around it and their gradients; the
// gradient of a voxel reads its 26 neighbours. A block never straddles a brick (the
// scene splits larger blocks), and a sample belongs to the brick whose half-open box
// [o - 0.5, o + B - 0.5) holds it, so the cell of any sample a brick serves has its
// low corner in o-1 .. o+B-1. A padded brick therefore keeps
//   values      (B+4)^3, the value of clamp(v) for v in o-2 .. o+B+1 (clamp-to-edge),
//   gradients   3 int16 per voxel, the gradient of clamp(v) for v in o-1 .. o+B, in
//               tiles (below),
//   transparent (B+2)^3 bits, 1 for a cell whose 8 corners all lie on one side of
//               the transfer function's support, or all hold one value that
//               classifies to alpha 0 (no sample in it can be visible),
//               and a bit per region of 8^3 cells, 1 when all its cells are
//               transparent (a ray crosses such a region without sampling it),
//               copied to each of its cells.
// Every brick computes a voxel's value and gradient from the same neighbours with
// the same arithmetic, so two bricks that both hold a voxel in their aprons hold the
// same bits: an image does not depend on which brick served a sample, hence not on
// the block layout, the budget or what was evicted.
//
// Gradients are quantized to int16 per component with one scale per file (32767
// for half the value range, the largest component either operator can give), and
// computed lazily in tiles of 8^3 cells: the first sample in a tile that needs a
// normal computes the tile's gradients (its cells' corners, (8+1)^3 voxels; the
// first tile on each axis takes the brick's extra half-cell, 9 cells), so a surface
// view pays only for the tiles its visible samples fall in, not for whole bricks
// (on thin vessels a third of the bricks' gradient memory). Transparency flags are
// made at load time (they need only the values).
//
// Loading. A brick's apron comes from its neighbours: from their padded copies when
// they are resident (their interior is the raw brick), from the background when
// they are fill bricks, else by decompressing them.
// prefetch() loads a set in parallel (decompress every member once, then fill
// aprons from each other), so a frame that fits in the budget decompresses each
// brick once; acquire() loads one brick on the calling thread, which is how a
// frame larger than the budget streams (evicting and reloading, never dropping a
// sample).
//
// Ownership and threads: the cache reads from `file`, which must outlive it. All
// members are thread-safe. A Pin keeps its brick resident (and its pointers valid)
// until it is destroyed; pinned bricks are never evicted, so the budget can be
// exceeded by at most one brick per pinning thread.
#pragma once

#include <atomic>
#include <condition_variable>
#include <cstdint>
#include <glm/vec3.hpp>
#include <limits>
#include <list>
#include <memory>
#include <mutex>
#include <span>
#include <unordered_map>
#include <vector>

#include "format/reader.h"
#include "lib/shade/gradient.h"

namespace octvol {

// A quarter of physical memory (or 1 GiB where it cannot be read).
uint64_t defaultMemoryBudget();

struct BrickCacheSetup {
  uint64_t budgetBytes = 0;  // 0: defaultMemoryBudget()
  GradientOperator gradient = GradientOperator::kZuckerHummel;
  // Flag the cells transparent for values outside [supportLo, supportHi] (with a
  // rounding margin); without it no cell is flagged.
  bool flagTransparent = false;
  double supportLo = 0, supportHi = -1;
  // And the cells whose 8 corners hold one value v with v <= zeroBelow or v >=
  // zeroAbove (Classifier::zeroBelow/zeroAbove): every sample in them is exactly v,
  // which classifies to alpha 0 (the background at the end of a ramp).
  float zeroBelow = -std::numeric_limits<float>::infinity();
  float zeroAbove = std::numeric_limits<float>::infinity();
};

// What a cache has done since it was made.
struct CacheStats {
  uint64_t budgetBytes = 0;
  uint64_t residentBytes = 0, peakResidentBytes = 0;
  uint64_t bricksResident = 0;
  uint64_t bricksLoaded = 0;   // padded bricks built (a reload counts again)
  uint64_t bricksEvicted = 0;  // dropped to stay within the budget
  uint64_t gradientTiles = 0;  // gradient tiles computed
  // Raw bricks read to build them (own and apron neighbours; fill bricks included),
  // and the bytes decompressed from stored (non-fill) ones.
  uint64_t bricksDecompressed = 0, bytesDecompressed = 0;
  double loadSeconds = 0;  // loading and gradients, summed over threads

  // What was done since `before` (the counters' differences), with the budget and
  // the bytes resident as they are now: one frame's figures.
  CacheStats since(const CacheStats& before) const {
    CacheStats d = *this;
    d.bricksLoaded -= before.bricksLoaded;
    d.bricksEvicted -= before.bricksEvicted;
    d.gradientTiles -= before.gradientTiles;
    d.bricksDecompressed -= before.bricksDecompressed;
    d.bytesDecompressed -= before.bytesDecompressed;
    d.loadSeconds -= before.loadSeconds;
    return d;
  }
};

// How a brick's cells (0 .. B on each axis, the low corners of the cells its
// samples use) fall into gradient tiles, the same on each axis and for every brick.
struct GradientTiling {
  int perAxis = 0;               // tiles along each axis (B / 8)
  std::vector<uint8_t> tileOf;   // per cell: its tile
  std::vector<uint8_t> localOf;  // per cell: its index inside the tile
  std::vector<int> first;        // per tile: its first cell
  std::vector<int> voxels;       // per tile: voxels held along the axis (cells + 1)
  // Tile index of the cell (x, y, z), x fastest.
  uint32_t tile(int x, int y, int z) const {
    return (uint32_t(tileOf[size_t(z)]) * uint32_t(perAxis) + tileOf[size_t(y)]) *
               uint32_t(perAxis) +
           tileOf[size_t(x)];
  }
};

// One padded brick as a sampler reads it (layout above, x fastest).
struct PaddedBrick {
  glm::ivec3 origin{0};  // volume index of the brick's first voxel
  int edge = 0;          // B
  const void* values = nullptr;
  const uint64_t* transparent = nullptr;  // null: no cell flagged
  // With `transparent`: per region of kRegionCells^3 cells (x fastest, regionStride()
  // a side), 1 when every cell of it that the brick has is transparent; and per cell
  // (as `transparent`), its region's bit.
  const uint64_t* transparentRegions = nullptr;
  const uint64_t* cellInTransparentRegion = nullptr;
  static constexpr int kRegionCells = 8;
  // Gradient tiles made so far (GradientTiling::tile indexes them); null entries are
  // made by Pin::gradientTile().
  const std::atomic<const int16_t*>* tiles = nullptr;
  int valueStride() const { return edge + 4; }
  int cellStride() const { return edge + 2; }
  int regionStride() const { return (edge + 2 + kRegionCells - 1) / kRegionCells; }
};

class BrickCache {
  struct Entry;

 public:
  BrickCache(const format::OctvFile& file, const BrickCacheSetup& setup);
  ~BrickCache();
  BrickCache(const BrickCache&) = delete;
  BrickCache& operator=(const BrickCache&) = delete;

  // Keeps one brick resident while it lives.
  class Pin {
   public:
    Pin() = default;
    Pin(Pin&& o) noexcept : cache_(o.cache_), entry_(o.entry_) { o.entry_ = nullptr; }
    Pin& operator=(Pin&& o) noexcept;
    ~Pin() { reset(); }
    void reset();
    explicit operator bool() const { return entry_ != nullptr; }
    const PaddedBrick& brick() const;
    // Gradient tile t (GradientTiling::tile), computed on first use: 3 int16 per
    // voxel, x fastest over voxels[tx] x voxels[ty] x voxels[tz] starting at the
    // tile's first cell; times gradientUnit() they are value per voxel.
    const int16_t* gradientTile(uint32_t t) const;
    // The gradient of cell voxel (x, y, z) (0 .. B+1 on each axis; voxel
    // origin - 1 + (x, y, z)), dequantized. For code that reads few gradients.
    glm::vec3 gradientAt(int x, int y, int z) const;

   private:
    friend class BrickCache;
    Pin(BrickCache* c, Entry* e) : cache_(c), entry_(e) {}
    BrickCache* cache_ = nullptr;
    Entry* entry_ = nullptr;
  };

  // Brick `index` (format::OctvFile::brickIndex), loaded if needed. Throws
  // FormatError when a brick it reads is damaged.
  Pin acquire(uint32_t index);
  // Loads, in parallel, the bricks of `indices` (in their order) that are not
  // resident, as many as fit in the budget beside what is pinned.
  void prefetch(std::span<const uint32_t> indices);
  bool resident(uint32_t index) const;

  // The factor taking stored gradient components to value per voxel.
  float gradientUnit() const { return gradientUnit_; }
  format::VoxelType voxelType() const { return file_.voxelType(); }
  uint32_t brickOf(const glm::ivec3& voxel) const;
  const GradientTiling& tiling() const { return tiling_; }
  // Bytes one padded brick holds, without gradients.
  uint64_t brickBytes() const;
  CacheStats stats() const;
  const format::OctvFile& file() const { return file_; }

 private:
  size_t transparentWords() const;  // cell and region flags of one brick
  Entry* entryFor(uint32_t index);  // under mutex_
  void allocate(Entry& e) const;
  // Builds the padded bricks of `batch` (marked loading, storage allocated),
  // decompressing each once and taking aprons from each other or resident bricks.
  void load(std::span<Entry* const> batch, bool parallel);
  const int16_t* computeTile(Entry& e, uint32_t t);
  void finishLoading(std::span<Entry* const> batch);
  // A load that failed: the batch is absent again (and waiters are woken).
  void abandon(std::span<Entry* const> batch);
  void release(Entry* e);
  void evictOver(uint64_t budget);  // under mutex_
  void evictLeastRecent();          // under mutex_, lru_ not empty
  void account(int64_t bytes);      // under mutex_

  const format::OctvFile& file_;
  BrickCacheSetup setup_;
  glm::ivec3 dims_, grid_;
  int edge_, log2_;
  GradientTiling tiling_;
  float gradientScale_, gradientUnit_;
  float transparentLo_, transparentHi_;

  mutable std::mutex mutex_;
  std::condition_variable loaded_;
  std::unordered_map<uint32_t, std::unique_ptr<Entry>> entries_;
  std::list<Entry*> lru_;  // resident and not pinned, most recent first
  CacheStats stats_;
  uint64_t stamp_ = 0;    // counts prefetch() calls
  uint64_t batches_ = 0;  // counts load() calls
  std::atomic<uint64_t> bricksDecompressed_{0}, bytesDecompressed_{0}, gradientTiles_{0};
  std::atomic<uint64_t> loadNanos_{0};
  std::atomic<uint64_t> pendingBytes_{0};  // tiles' bytes not yet in stats_
};

}  // namespace octvol
