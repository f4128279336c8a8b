// Boxes of samples: a block's half-open box, the subvolume a frame is clipped to,
// and the blocks that meet it. Half-open boxes give every sample of the view grid to
// exactly one block, which is what lets every path composite the same samples.
#pragma once

#include <glm/vec3.hpp>
#include <optional>
#include <span>
#include <vector>

#include "format/layout.h"

namespace octvol {

// A half-open box [lo, hi) in volume coordinates.
struct ClipBox {
  glm::vec3 lo{0}, hi{0};
  bool contains(const glm::vec3& p) const {
    return p.x >= lo.x && p.y >= lo.y && p.z >= lo.z && p.x < hi.x && p.y < hi.y && p.z < hi.z;
  }
};

// The box of a block, [o - 0.5, o + s - 0.5), intersected with `clip`.
ClipBox blockBox(const format::BlockRecord& b, const ClipBox& clip);

// The sample box of the voxels [lo, hi) (default: the whole volume) within `dims`.
// Throws UsageError when the subvolume does not meet the volume.
ClipBox subvolumeClip(const glm::u32vec3& dims, const std::optional<glm::ivec3>& lo,
                      const std::optional<glm::ivec3>& hi);

// The blocks whose box meets `clip`, in their order (Section 5's subvolume).
std::vector<format::BlockRecord> blocksMeeting(std::span<const format::BlockRecord> blocks,
                                               const ClipBox& clip);

}  // namespace octvol
