// An intensity range to precompute a block selection for: "[NAME=]LO:HI".
#pragma once

#include <string>
#include <string_view>

#include "format/value_scaling.h"

namespace octvol {

struct RangeSpec {
  std::string name;  // at most 31 bytes of [A-Za-z0-9_.+-]
  double lo = 0.0;   // inclusive, in stored voxel units (as parsed: real units)
  double hi = 0.0;   // inclusive
};

// Parses "LO:HI" or "NAME=LO:HI"; an unnamed range is called "LO-HI". Throws UsageError.
// The range is read in the file's real units (what the user writes, e.g. HU).
RangeSpec parseRangeSpec(std::string_view text);

// `real` (in real units) moved onto stored values: both ends through `scaling`, in
// order (a negative slope swaps them); the name stays.
RangeSpec storedRange(const RangeSpec& real, const format::ValueScaling& scaling);

}  // namespace octvol
