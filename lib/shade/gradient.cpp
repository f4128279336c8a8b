// Central differences and the Zucker-Hummel 3D edge operator (see gradient.h).
#include "lib/shade/gradient.h"

#include <algorithm>
#include <cmath>
#include <vector>

#include "format/error.h"

namespace octvol {

namespace {

// Weight of the pair at cross-section offset (du, dv): dx/|d| with dx = 1.
const float kInvSqrt2 = static_cast<float>(1.0 / std::sqrt(2.0));
const float kInvSqrt3 = static_cast<float>(1.0 / std::sqrt(3.0));
// Makes a ramp of slope a give exactly a: 9 pairs each differing by 2a.
const float kZhNorm =
    static_cast<float>(1.0 / (2.0 * (1.0 + 4.0 / std::sqrt(2.0) + 4.0 / std::sqrt(3.0))));

float pairWeight(int du, int dv) {
  const int offAxis = (du != 0) + (dv != 0);
  return offAxis == 0 ? 1.0f : offAxis == 1 ? kInvSqrt2 : kInvSqrt3;
}

// Both operators work on the 3x3x3 neighbourhood n[k][j][i] at offset (i-1, j-1, k-1),
// however it was fetched, so the clamped and the unclamped entry points agree bit
// for bit.
glm::vec3 centralDifference(const float (&n)[3][3][3]) {
  return 0.5f *
         glm::vec3(n[1][1][2] - n[1][1][0], n[1][2][1] - n[1][0][1], n[2][1][1] - n[0][1][1]);
}

glm::vec3 zuckerHummel(const float (&n)[3][3][3]) {
  glm::vec3 sum(0.0f);
  for (int a = 0; a < 3; ++a) {
    for (int b = 0; b < 3; ++b) {
      // (a, b) runs over the cross-section perpendicular to each axis in turn.
      const float w = pairWeight(a - 1, b - 1);
      sum.x += w * (n[b][a][2] - n[b][a][0]);  // a along y, b along z
      sum.y += w * (n[b][2][a] - n[b][0][a]);  // a along x, b along z
      sum.z += w * (n[2][b][a] - n[0][b][a]);  // a along x, b along y
    }
  }
  return sum * kZhNorm;
}

glm::vec3 apply(const float (&n)[3][3][3], GradientOperator op) {
  const glm::vec3 g =
      op == GradientOperator::kCentralDifference ? centralDifference(n) : zuckerHummel(n);
  // A neighbour holding NaN or Inf (float volumes) gives no direction: the zero
  // gradient makes shading take its flat term, where NaN would reach every pixel
  // shaded from it (and crash the shininess table lookup).
  return std::isfinite(g.x) && std::isfinite(g.y) && std::isfinite(g.z) ? g : glm::vec3(0.0f);
}

}  // namespace

glm::vec3 gradientAt(const FloatGridView& grid, int x, int y, int z, GradientOperator op) {
  OCTVOL_DCHECK(grid.data != nullptr && grid.dims.x > 0 && grid.dims.y > 0 && grid.dims.z > 0);
  float n[3][3][3];
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < 3; ++j)
      for (int i = 0; i < 3; ++i) n[k][j][i] = grid.at(x + i - 1, y + j - 1, z + k - 1);
  return apply(n, op);
}

glm::vec3 gradientAtInterior(const float* centre, ptrdiff_t strideY, ptrdiff_t strideZ,
                             GradientOperator op) {
  float n[3][3][3];
  for (int k = 0; k < 3; ++k)
    for (int j = 0; j < 3; ++j) {
      const float* row = centre + (k - 1) * strideZ + (j - 1) * strideY;
      for (int i = 0; i < 3; ++i) n[k][j][i] = row[i - 1];
    }
  return apply(n, op);
}

void gradientsOfBox(const float* f, const glm::ivec3& n, GradientOperator op, float* gx, float* gy,
                    float* gz) {
  const ptrdiff_t size = ptrdiff_t(n.x) * n.y * n.z;
  const ptrdiff_t stride[3] = {1, n.x, ptrdiff_t(n.x) * n.y};
  thread_local std::vector<float> d, t, u;
  d.resize(size_t(size));
  t.resize(size_t(size));
  u.resize(size_t(size));
  // The passes leave a few elements at each end unwritten (they would read past the
  // box); they only feed outputs on the box's faces, which mean nothing, but must
  // not be indeterminate.
  const ptrdiff_t edge = std::min<ptrdiff_t>(size, 2 * (1 + n.x + ptrdiff_t(n.x) * n.y));
  std::fill(d.begin(), d.begin() + edge, 0.0f);
  std::fill(t.begin(), t.begin() + edge, 0.0f);
  std::fill(u.begin(), u.begin() + edge, 0.0f);
  std::fill(d.end() - edge, d.end(), 0.0f);
  std::fill(t.end() - edge, t.end(), 0.0f);
  std::fill(u.end() - edge, u.end(), 0.0f);
  float* out[3] = {gx, gy, gz};
  for (int a = 0; a < 3; ++a) {
    const ptrdiff_t sa = stride[a], sb = stride[(a + 1) % 3], sc = stride[(a + 2) % 3];
    float* g = out[a];
    // d: the pair difference along a.
    for (ptrdiff_t i = sa; i < size - sa; ++i) d[size_t(i)] = f[i + sa] - f[i - sa];
    if (op == GradientOperator::kCentralDifference) {
      for (ptrdiff_t i = 0; i < size; ++i) g[i] = 0.5f * d[size_t(i)];
    } else {
      // t: the two edge pairs along b; u: along c; then the four corners as t
      // shifted along c.
      for (ptrdiff_t i = sb; i < size - sb; ++i)
        t[size_t(i)] = d[size_t(i - sb)] + d[size_t(i + sb)];
      for (ptrdiff_t i = sc; i < size - sc; ++i)
        u[size_t(i)] = d[size_t(i - sc)] + d[size_t(i + sc)];
      const ptrdiff_t lo = sb + sc, hi = size - sb - sc;
      std::fill(g, g + std::min(lo, size), 0.0f);
      std::fill(g + std::max(hi, lo), g + size, 0.0f);
      for (ptrdiff_t i = lo; i < hi; ++i) {
        const float corners = t[size_t(i - sc)] + t[size_t(i + sc)];
        g[i] = (d[size_t(i)] + kInvSqrt2 * (t[size_t(i)] + u[size_t(i)]) + kInvSqrt3 * corners) *
               kZhNorm;
      }
    }
  }
  // A neighbour holding NaN or Inf gives no direction (as apply()).
  for (ptrdiff_t i = 0; i < size; ++i)
    if (!(std::isfinite(gx[i]) && std::isfinite(gy[i]) && std::isfinite(gz[i])))
      gx[i] = gy[i] = gz[i] = 0.0f;
}

}  // namespace octvol
