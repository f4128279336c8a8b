#include "lib/blocks/clip_box.h"

#include <glm/common.hpp>
#include <glm/vector_relational.hpp>
#include <string>

#include "format/error.h"

namespace octvol {

ClipBox blockBox(const format::BlockRecord& b, const ClipBox& clip) {
  const float s = float(1u << b.log2Size);
  const glm::vec3 o = glm::vec3(b.x, b.y, b.z) - 0.5f;
  return {glm::max(o, clip.lo), glm::min(o + s, clip.hi)};
}

ClipBox subvolumeClip(const glm::u32vec3& dims, const std::optional<glm::ivec3>& subLo,
                      const std::optional<glm::ivec3>& subHi) {
  glm::ivec3 lo(0), hi(dims);
  if (subLo) lo = glm::max(lo, *subLo);
  if (subHi) hi = glm::min(hi, *subHi);
  if (glm::any(glm::greaterThanEqual(lo, hi))) {
    auto corner = [](const std::optional<glm::ivec3>& c, const std::string& otherwise) {
      return c ? std::to_string(c->x) + "," + std::to_string(c->y) + "," + std::to_string(c->z)
               : otherwise;
    };
    throw UsageError("--subvolume " + corner(subLo, "0,0,0") + ":" + corner(subHi, "(the end)") +
                     " does not meet the volume (dims " + std::to_string(dims.x) + "x" +
                     std::to_string(dims.y) + "x" + std::to_string(dims.z) +
                     "): on every axis lo must be below hi and below the dim (corners past the "
                     "volume are clamped to it)");
  }
  return {glm::vec3(lo) - 0.5f, glm::vec3(hi) - 0.5f};
}

std::vector<format::BlockRecord> blocksMeeting(std::span<const format::BlockRecord> blocks,
                                               const ClipBox& clip) {
  std::vector<format::BlockRecord> kept;
  for (const format::BlockRecord& b : blocks) {
    const ClipBox box = blockBox(b, clip);
    if (box.lo.x < box.hi.x && box.lo.y < box.hi.y && box.lo.z < box.hi.z) kept.push_back(b);
  }
  return kept;
}

}  // namespace octvol
