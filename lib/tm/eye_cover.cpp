#include "lib/tm/eye_cover.h"

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <glm/matrix.hpp>

#include "format/error.h"
#include "lib/rc/ray_box.h"

namespace octvol {

namespace {

// Float rounding of sample positions is far below this, in voxels: boxes grow by it.
constexpr double kBoxSlack = 1e-2;

void appendRect(double k, const glm::dvec2& lo, const glm::dvec2& hi, TmPolygons& out) {
  const uint32_t first = uint32_t(out.vertices.size());
  for (const glm::dvec2& c : {glm::dvec2(lo.x, lo.y), glm::dvec2(hi.x, lo.y),
                              glm::dvec2(hi.x, hi.y), glm::dvec2(lo.x, hi.y)})
    out.vertices.push_back({glm::dvec3(c, k), glm::dvec3(0)});
  out.polygons.push_back({int32_t(k), first, 4});
}

}  // namespace

EyeCover::EyeCover(const ViewGrid& grid)
    : grid_(grid), worldFromVolume_(glm::inverse(grid.volumeFromWorld)) {
  OCTVOL_CHECK(grid.perspective);
  // w0 + x wx + y wy is parallel to the view axis where its wx and wy parts vanish
  // (wx, wy and the axis are orthogonal).
  axisPixel_ = glm::dvec2(-glm::dot(grid.w0, grid.wx) / glm::dot(grid.wx, grid.wx),
                          -glm::dot(grid.w0, grid.wy) / glm::dot(grid.wy, grid.wy));
}

void EyeCover::cover(const ClipBox& box, EyeCoverKind kind, TmPolygons& out) const {
  const ViewGrid& g = grid_;
  const PixelRect rect = boxFootprint(g, box);
  if (rect.empty()) return;
  // Pixel edges around the footprint's pixel centres.
  const glm::dvec2 rectLo = glm::dvec2(rect.lo) - 0.5, rectHi = glm::dvec2(rect.hi) + 0.5;
  const double step = double(g.stepWorld);
  const glm::dvec3 lo = glm::dvec3(box.lo) - kBoxSlack, hi = glm::dvec3(box.hi) + kBoxSlack;
  // The depths k the box may hold, from the distances of its points to the eye: the
  // bounding sphere's for kFootprint; for kSlabs also at least the least planar depth
  // of a corner (no point is nearer than its planar depth) and at most the farthest
  // corner (a convex box's farthest point is a corner).
  const glm::dvec3 centre = worldFromVolume_ * (0.5 * (lo + hi) - g.eyeD);
  const double reach = 0.5 * glm::length(worldFromVolume_ * (hi - lo));
  double near = glm::length(centre) - reach, far = glm::length(centre) + reach;
  glm::dvec3 v[8];  // corners projected: (x, y) times depth, and the planar depth
  double zLo = 1e300, zHi = -1e300;
  for (int c = 0; c < 8; ++c) {
    v[c] = g.pixelFromVolume * (boxCorner(lo, hi, c) - g.eyeD);
    zLo = std::min(zLo, v[c].z);
    zHi = std::max(zHi, v[c].z);
  }
  if (kind == EyeCoverKind::kSlabs) {
    double farthest = 0;
    for (int c = 0; c < 8; ++c)
      farthest =
          std::max(farthest, glm::length(worldFromVolume_ * (boxCorner(lo, hi, c) - g.eyeD)));
    near = std::max(near, zLo);
    far = std::min(far, farthest);
  }
  const double k0 = std::max(double(g.kNear), std::floor(near / step - g.firstStep));
  const double k1 = std::min(double(g.kFar), std::ceil(far / step - g.firstStep));
  if (kind == EyeCoverKind::kFootprint || !(zLo > 0)) {
    for (double k = k1; k >= k0; k -= 1.0) appendRect(k, rectLo, rectHi, out);
    return;
  }
  // |w| over the footprint: least at its point nearest the axis pixel, most at its
  // farthest corner; |w|^2 = 1 + (pixel distance from the axis pixel)^2 |wx|^2.
  const double pixel2 = glm::dot(g.wx, g.wx);
  const glm::dvec2 nearest = glm::clamp(axisPixel_, rectLo, rectHi);
  const glm::dvec2 away = glm::max(glm::abs(rectLo - axisPixel_), glm::abs(rectHi - axisPixel_));
  const double wMin = std::sqrt(1 + pixel2 * glm::dot(nearest - axisPixel_, nearest - axisPixel_));
  const double wMax = std::sqrt(1 + pixel2 * glm::dot(away, away));
  for (double k = k1; k >= k0; k -= 1.0) {
    const double t = (g.firstStep + k) * step;
    // The slab, a thousandth of a voxel step wider each way for rounding.
    const double margin = 1e-3 * step + 1e-9 * t;
    const double a = std::max(zLo, t / wMax - margin), b = std::min(zHi, t / wMin + margin);
    if (a > b) continue;
    glm::dvec2 mn(1e300), mx(-1e300);
    auto take = [&](const glm::dvec3& p) {
      const glm::dvec2 q = glm::dvec2(p) / p.z;
      mn = glm::min(mn, q);
      mx = glm::max(mx, q);
    };
    for (int c = 0; c < 8; ++c)
      if (v[c].z >= a && v[c].z <= b) take(v[c]);
    for (const BoxEdge& e : kBoxEdges) {
      const glm::dvec3 &p = v[e.a], &q = v[e.b];
      for (const double z : {a, b})
        if ((p.z - z) * (q.z - z) < 0) take(p + (z - p.z) / (q.z - p.z) * (q - p));
    }
    if (mn.x > mx.x) continue;
    // One pixel more on each side, as boxFootprint has, and within the footprint.
    const glm::dvec2 cLo = glm::max(rectLo, glm::floor(mn) - 1.5);
    const glm::dvec2 cHi = glm::min(rectHi, glm::ceil(mx) + 1.5);
    if (cLo.x >= cHi.x || cLo.y >= cHi.y) continue;
    appendRect(k, cLo, cHi, out);
  }
}

}  // namespace octvol
