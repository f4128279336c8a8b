#include "lib/octree/leaf_grid.h"

#include <algorithm>
#include <cmath>

namespace octvol {

void LeafRange::merge(const LeafRange& o) {
  min = std::min(min, o.min);
  max = std::max(max, o.max);
  // All-NaN only if both are; NaN-free only if both are; otherwise some.
  nan = (nan == 2 && o.nan == 2) ? 2 : (nan == 0 && o.nan == 0) ? 0 : 1;
}

LeafGrid::LeafGrid(const glm::u32vec3& volumeDims, int leafLog2) : leafLog2_(leafLog2) {
  uint32_t s = 1u << leafLog2;
  dims_ = (volumeDims + glm::u32vec3(s - 1)) / s;
  leaves_.resize(size_t(dims_.x) * dims_.y * dims_.z);
}

namespace {
template <class T>
inline bool isNaN(T v) {
  if constexpr (std::is_floating_point_v<T>) return std::isnan(v);
  else return false;
}
}  // namespace

template <class T>
uint64_t summariseBrick(const T* brick, int brickLog2, const glm::u32vec3& origin,
                        const glm::u32vec3& extent, LeafGrid& grid) {
  const uint32_t b = 1u << brickLog2;
  const uint32_t s = 1u << grid.leafLog2();
  uint64_t nanCount = 0;
  for (uint32_t lz = 0; lz < extent.z; lz += s)
    for (uint32_t ly = 0; ly < extent.y; ly += s)
      for (uint32_t lx = 0; lx < extent.x; lx += s) {
        LeafRange r;
        uint64_t nans = 0, voxels = 0;
        const uint32_t ez = std::min(lz + s, extent.z), ey = std::min(ly + s, extent.y),
                       ex = std::min(lx + s, extent.x);
        for (uint32_t z = lz; z < ez; ++z)
          for (uint32_t y = ly; y < ey; ++y) {
            const T* row = brick + (size_t(z) * b + y) * b;
            for (uint32_t x = lx; x < ex; ++x) {
              T v = row[x];
              if (isNaN(v)) {
                ++nans;
                continue;
              }
              float f = float(v);
              r.min = std::min(r.min, f);
              r.max = std::max(r.max, f);
            }
            voxels += ex - lx;
          }
        r.nan = nans == 0 ? 0 : (nans == voxels ? 2 : 1);
        nanCount += nans;
        grid.at((origin.x + lx) / s, (origin.y + ly) / s, (origin.z + lz) / s) = r;
      }
  return nanCount;
}

template uint64_t summariseBrick<uint8_t>(const uint8_t*, int, const glm::u32vec3&,
                                          const glm::u32vec3&, LeafGrid&);
template uint64_t summariseBrick<uint16_t>(const uint16_t*, int, const glm::u32vec3&,
                                           const glm::u32vec3&, LeafGrid&);
template uint64_t summariseBrick<int16_t>(const int16_t*, int, const glm::u32vec3&,
                                          const glm::u32vec3&, LeafGrid&);
template uint64_t summariseBrick<float>(const float*, int, const glm::u32vec3&,
                                        const glm::u32vec3&, LeafGrid&);

}  // namespace octvol
