// Block selection for one intensity range (paper Section 3.1), one region at a time.
//
// What "empty" means. A renderer samples trilinearly, so a sample anywhere in the
// box of voxel v (v +- 0.5 per axis) blends voxels within one step of v. Such a
// sample can fall inside [lo, hi] only if the 3x3x3 neighbourhood of v (indices
// clamped at the volume's faces, as clamp-to-edge sampling does) holds a value in
// the range, or values on both sides of it. A voxel is NON-EMPTY when that holds,
// EMPTY otherwise; NaN voxels never make a neighbourhood non-empty. Blocks cover
// every non-empty voxel, so rendering only the blocks loses no sample a full-volume
// raycaster would see with a transfer function that is zero outside [lo, hi]. The
// gradient operator reaches one voxel further; that is the apron a renderer adds
// when it extracts a block, and does not change which voxels are empty.
//
// Why regions. Blocks are never larger than the largest size with r > 0 (32 by
// default), so the depth-first selection inside each aligned region of that size
// is independent of every other region: octbuild selects region by region while it
// streams slabs, in parallel, with memory bounded by one region.
//
// The empty fraction of an octant counts only its voxels inside the volume (a
// renderer clips to the volume box), so octants straddling the faces of
// non-power-of-two volumes are judged on what they hold.
#pragma once

#include <algorithm>
#include <array>
#include <cstdint>
#include <glm/common.hpp>
#include <glm/vec3.hpp>
#include <vector>

#include "format/layout.h"
#include "lib/select/block_ratios.h"
#include "lib/volume/slab_view.h"

namespace octvol {

struct SelectionStats {
  std::array<uint64_t, format::kRatioSlots> blocksPerLog2{};
  uint64_t nonEmptyVoxels = 0;
  uint64_t coveredVoxels = 0;  // in-volume voxels inside blocks

  void add(const SelectionStats& o);
  uint64_t blockCount() const;
};

// Maps a voxel value to its class for one range: 1 below, 2 inside, 4 above, 0 NaN.
// Integer types use a lookup table built once per range.
template <class T>
class RangeClassifier {
 public:
  RangeClassifier(double lo, double hi);
  uint8_t operator()(T v) const;
  double lo() const { return lo_; }
  double hi() const { return hi_; }

 private:
  double lo_, hi_;
  std::vector<uint8_t> table_;
};

// Number of voxels of the octant [origin, origin + size) inside a volume of dims.
uint64_t voxelsInVolume(const glm::u32vec3& origin, uint32_t size, const glm::u32vec3& dims);

// Selects the blocks of one region for one range. Holds scratch buffers, so keep
// one per thread.
class RegionSelector {
 public:
  explicit RegionSelector(const BlockRatios& ratios);
  int regionLog2() const { return regionLog2_; }

  // Appends, in depth-first order (children 0..7), the blocks of the region whose
  // low corner is `origin` (a multiple of the region size) and adds to stats.
  template <class T>
  void select(const SlabView<T>& view, const glm::u32vec3& origin,
              const RangeClassifier<T>& classify, std::vector<format::BlockRecord>& out,
              SelectionStats& stats);

  // Whether a voxel is non-empty under the rule above, after the last select():
  // index (x, y, z) relative to that region's origin. For tests.
  bool nonEmptyAt(uint32_t x, uint32_t y, uint32_t z) const;

 private:
  void descend(int k, const glm::u32vec3& cell, std::vector<format::BlockRecord>& out,
               SelectionStats& stats);

  BlockRatios ratios_;
  int regionLog2_;
  int minLog2_;
  glm::u32vec3 origin_{0};
  glm::u32vec3 dims_{0};
  std::vector<uint8_t> cls_, tmpX_, tmpY_, nonEmpty_;
  std::vector<std::vector<uint32_t>> counts_;  // counts_[k]: non-empty voxels per 2^k cell
};

}  // namespace octvol
