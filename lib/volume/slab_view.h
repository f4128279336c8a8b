// A window of consecutive z-slices of a volume, held in memory while octbuild
// streams: what one slab pass reads voxels from.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <glm/vec3.hpp>

namespace octvol {

// Voxels of consecutive slices held in memory, read with indices clamped to the
// volume (edge replication). The held slices must include every clamped z asked.
template <class T>
struct SlabView {
  const T* data = nullptr;  // slice firstZ first, x fastest
  glm::u32vec3 dims{0};     // of the whole volume
  uint32_t firstZ = 0;
  uint32_t slices = 0;

  const T* row(int64_t y, int64_t z) const {
    y = std::clamp<int64_t>(y, 0, int64_t(dims.y) - 1);
    z = std::clamp<int64_t>(z, 0, int64_t(dims.z) - 1) - firstZ;
    return data + (size_t(z) * dims.y + size_t(y)) * dims.x;
  }
};

}  // namespace octvol
