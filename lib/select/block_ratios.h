// The r_i of block selection (paper Section 3.1), indexed by block size.
//
// r[k] bounds the fraction of empty voxels a block of 2^k voxels per side may hold:
// an octant of that size becomes a block when its empty fraction is below r[k].
// r[k] = 0 means "never a block of this size". Coarser sizes may not be more
// lenient than finer ones (r non-decreasing toward the leaves), and the smallest
// size must take every octant that is not wholly empty (r = 1), so that the blocks
// cover every non-empty voxel.
#pragma once

#include <array>
#include <string>
#include <string_view>

#include "format/layout.h"

namespace octvol {

struct BlockRatios {
  std::array<float, format::kRatioSlots> r{};

  int minLog2() const;  // smallest size with r > 0
  int maxLog2() const;  // largest size with r > 0

  // The paper's equation (1) mapped to sizes: 32:0.4, 16:0.5, 8:0.6, 4:1.
  static BlockRatios paperDefault();
  // Parses "SIZE:R,SIZE:R,..." (e.g. "32:0.4,16:0.5,8:0.6,4:1"); throws UsageError.
  static BlockRatios parse(std::string_view text);
  // Throws UsageError when the rules above do not hold.
  void validate() const;
  std::string toString() const;
};

}  // namespace octvol
