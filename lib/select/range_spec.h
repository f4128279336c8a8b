// An intensity range to precompute a block selection for: "[NAME=]LO:HI".
#pragma once

#include <string>
#include <string_view>

namespace octvol {

struct RangeSpec {
  std::string name;  // at most 31 bytes of [A-Za-z0-9_.+-]
  double lo = 0.0;   // inclusive, in stored voxel units
  double hi = 0.0;   // inclusive
};

// Parses "LO:HI" or "NAME=LO:HI"; an unnamed range is called "LO-HI". Throws UsageError.
RangeSpec parseRangeSpec(std::string_view text);

}  // namespace octvol
