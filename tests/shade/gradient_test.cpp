#include "lib/shade/gradient.h"

#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <glm/geometric.hpp>
#include <numbers>
#include <vector>

namespace octvol {
namespace {

constexpr GradientOperator kOperators[] = {GradientOperator::kCentralDifference,
                                           GradientOperator::kZuckerHummel};

// An x-fastest grid filled from f(x, y, z), kept alive with its view.
struct Grid {
  std::vector<float> values;
  FloatGridView view;
  Grid(glm::ivec3 dims, const std::function<float(int, int, int)>& f) {
    values.resize(static_cast<size_t>(dims.x) * dims.y * dims.z);
    size_t i = 0;
    for (int z = 0; z < dims.z; ++z)
      for (int y = 0; y < dims.y; ++y)
        for (int x = 0; x < dims.x; ++x) values[i++] = f(x, y, z);
    view = FloatGridView{values.data(), dims};
  }
};

void expectVecNear(const glm::vec3& got, const glm::vec3& want, float tolerance) {
  EXPECT_NEAR(got.x, want.x, tolerance);
  EXPECT_NEAR(got.y, want.y, tolerance);
  EXPECT_NEAR(got.z, want.z, tolerance);
}

TEST(GradientTest, AtClampsEachIndex) {
  Grid grid({3, 4, 5}, [](int x, int y, int z) { return float(x + 10 * y + 100 * z); });
  EXPECT_EQ(grid.view.at(1, 2, 3), 321.0f);
  EXPECT_EQ(grid.view.at(-1, 2, 3), 320.0f);
  EXPECT_EQ(grid.view.at(7, 2, 3), 322.0f);
  EXPECT_EQ(grid.view.at(1, -5, 3), 301.0f);
  EXPECT_EQ(grid.view.at(1, 4, 3), 331.0f);
  EXPECT_EQ(grid.view.at(1, 2, -1), 21.0f);
  EXPECT_EQ(grid.view.at(1, 2, 99), 421.0f);
  EXPECT_EQ(grid.view.at(-1, -1, -1), 0.0f);
  EXPECT_EQ(grid.view.at(9, 9, 9), 432.0f);
}

TEST(GradientTest, LinearRampsAreExactInside) {
  const glm::vec3 slopes[] = {{2.5f, 0, 0}, {0, -1.5f, 0}, {0, 0, 3.0f}, {0.5f, -2.0f, 1.25f}};
  for (const glm::vec3& s : slopes) {
    Grid grid({7, 6, 5},
              [&](int x, int y, int z) { return glm::dot(s, glm::vec3(x, y, z)) + 4.0f; });
    for (GradientOperator op : kOperators) {
      for (int z = 1; z < 4; ++z)
        for (int y = 1; y < 5; ++y)
          for (int x = 1; x < 6; ++x) {
            SCOPED_TRACE(testing::Message() << "op " << int(op) << " at " << x << "," << y << ","
                                            << z << " slope " << s.x << "," << s.y << "," << s.z);
            expectVecNear(gradientAt(grid.view, x, y, z, op), s, 1e-5f);
          }
    }
  }
}

TEST(GradientTest, ZuckerHummelWeightsByDistance) {
  // A single bright voxel at (1,1,1) off the centre (2,2,2)'s face neighbours: the
  // corner neighbour (1,1,1) contributes -1/sqrt(3) / norm to every component.
  Grid grid({5, 5, 5},
            [](int x, int y, int z) { return x == 1 && y == 1 && z == 1 ? 1.0f : 0.0f; });
  const float norm = 2.0f * (1.0f + 4.0f / std::sqrt(2.0f) + 4.0f / std::sqrt(3.0f));
  const float corner = -1.0f / std::sqrt(3.0f) / norm;
  expectVecNear(gradientAt(grid.view, 2, 2, 2, GradientOperator::kZuckerHummel), glm::vec3(corner),
                1e-7f);
  // An edge neighbour (1,1,2) of (2,2,2): weight 1/sqrt(2) in x and y, none in z.
  Grid edge({5, 5, 5},
            [](int x, int y, int z) { return x == 1 && y == 1 && z == 2 ? 1.0f : 0.0f; });
  const float e = -1.0f / std::sqrt(2.0f) / norm;
  expectVecNear(gradientAt(edge.view, 2, 2, 2, GradientOperator::kZuckerHummel),
                glm::vec3(e, e, 0.0f), 1e-7f);
  // Central differences see neither.
  expectVecNear(gradientAt(grid.view, 2, 2, 2, GradientOperator::kCentralDifference),
                glm::vec3(0.0f), 0.0f);
}

// Clamp-to-edge makes the edge difference one-sided but still halved: a ramp of
// slope a shows a/2 at x = 0 and x = nx-1, for both operators (documented in gradient.h).
TEST(GradientTest, EdgesGiveHalfTheSlopeAlongTheClampedAxis) {
  const float a = 3.0f;
  Grid grid({6, 4, 4}, [&](int x, int, int) { return a * float(x); });
  for (GradientOperator op : kOperators) {
    SCOPED_TRACE(int(op));
    expectVecNear(gradientAt(grid.view, 0, 1, 1, op), {a / 2, 0, 0}, 1e-5f);
    expectVecNear(gradientAt(grid.view, 5, 1, 1, op), {a / 2, 0, 0}, 1e-5f);
    // Clamping across the ramp (y, z edges and corners) leaves it exact.
    expectVecNear(gradientAt(grid.view, 2, 0, 3, op), {a, 0, 0}, 1e-5f);
    // Outside the grid every neighbour clamps to the same column: no gradient along x.
    expectVecNear(gradientAt(grid.view, -3, 1, 1, op), {0, 0, 0}, 1e-5f);
  }
  // A grid one voxel thick has no gradient across it.
  Grid flat({4, 4, 1}, [](int x, int y, int) { return float(x + y); });
  EXPECT_EQ(gradientAt(flat.view, 1, 1, 0, GradientOperator::kZuckerHummel).z, 0.0f);
}

TEST(GradientTest, SphereDistanceFieldPointsRadially) {
  const glm::vec3 centre(15.3f, 16.1f, 15.7f);
  const int n = 32;
  Grid grid({n, n, n}, [&](int x, int y, int z) {
    return glm::length(glm::vec3(float(x), float(y), float(z)) - centre);
  });
  for (GradientOperator op : kOperators) {
    double worstDegrees = 0;
    for (int z = 2; z < n - 2; ++z)
      for (int y = 2; y < n - 2; ++y)
        for (int x = 2; x < n - 2; ++x) {
          const glm::vec3 radial = glm::vec3(float(x), float(y), float(z)) - centre;
          if (glm::length(radial) < 4.0f) continue;  // curvature too high near the centre
          const glm::vec3 g = gradientAt(grid.view, x, y, z, op);
          const float cosine = glm::dot(glm::normalize(g), glm::normalize(radial));
          worstDegrees = std::max(
              worstDegrees, std::acos(std::min(1.0, double(cosine))) * 180.0 / std::numbers::pi);
          // |grad| of a distance field is 1; the stencil's curvature error shrinks it a little.
          EXPECT_NEAR(glm::length(g), 1.0f, 0.05f);
        }
    EXPECT_LT(worstDegrees, 1.0) << "op " << int(op);
  }
}

}  // namespace
}  // namespace octvol
