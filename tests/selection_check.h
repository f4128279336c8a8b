// Checks a stored block selection against the selection rule, by brute force.
//
// Independent of lib/select: the non-empty mask is computed voxel by voxel from
// the rule's definition (3x3x3 neighbourhood, indices clamped), then the blocks are
// checked for overlap, coverage, their r_i, exactness of the depth-first choice,
// depth-first order and the recorded statistics.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <span>
#include <vector>

#include "format/layout.h"
#include "lib/select/block_ratios.h"

namespace octvol::test {

template <class T>
std::vector<uint8_t> nonEmptyMask(const std::vector<T>& v, const glm::u32vec3& d, double lo,
                                  double hi) {
  std::vector<uint8_t> mask(v.size(), 0);
  auto at = [&](int64_t x, int64_t y, int64_t z) {
    x = std::clamp<int64_t>(x, 0, d.x - 1);
    y = std::clamp<int64_t>(y, 0, d.y - 1);
    z = std::clamp<int64_t>(z, 0, d.z - 1);
    return double(v[size_t(x + int64_t(d.x) * (y + int64_t(d.y) * z))]);
  };
  for (int64_t z = 0; z < d.z; ++z)
    for (int64_t y = 0; y < d.y; ++y)
      for (int64_t x = 0; x < d.x; ++x) {
        bool in = false, below = false, above = false;
        for (int dz = -1; dz <= 1; ++dz)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              double s = at(x + dx, y + dy, z + dz);
              if (std::isnan(s)) continue;
              if (s < lo)
                below = true;
              else if (s > hi)
                above = true;
              else
                in = true;
            }
        mask[size_t(x + int64_t(d.x) * (y + int64_t(d.y) * z))] = in || (below && above);
      }
  return mask;
}

inline uint64_t mortonOf(const format::BlockRecord& b) {
  uint64_t key = 0;
  for (int i = 0; i < 21; ++i) {
    key |= uint64_t(b.x >> i & 1) << (3 * i);
    key |= uint64_t(b.y >> i & 1) << (3 * i + 1);
    key |= uint64_t(b.z >> i & 1) << (3 * i + 2);
  }
  return key;
}

// Every invariant of one selection; failures are reported through gtest.
inline void checkSelection(const std::vector<uint8_t>& mask, const glm::u32vec3& d,
                           std::span<const format::BlockRecord> blocks,
                           const format::SelectionRecord& rec, const BlockRatios& ratios) {
  auto idx = [&](uint64_t x, uint64_t y, uint64_t z) { return size_t(x + d.x * (y + d.y * z)); };
  // Counts of in-volume and non-empty voxels of an octant.
  auto count = [&](const glm::u32vec3& o, uint32_t s, uint64_t& inVol, uint64_t& ne) {
    inVol = ne = 0;
    for (uint64_t z = o.z; z < std::min<uint64_t>(o.z + s, d.z); ++z)
      for (uint64_t y = o.y; y < std::min<uint64_t>(o.y + s, d.y); ++y)
        for (uint64_t x = o.x; x < std::min<uint64_t>(o.x + s, d.x); ++x) {
          ++inVol;
          ne += mask[idx(x, y, z)];
        }
  };
  std::vector<uint8_t> covered(mask.size(), 0);
  std::array<uint64_t, format::kRatioSlots> perSize{};
  uint64_t coveredVoxels = 0;
  const int minK = ratios.minLog2(), maxK = ratios.maxLog2();
  uint64_t prevKey = 0;
  for (size_t i = 0; i < blocks.size(); ++i) {
    const format::BlockRecord& b = blocks[i];
    const int k = b.log2Size;
    ASSERT_GE(k, minK);
    ASSERT_LE(k, maxK);
    const uint32_t s = 1u << k;
    ASSERT_EQ(b.x % s, 0u);
    ASSERT_EQ(b.y % s, 0u);
    ASSERT_EQ(b.z % s, 0u);
    const uint64_t key = mortonOf(b);
    if (i > 0) {
      EXPECT_GT(key, prevKey) << "blocks are not in depth-first order at " << i;
    }
    prevKey = key;
    perSize[size_t(k)]++;
    uint64_t inVol, ne;
    count({b.x, b.y, b.z}, s, inVol, ne);
    ASSERT_GT(inVol, 0u) << "block outside the volume";
    EXPECT_GT(ne, 0u) << "a wholly empty block at " << b.x << "," << b.y << "," << b.z;
    if (k > minK) {
      EXPECT_LT(double(inVol - ne) / double(inVol), ratios.r[size_t(k)])
          << "block of size " << s << " breaks its r";
    }
    if (k < maxK) {  // the parent octant was visited and refused
      const uint32_t ps = s * 2;
      uint64_t pIn, pNe;
      count({b.x / ps * ps, b.y / ps * ps, b.z / ps * ps}, ps, pIn, pNe);
      EXPECT_GE(double(pIn - pNe) / double(pIn), ratios.r[size_t(k) + 1])
          << "the parent of a size-" << s << " block qualified itself";
    }
    coveredVoxels += inVol;
    for (uint64_t z = b.z; z < std::min<uint64_t>(b.z + s, d.z); ++z)
      for (uint64_t y = b.y; y < std::min<uint64_t>(b.y + s, d.y); ++y)
        for (uint64_t x = b.x; x < std::min<uint64_t>(b.x + s, d.x); ++x) {
          ASSERT_EQ(covered[idx(x, y, z)], 0) << "blocks overlap at " << x << "," << y << "," << z;
          covered[idx(x, y, z)] = 1;
        }
  }
  uint64_t nonEmpty = 0, uncovered = 0;
  for (size_t i = 0; i < mask.size(); ++i) {
    nonEmpty += mask[i];
    if (mask[i] && !covered[i] && uncovered++ == 0)
      ADD_FAILURE() << "non-empty voxel " << i << " lies in no block";
  }
  EXPECT_EQ(rec.nonEmptyVoxels, nonEmpty);
  EXPECT_EQ(rec.coveredVoxels, coveredVoxels);
  EXPECT_EQ(rec.blockCount, blocks.size());
  for (size_t k = 0; k < perSize.size(); ++k) EXPECT_EQ(rec.blocksPerLog2[k], perSize[k]);
}

}  // namespace octvol::test
