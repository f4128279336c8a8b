#include "lib/rc/ray_box.h"

#include <algorithm>
#include <cmath>
#include <glm/common.hpp>
#include <glm/matrix.hpp>
#include <limits>

namespace octvol {

bool slab(const glm::dvec3& a, const glm::dvec3& d, const glm::dvec3& lo, const glm::dvec3& hi,
          double& t0, double& t1) {
  t0 = -std::numeric_limits<double>::infinity();
  t1 = std::numeric_limits<double>::infinity();
  for (int ax = 0; ax < 3; ++ax) {
    if (d[ax] == 0) {
      if (a[ax] < lo[ax] || a[ax] > hi[ax]) return false;
      continue;
    }
    double u = (lo[ax] - a[ax]) / d[ax], v = (hi[ax] - a[ax]) / d[ax];
    if (u > v) std::swap(u, v);
    t0 = std::max(t0, u);
    t1 = std::min(t1, v);
  }
  return t0 <= t1;
}

namespace {

// The pixels from floor(mn) - 1 to ceil(mx) + 1, clamped to +-kFarPixel (fmax/fmin
// also take a NaN, a degenerate grid, to the far bound).
PixelRect widenedRect(const glm::dvec2& mn, const glm::dvec2& mx) {
  auto far = [](double v) {
    return std::fmin(std::fmax(v, -double(kFarPixel)), double(kFarPixel));
  };
  PixelRect r;
  r.lo = glm::ivec2(int(far(std::floor(mn.x))), int(far(std::floor(mn.y)))) - 1;
  r.hi = glm::ivec2(int(far(std::ceil(mx.x))), int(far(std::ceil(mx.y)))) + 1;
  return r;
}

// The pixel rectangle of the box [lo, hi] seen from a perspective grid's eye, one pixel
// wider on every side; the whole far range when a corner is not in front of the eye.
PixelRect projectBoxFromEye(const ViewGrid& g, const glm::dvec3& lo, const glm::dvec3& hi) {
  glm::dvec2 mn(std::numeric_limits<double>::infinity()), mx(-mn);
  for (int c = 0; c < 8; ++c) {
    const glm::dvec3 v = g.pixelFromVolume * (boxCorner(lo, hi, c) - g.eyeD);
    // At or behind the eye's plane (or nearly: a thousandth of the eye's distance)
    // the projection grows without bound: take every pixel.
    if (!(v.z > 1e-3 * g.eyeDistance)) return {glm::ivec2(-kFarPixel), glm::ivec2(kFarPixel)};
    mn = glm::min(mn, glm::dvec2(v) / v.z);
    mx = glm::max(mx, glm::dvec2(v) / v.z);
  }
  return widenedRect(mn, mx);
}

}  // namespace

PixelRect projectBox(const ViewGrid& g, const glm::dvec3& origin, const glm::dvec3& lo,
                     const glm::dvec3& hi) {
  glm::dvec2 mn(std::numeric_limits<double>::infinity()), mx(-mn);
  for (int c = 0; c < 8; ++c) {
    const glm::dvec3 u = g.gridFromVolume * (boxCorner(lo, hi, c) - origin);
    mn = glm::min(mn, glm::dvec2(u));
    mx = glm::max(mx, glm::dvec2(u));
  }
  return widenedRect(mn, mx);
}

PixelRect boxFootprint(const ViewGrid& g, const ClipBox& box) {
  PixelRect r = g.perspective ? projectBoxFromEye(g, glm::dvec3(box.lo), glm::dvec3(box.hi))
                              : projectBox(g, g.baseD, glm::dvec3(box.lo), glm::dvec3(box.hi));
  r.lo = glm::max(r.lo, glm::ivec2(0));
  r.hi = glm::min(r.hi, glm::ivec2(int(g.width) - 1, int(g.height) - 1));
  return r;
}

KInterval intersectRay(const ViewGrid& g, int32_t i, int32_t j, const ClipBox& box) {
  KInterval k;
  double t0, t1;
  const glm::dvec3 lo = glm::dvec3(box.lo) - kSlack, hi = glm::dvec3(box.hi) + kSlack;
  if (g.perspective) {
    const GridRay r = g.ray(i, j);
    if (slab(glm::dvec3(r.origin), glm::dvec3(r.dir), lo, hi, t0, t1) && t1 >= g.kNear &&
        t0 <= g.kFar) {
      k.k0 = int32_t(std::max(std::floor(t0), double(g.kNear)));
      k.k1 = int32_t(std::min(std::ceil(t1), double(g.kFar)));
    }
    return k;
  }
  const glm::dvec3 a = g.baseD + double(i) * glm::dvec3(g.ex) + double(j) * glm::dvec3(g.ey);
  if (slab(a, glm::dvec3(g.ez), lo, hi, t0, t1)) {
    k.k0 = int32_t(std::floor(t0));
    k.k1 = int32_t(std::ceil(t1));
  }
  return k;
}

}  // namespace octvol
