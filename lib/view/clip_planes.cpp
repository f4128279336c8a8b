#include "lib/view/clip_planes.h"

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>

#include "format/error.h"
#include "lib/util/number_list.h"

namespace octvol {

ClipPlane parseClipPlane(const std::string& text) {
  const std::vector<double> v = parseNumbers(text, 4, "--clip");
  for (double x : v)
    if (!std::isfinite(x)) throw UsageError("--clip '" + text + "': every value must be finite");
  if (v[0] == 0 && v[1] == 0 && v[2] == 0)
    throw UsageError("--clip '" + text +
                     "': the normal nx,ny,nz must not be zero (the plane keeps n . p + d >= 0)");
  return {glm::dvec3(v[0], v[1], v[2]), v[3]};
}

RayClip::RayClip(std::span<const ClipPlane> planes, const glm::dmat4& worldFromVolume) {
  // n . (A v + t) + d = (A^T n) . v + (n . t + d).
  const glm::dmat3 a(worldFromVolume);
  const glm::dvec3 t(worldFromVolume[3]);
  for (const ClipPlane& p : planes) {
    // Scaled to a unit normal first, so a tiny or huge one changes nothing.
    const double len = glm::length(p.normal);
    const glm::dvec3 n = p.normal / len;
    const glm::dvec3 nv = glm::transpose(a) * n;
    planes_.push_back({nv, glm::dot(n, t) + p.offset / len, glm::length(nv)});
  }
}

void RayClip::narrow(const GridRay& ray, int32_t& k0, int32_t& k1) const {
  const glm::dvec3 origin(ray.origin), dir(ray.dir);
  for (const Plane& p : planes_) {
    if (k0 > k1) return;
    // Kept where at + k perStep >= 0.
    const double at = glm::dot(p.normal, origin) + p.offset;
    const double perStep = glm::dot(p.normal, dir);
    if (perStep == 0) {
      if (!(at >= 0)) k1 = k0 - 1;
      continue;
    }
    const double edge = -at / perStep;
    // Beyond what an int holds the ray is wholly on one side.
    const double limit = 2147483647.0;
    if (perStep > 0) {
      const double first = std::ceil(edge);
      if (first > limit)
        k1 = k0 - 1;
      else if (first > double(k0))
        k0 = int32_t(first);
    } else {
      const double last = std::floor(edge);
      if (last < -limit)
        k1 = k0 - 1;
      else if (last < double(k1))
        k1 = int32_t(last);
    }
  }
}

std::optional<RayClip> frameClip(std::span<const ClipPlane> planes,
                                 const glm::dmat4& worldFromVolume) {
  if (planes.empty()) return std::nullopt;
  if (planes.size() > kMaxClipPlanes)
    throw UsageError("at most " + std::to_string(kMaxClipPlanes) + " --clip planes");
  return RayClip(planes, worldFromVolume);
}

std::vector<glm::vec4> RayClip::volumePlanes() const {
  std::vector<glm::vec4> out;
  for (const Plane& p : planes_) out.emplace_back(glm::vec3(p.normal), float(p.offset));
  return out;
}

bool RayClip::removes(const glm::vec3& lo, const glm::vec3& hi) const {
  for (const Plane& p : planes_) {
    double most = -1e300;
    for (int c = 0; c < 8; ++c) {
      const glm::dvec3 corner(c & 1 ? hi.x : lo.x, c & 2 ? hi.y : lo.y, c & 4 ? hi.z : lo.z);
      most = std::max(most, glm::dot(p.normal, corner) + p.offset);
    }
    if (most < -1e-3 * p.perVoxel) return true;
  }
  return false;
}

}  // namespace octvol
