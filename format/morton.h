// The depth-first order of blocks (SPEC.md, Selections): interleaved bits of an
// octant's corner, x lowest, so that ascending keys visit children 0..7 at every level.
#pragma once

#include <cstdint>

namespace octvol::format {

// Key of the corner (x, y, z), each below 2^21.
inline uint64_t mortonKey(uint32_t x, uint32_t y, uint32_t z) {
  uint64_t key = 0;
  for (int b = 0; b < 21; ++b)
    key |= uint64_t(x >> b & 1) << (3 * b) | uint64_t(y >> b & 1) << (3 * b + 1) |
           uint64_t(z >> b & 1) << (3 * b + 2);
  return key;
}

}  // namespace octvol::format
