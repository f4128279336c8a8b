#include "lib/octree/leaf_grid.h"

#include <algorithm>
#include <array>
#include <cmath>
#include <limits>
#include <type_traits>

#include "format/error.h"

namespace octvol {

void LeafRange::merge(const LeafRange& o) {
  min = std::min(min, o.min);
  max = std::max(max, o.max);
  // All-NaN only if both are; NaN-free only if both are; otherwise some.
  nan = (nan == 2 && o.nan == 2) ? 2 : (nan == 0 && o.nan == 0) ? 0 : 1;
}

LeafGrid::LeafGrid(const glm::u32vec3& volumeDims, int leafLog2, uint32_t firstSlice,
                   uint32_t slices)
    : leafLog2_(leafLog2) {
  const uint64_t s = uint64_t(1) << leafLog2;
  const uint64_t last = std::min<uint64_t>(uint64_t(firstSlice) + slices, volumeDims.z);
  dims_.x = uint32_t((volumeDims.x + s - 1) / s);
  dims_.y = uint32_t((volumeDims.y + s - 1) / s);
  firstZ_ = uint32_t(firstSlice / s);
  dims_.z = uint32_t((last + s - 1) / s) - firstZ_;
  leaves_.resize(size_t(dims_.x) * dims_.y * dims_.z);
}

namespace {

// Integer voxels hold neither NaN nor Inf: per leaf row of the octant, a running
// min and max per x over the leaf's rows (one vector instruction per few voxels),
// then each leaf's share of the row reduced.
template <class T>
void summariseIntegerOctant(const SlabView<T>& view, const glm::u32vec3& origin,
                            const glm::u32vec3& extent, LeafGrid& grid) {
  const uint32_t s = 1u << grid.leafLog2();
  const glm::u32vec3 leaves = (extent + glm::u32vec3(s - 1)) / s;
  constexpr size_t kMaxWidth = 64 * 8;  // 64 leaves of 8
  OCTVOL_CHECK(extent.x <= kMaxWidth);
  std::array<T, kMaxWidth> mn, mx;
  for (uint32_t lz = 0; lz < leaves.z; ++lz)
    for (uint32_t ly = 0; ly < leaves.y; ++ly) {
      std::fill_n(mn.begin(), extent.x, std::numeric_limits<T>::max());
      std::fill_n(mx.begin(), extent.x, std::numeric_limits<T>::lowest());
      const uint32_t z1 = std::min((lz + 1) * s, extent.z), y1 = std::min((ly + 1) * s, extent.y);
      for (uint32_t z = lz * s; z < z1; ++z)
        for (uint32_t y = ly * s; y < y1; ++y) {
          const T* __restrict row = view.row(origin.y + y, origin.z + z) + origin.x;
          T* __restrict lo = mn.data();
          T* __restrict hi = mx.data();
          for (uint32_t x = 0; x < extent.x; ++x) {
            const T v = row[x];
            lo[x] = v < lo[x] ? v : lo[x];
            hi[x] = v > hi[x] ? v : hi[x];
          }
        }
      for (uint32_t lx = 0; lx < leaves.x; ++lx) {
        const uint32_t x0 = lx * s, x1 = std::min(x0 + s, extent.x);
        LeafRange r;
        r.min = float(*std::min_element(mn.begin() + x0, mn.begin() + x1));
        r.max = float(*std::max_element(mx.begin() + x0, mx.begin() + x1));
        grid.at(origin.x / s + lx, origin.y / s + ly, origin.z / s + lz) = r;
      }
    }
}

}  // namespace

template <class T>
uint64_t summariseOctant(const SlabView<T>& view, const glm::u32vec3& origin,
                         const glm::u32vec3& extent, LeafGrid& grid) {
  if constexpr (std::is_integral_v<T>) {
    summariseIntegerOctant(view, origin, extent, grid);
    return 0;
  }
  const uint32_t s = 1u << grid.leafLog2();
  const glm::u32vec3 leaves = (extent + glm::u32vec3(s - 1)) / s;
  // Running min/max per leaf of the octant, in the voxel type; non-finite voxels
  // (NaN, +-Inf: float only) drop out and are counted apart.
  constexpr size_t kMaxLeaves = 64;
  std::array<T, kMaxLeaves> mn, mx;
  std::array<uint32_t, kMaxLeaves> nans, counts;
  uint64_t nanTotal = 0;
  for (uint32_t lz = 0; lz < leaves.z; ++lz)
    for (uint32_t ly = 0; ly < leaves.y; ++ly) {
      mn.fill(std::numeric_limits<T>::max());
      mx.fill(std::numeric_limits<T>::lowest());
      nans.fill(0);
      counts.fill(0);
      const uint32_t z1 = std::min((lz + 1) * s, extent.z), y1 = std::min((ly + 1) * s, extent.y);
      for (uint32_t z = lz * s; z < z1; ++z)
        for (uint32_t y = ly * s; y < y1; ++y) {
          const T* row = view.row(origin.y + y, origin.z + z) + origin.x;
          for (uint32_t lx = 0; lx < leaves.x; ++lx) {
            const uint32_t x0 = lx * s, x1 = std::min(x0 + s, extent.x);
            T a = mn[lx], b = mx[lx];
            // NaN and +-Inf are one class (--nan): counted, and left out of min/max.
            uint32_t bad = 0;
            if constexpr (std::is_floating_point_v<T>)
              for (uint32_t x = x0; x < x1; ++x) bad += std::isfinite(row[x]) ? 0 : 1;
            if (bad == 0) {
              for (uint32_t x = x0; x < x1; ++x) {
                const T v = row[x];
                a = v < a ? v : a;
                b = v > b ? v : b;
              }
            } else {
              for (uint32_t x = x0; x < x1; ++x) {
                const T v = row[x];
                if (!std::isfinite(double(v))) continue;
                a = v < a ? v : a;
                b = v > b ? v : b;
              }
            }
            mn[lx] = a;
            mx[lx] = b;
            counts[lx] += x1 - x0;
            nans[lx] += bad;
          }
        }
      for (uint32_t lx = 0; lx < leaves.x; ++lx) {
        LeafRange r;
        if (nans[lx] < counts[lx]) {
          r.min = float(mn[lx]);
          r.max = float(mx[lx]);
        }
        r.nan = nans[lx] == 0 ? 0 : (nans[lx] == counts[lx] ? 2 : 1);
        nanTotal += nans[lx];
        grid.at(origin.x / s + lx, origin.y / s + ly, origin.z / s + lz) = r;
      }
    }
  return nanTotal;
}

template uint64_t summariseOctant<uint8_t>(const SlabView<uint8_t>&, const glm::u32vec3&,
                                           const glm::u32vec3&, LeafGrid&);
template uint64_t summariseOctant<uint16_t>(const SlabView<uint16_t>&, const glm::u32vec3&,
                                            const glm::u32vec3&, LeafGrid&);
template uint64_t summariseOctant<int16_t>(const SlabView<int16_t>&, const glm::u32vec3&,
                                           const glm::u32vec3&, LeafGrid&);
template uint64_t summariseOctant<float>(const SlabView<float>&, const glm::u32vec3&,
                                         const glm::u32vec3&, LeafGrid&);

}  // namespace octvol
