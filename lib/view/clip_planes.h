// Clipping planes (--clip nx,ny,nz,d): each keeps the world points p with
// n . p + d >= 0 (the side its normal points to, as OpenGL's clip planes do) and the
// frame draws only what every plane keeps. Planes are given in the camera's space
// (the file's world, or index space scaled by the spacing; lib/view/camera.h).
//
// Every raycasting path narrows each ray's samples by the same RayClip, from the ray's
// own integers, so the paths still take the same samples; a block that lies wholly
// on the removed side of one plane is not projected at all.
#pragma once

#include <cstdint>
#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>
#include <glm/vec4.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "lib/view/camera.h"

namespace octvol {

struct ClipPlane {
  glm::dvec3 normal{0, 0, 1};
  double offset = 0;  // d: keeps n . p + d >= 0
};

// The most planes a frame takes (texture mapping's shader holds this many).
inline constexpr size_t kMaxClipPlanes = 6;

// "nx,ny,nz,d" as a plane; throws UsageError naming --clip for anything else, a zero
// normal or a value that is not finite.
ClipPlane parseClipPlane(const std::string& text);

// The planes of a frame moved into a level's volume coordinates (the grid's), with
// what a ray needs of them.
class RayClip {
 public:
  // `worldFromVolume`: the level's index-to-world map in the camera's space (its
  // translation too).
  RayClip(std::span<const ClipPlane> planes, const glm::dmat4& worldFromVolume);

  // Narrows [k0, k1] to the samples of `ray` (a grid's ViewGrid::ray) that every plane
  // keeps (k0 > k1 when none). The same ray gives the same range on any path.
  void narrow(const GridRay& ray, int32_t& k0, int32_t& k1) const;
  // Whether one plane removes the whole box [lo, hi] (volume coordinates), by a margin
  // of 1e-3 voxel so that no sample a ray keeps lies in it.
  bool removes(const glm::vec3& lo, const glm::vec3& hi) const;
  bool empty() const { return planes_.empty(); }
  // The planes in volume coordinates as (normal, offset): kept where
  // dot(xyz, v) + w >= 0 (for a shader's test).
  std::vector<glm::vec4> volumePlanes() const;

 private:
  struct Plane {
    glm::dvec3 normal;  // in volume coordinates (not unit)
    double offset;
    double perVoxel;  // |normal|: the margin's scale
  };
  std::vector<Plane> planes_;
};

// A frame's RayClip, or none without planes. Throws UsageError for more than
// kMaxClipPlanes.
std::optional<RayClip> frameClip(std::span<const ClipPlane> planes,
                                 const glm::dmat4& worldFromVolume);

}  // namespace octvol
