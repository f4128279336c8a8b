// Counts level 0's value histogram (format 1.4) while octbuild streams the volume.
//
// The bins follow format::binLayoutFor() of the value range, which is known only once
// every slab has been seen. Each slab is counted at the layout of the range seen so
// far (the slab's own range is known from its leaves before it is counted), and when
// a slab widens the range the bins already counted merge into the wider ones: every
// bin of width 2^k lies inside one bin of width 2^(k+1), so the result is the same as
// counting at the final layout, and the same whatever the slab size or thread count.
// A slab comes as boxes (its bricks): a box known to hold one value (a fill or
// constant brick) is counted without reading it, the others voxel by voxel, in
// parallel, runs of one value a chunk at a time. Memory: one set of at most
// format::kHistogramBins counts, plus one per thread while a slab is counted.
#pragma once

#include <cstdint>
#include <glm/vec3.hpp>
#include <optional>
#include <span>
#include <vector>

#include "format/layout.h"
#include "format/value_histogram.h"
#include "lib/volume/slab_view.h"

namespace octvol {

class HistogramBuilder {
 public:
  explicit HistogramBuilder(format::VoxelType type);

  // Voxels [origin, origin + extent) of the volume; `value` set when every one of them
  // holds that value (it is then not read).
  struct Box {
    glm::u32vec3 origin{0}, extent{0};
    std::optional<double> value;
  };

  // Counts the boxes of `view`, whose finite values lie in [lo, hi] (lo > hi: they hold
  // only NaN or Inf). Every voxel of the volume is to be counted once, in any order.
  template <class T>
  void addBoxes(const SlabView<T>& view, std::span<const Box> boxes, double lo, double hi);

  // The histogram of every voxel counted so far.
  format::ValueHistogram result() const;

 private:
  // Makes the bins cover [lo, hi] as well as the range counted so far.
  void widen(double lo, double hi);

  bool integral_;
  double lo_, hi_;  // the finite range counted so far (lo_ > hi_: none yet)
  format::BinLayout layout_;
  std::vector<uint64_t> counts_;
  uint64_t nan_ = 0, posInf_ = 0, negInf_ = 0;
};

}  // namespace octvol
