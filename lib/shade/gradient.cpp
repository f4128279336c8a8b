// Central differences and the Zucker-Hummel 3D edge operator (see gradient.h).
#include "lib/shade/gradient.h"

#include <cmath>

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

glm::vec3 centralDifference(const FloatGridView& g, int x, int y, int z) {
  return 0.5f * glm::vec3(g.at(x + 1, y, z) - g.at(x - 1, y, z),
                          g.at(x, y + 1, z) - g.at(x, y - 1, z),
                          g.at(x, y, z + 1) - g.at(x, y, z - 1));
}

glm::vec3 zuckerHummel(const FloatGridView& g, int x, int y, int z) {
  // Fetch the 3x3x3 neighbourhood once; n[k][j][i] is offset (i-1, j-1, k-1).
  float n[3][3][3];
  for (int k = 0; k < 3; ++k) {
    for (int j = 0; j < 3; ++j) {
      for (int i = 0; i < 3; ++i) n[k][j][i] = g.at(x + i - 1, y + j - 1, z + k - 1);
    }
  }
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

}  // namespace

glm::vec3 gradientAt(const FloatGridView& grid, int x, int y, int z, GradientOperator op) {
  OCTVOL_DCHECK(grid.data != nullptr && grid.dims.x > 0 && grid.dims.y > 0 && grid.dims.z > 0);
  switch (op) {
    case GradientOperator::kCentralDifference:
      return centralDifference(grid, x, y, z);
    case GradientOperator::kZuckerHummel:
      return zuckerHummel(grid, x, y, z);
  }
  return glm::vec3(0.0f);
}

}  // namespace octvol
