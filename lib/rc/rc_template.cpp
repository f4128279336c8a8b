#include "lib/rc/rc_template.h"

#include <algorithm>
#include <cmath>
#include <glm/common.hpp>
#include <glm/matrix.hpp>
#include <glm/vector_relational.hpp>
#include <limits>

#include "format/error.h"

namespace octvol {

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

}  // namespace octvol
