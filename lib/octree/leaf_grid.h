// The octree's bottom level: the value range of every leaf cube of the volume.
//
// octbuild fills one slab's leaves brick by brick while streaming, reading the slab in
// place (leaves never straddle bricks, so bricks can be summarised in parallel);
// NodeTableBuilder then folds them into the node table. 12 bytes per leaf: 6 MiB for a
// 32-slice slab of 2048 x 2048.
#pragma once

#include <cstdint>
#include <glm/vec3.hpp>
#include <limits>
#include <vector>

#include "lib/volume/slab_view.h"

namespace octvol {

// min > max marks a range with no value (a leaf wholly NaN).
struct LeafRange {
  float min = std::numeric_limits<float>::infinity();
  float max = -std::numeric_limits<float>::infinity();
  uint8_t nan = 0;  // 0: no NaN, 1: some NaN, 2: every voxel NaN

  bool hasValue() const { return min <= max; }
  void merge(const LeafRange& o);
};

class LeafGrid {
 public:
  // The leaves of slices [firstSlice, firstSlice + slices) of the volume, clipped to it
  // (firstSlice a multiple of the leaf size).
  LeafGrid(const glm::u32vec3& volumeDims, int leafLog2, uint32_t firstSlice, uint32_t slices);

  const glm::u32vec3& dims() const { return dims_; }  // leaves per axis held
  uint32_t firstLeafZ() const { return firstZ_; }
  int leafLog2() const { return leafLog2_; }
  // Leaf (x, y, z) of the volume; z within [firstLeafZ(), firstLeafZ() + dims().z).
  LeafRange& at(uint32_t x, uint32_t y, uint32_t z) { return leaves_[index(x, y, z)]; }
  const LeafRange& at(uint32_t x, uint32_t y, uint32_t z) const { return leaves_[index(x, y, z)]; }

 private:
  size_t index(uint32_t x, uint32_t y, uint32_t z) const {
    return x + size_t(dims_.x) * (y + size_t(dims_.y) * (z - firstZ_));
  }
  glm::u32vec3 dims_;
  uint32_t firstZ_ = 0;
  int leafLog2_;
  std::vector<LeafRange> leaves_;
};

// Summarises the leaves of the octant [origin, origin + extent) straight from the
// slab (origin a multiple of the leaf size, extent at most 64 leaves per axis and
// clipped to the volume). Returns the number of NaN voxels seen.
template <class T>
uint64_t summariseOctant(const SlabView<T>& view, const glm::u32vec3& origin,
                         const glm::u32vec3& extent, LeafGrid& grid);

}  // namespace octvol
