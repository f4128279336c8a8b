#include "lib/rc/rc_template.h"

#include <algorithm>
#include <cmath>
#include <glm/common.hpp>
#include <glm/matrix.hpp>
#include <glm/vector_relational.hpp>
#include <limits>

#include "format/error.h"

namespace octvol {

RcTemplate::RcTemplate(const ViewGrid& g, int log2Size, const PixelRect& window) : log2_(log2Size) {
  const double s = double(1 << log2Size);
  const glm::dvec3 ex(g.ex), ey(g.ey), ez(g.ez);
  // Grown by the pixel offsets only; the depth offset widens each interval below.
  const glm::dvec3 e = 0.5 * (glm::abs(ex) + glm::abs(ey)) + kSlack;
  // The sample block's box corner sits at the grid origin `base`.
  const glm::dvec3 lo = g.baseD - e, hi = g.baseD + s + e;
  // Shrunk by the same margin: what the ray meets at every offset of the block.
  const glm::dvec3 innerLo = g.baseD + e, innerHi = g.baseD + s - e;
  const bool hasInner = glm::all(glm::lessThan(innerLo, innerHi));
  const PixelRect full = fullRect(g, log2Size);
  rect_.lo = glm::max(full.lo, window.lo);
  rect_.hi = glm::min(full.hi, window.hi);
  if (rect_.empty()) {
    rect_ = PixelRect{};
    return;
  }
  const int w = rect_.hi.x - rect_.lo.x + 1, h = rect_.hi.y - rect_.lo.y + 1;
  entries_.resize(size_t(w) * size_t(h));
  for (int tj = rect_.lo.y; tj <= rect_.hi.y; ++tj)
    for (int ti = rect_.lo.x; ti <= rect_.hi.x; ++ti) {
      double t0, t1;
      Entry& entry = entries_[size_t(tj - rect_.lo.y) * size_t(w) + size_t(ti - rect_.lo.x)];
      const glm::dvec3 origin = g.baseD + double(ti) * ex + double(tj) * ey;
      if (slab(origin, ez, lo, hi, t0, t1)) {
        // A block's samples sit up to half a step along the ray from the grid's.
        entry.span.k0 = int32_t(std::floor(t0 - 0.5));
        entry.span.k1 = int32_t(std::ceil(t1 + 0.5));
        entry.certain = hasInner && slab(origin, ez, innerLo, innerHi, t0, t1);
      }
    }
}

PixelRect RcTemplate::fullRect(const ViewGrid& g, int log2Size) {
  const double s = double(1 << log2Size);
  const glm::dvec3 e = 0.5 * (glm::abs(glm::dvec3(g.ex)) + glm::abs(glm::dvec3(g.ey))) + kSlack;
  return projectBox(g, g.baseD, g.baseD - e, g.baseD + s + e);
}

uint64_t RcTemplate::entries(const PixelRect& r) {
  if (r.empty()) return 0;
  return uint64_t(int64_t(r.hi.x) - r.lo.x + 1) * uint64_t(int64_t(r.hi.y) - r.lo.y + 1);
}

std::optional<glm::ivec3> placeBlock(const ViewGrid& g, const format::BlockRecord& b) {
  const glm::dvec3 corner = glm::dvec3(b.x, b.y, b.z) - 0.5;
  const glm::dvec3 u = glm::round(g.gridFromVolume * (corner - g.baseD));
  for (int a = 0; a < 3; ++a)
    if (!(std::abs(u[a]) <= double(kFarPixel))) return std::nullopt;
  return glm::ivec3(u);
}

}  // namespace octvol
