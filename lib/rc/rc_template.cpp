#include "lib/rc/rc_template.h"

#include <algorithm>
#include <cmath>
#include <glm/common.hpp>
#include <glm/matrix.hpp>
#include <glm/vector_relational.hpp>
#include <limits>

#include "format/error.h"

namespace octvol {

namespace {

// Float rounding of sample positions is far below this, in volume units.
constexpr double kSlack = 1e-2;

// Interval of t with lo <= a + t d <= hi per axis, for a ray in double precision.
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

// Pixel rectangle of the box [lo, hi] in grid coordinates relative to `origin`.
PixelRect projectBox(const ViewGrid& g, const glm::dvec3& origin, const glm::dvec3& lo,
                     const glm::dvec3& hi) {
  glm::dvec2 mn(std::numeric_limits<double>::infinity()), mx(-mn);
  for (int c = 0; c < 8; ++c) {
    const glm::dvec3 corner((c & 1) ? hi.x : lo.x, (c & 2) ? hi.y : lo.y, (c & 4) ? hi.z : lo.z);
    const glm::dvec3 u = g.gridFromVolume * (corner - origin);
    mn = glm::min(mn, glm::dvec2(u));
    mx = glm::max(mx, glm::dvec2(u));
  }
  PixelRect r;
  r.lo = glm::ivec2(glm::floor(mn)) - 1;
  r.hi = glm::ivec2(glm::ceil(mx)) + 1;
  return r;
}

}  // namespace

RcTemplate::RcTemplate(const ViewGrid& g, int log2Size) : log2_(log2Size) {
  const double s = double(1 << log2Size);
  const glm::dvec3 ex(g.ex), ey(g.ey), ez(g.ez);
  const glm::dvec3 e = 0.5 * (glm::abs(ex) + glm::abs(ey) + glm::abs(ez)) + kSlack;
  // The sample block's box corner sits at the grid origin `base`.
  const glm::dvec3 lo = g.baseD - e, hi = g.baseD + s + e;
  // Shrunk by the same margin: what every offset of the block still contains.
  const glm::dvec3 innerLo = g.baseD + e, innerHi = g.baseD + s - e;
  const bool hasInner = glm::all(glm::lessThan(innerLo, innerHi));
  rect_ = projectBox(g, g.baseD, lo, hi);
  const int w = rect_.hi.x - rect_.lo.x + 1, h = rect_.hi.y - rect_.lo.y + 1;
  entries_.resize(size_t(w) * h);
  for (int tj = rect_.lo.y; tj <= rect_.hi.y; ++tj)
    for (int ti = rect_.lo.x; ti <= rect_.hi.x; ++ti) {
      double t0, t1;
      Entry& entry = entries_[size_t(tj - rect_.lo.y) * w + size_t(ti - rect_.lo.x)];
      const glm::dvec3 origin = g.baseD + double(ti) * ex + double(tj) * ey;
      if (slab(origin, ez, lo, hi, t0, t1)) {
        entry.span.k0 = int32_t(std::floor(t0));
        entry.span.k1 = int32_t(std::ceil(t1));
        entry.certain = hasInner && slab(origin, ez, innerLo, innerHi, t0, t1);
      }
    }
}

glm::ivec3 placeBlock(const ViewGrid& g, const format::BlockRecord& b) {
  const glm::dvec3 corner = glm::dvec3(b.x, b.y, b.z) - 0.5;
  return glm::ivec3(glm::round(g.gridFromVolume * (corner - g.baseD)));
}

PixelRect boxFootprint(const ViewGrid& g, const ClipBox& box) {
  PixelRect r = projectBox(g, g.baseD, glm::dvec3(box.lo), glm::dvec3(box.hi));
  r.lo = glm::max(r.lo, glm::ivec2(0));
  r.hi = glm::min(r.hi, glm::ivec2(int(g.width) - 1, int(g.height) - 1));
  return r;
}

KInterval intersectRay(const ViewGrid& g, int32_t i, int32_t j, const ClipBox& box) {
  KInterval k;
  double t0, t1;
  const glm::dvec3 a = g.baseD + double(i) * glm::dvec3(g.ex) + double(j) * glm::dvec3(g.ey);
  if (slab(a, glm::dvec3(g.ez), glm::dvec3(box.lo) - kSlack, glm::dvec3(box.hi) + kSlack, t0, t1)) {
    k.k0 = int32_t(std::floor(t0));
    k.k1 = int32_t(std::ceil(t1));
  }
  return k;
}

}  // namespace octvol
