// Pasted Z-plane templates give the polygons plane/box intersection gives: on random
// blocks and views, at and around every subtemplate switch point, on axis-aligned
// views and views a hair off an axis, at zoom x8 and x1/8, anisotropic and at half
// steps. Polygons are compared as vertex sets (within 1e-4 voxel) plane by plane.
#include "lib/tm/zplane_template.h"

#include <gtest/gtest.h>

#include <cmath>
#include <glm/geometric.hpp>
#include <glm/matrix.hpp>
#include <random>
#include <sstream>

namespace octvol {
namespace {

struct View {
  glm::dvec3 direction;
  double zoom = 1, step = 1;
  glm::dvec3 spacing{1};
};

std::vector<View> views() {
  std::vector<View> v;
  auto add = [&](double x, double y, double z, double zoom = 1, double step = 1,
                 glm::dvec3 spacing = glm::dvec3(1)) {
    v.push_back({{x, y, z}, zoom, step, spacing});
  };
  add(1, 0, 0), add(0, -1, 0), add(0, 0, 1), add(-1, 0, 0);  // zero components
  add(1, 1, 0), add(1, -1, 1), add(0, 1, 1);                 // diagonals: corners tie in z
  add(1, 1e-7, 0), add(1e-6, -1, 1e-6), add(1, 0, -1e-5);    // a hair off an axis
  add(0.3, 0.5, 0.8, 8.0), add(-0.6, 0.2, 0.4, 0.125);       // zoom x8 and x1/8
  add(0.2, -0.7, 0.5, 1, 0.5), add(0.9, 0.3, -0.2, 1.3, 1, {0.8, 1.0, 2.5});
  std::mt19937_64 rng(7);
  std::normal_distribution<double> n(0, 1);
  for (int i = 0; i < 10; ++i) add(n(rng), n(rng), n(rng), 0.6 + 0.4 * i, i % 3 ? 1.0 : 0.7);
  return v;
}

ViewGrid gridFor(const View& v) {
  CameraSpec c;
  c.width = c.height = 200;
  c.direction = v.direction;
  c.up = std::abs(glm::normalize(v.direction).z) > 0.9 ? glm::dvec3(0, 1, 0) : glm::dvec3(0, 0, 1);
  c.zoom = v.zoom;
  c.step = v.step;
  return makeViewGrid(c, {96, 80, 112}, v.spacing);
}

// Distinct vertices of one polygon (duplicates arise where a corner lies on the plane).
std::vector<TmVertex> distinct(const TmPolygons& p, const TmPolygon& poly) {
  std::vector<TmVertex> out;
  for (uint32_t i = 0; i < poly.count; ++i) {
    const TmVertex& v = p.vertices[poly.first + i];
    bool seen = false;
    for (const TmVertex& w : out) seen = seen || glm::length(w.grid - v.grid) < 1e-9;
    if (!seen) out.push_back(v);
  }
  return out;
}

// Largest distance (volume units) from a vertex of `a` to the nearest of `b`, both ways,
// with local positions compared the same way.
double setDistance(const ViewGrid& g, const std::vector<TmVertex>& a,
                   const std::vector<TmVertex>& b) {
  const glm::dmat3 volumeFromGrid = glm::inverse(g.gridFromVolume);
  double worst = 0;
  for (int pass = 0; pass < 2; ++pass) {
    const auto& x = pass ? b : a;
    const auto& y = pass ? a : b;
    for (const TmVertex& v : x) {
      double best = 1e300;
      for (const TmVertex& w : y)
        best = std::min(best, std::max(glm::length(volumeFromGrid * (v.grid - w.grid)),
                                       glm::length(v.local - w.local)));
      worst = std::max(worst, best);
    }
  }
  return worst;
}

// Compares pasted against intersected polygons of a block at `bottom`; returns a
// description of the first difference, or "".
std::string compare(const ViewGrid& g, const TmTemplate& t, const glm::dvec3& bottom) {
  TmPolygons pasted, cut;
  t.paste(bottom, pasted);
  intersectPlanes(t.shape(), bottom, cut);
  std::ostringstream why;
  // A polygon with fewer than 3 distinct vertices has no area: either side may drop it.
  auto real = [](const TmPolygons& p) {
    std::vector<TmPolygon> out;
    for (const TmPolygon& poly : p.polygons)
      if (distinct(p, poly).size() >= 3) out.push_back(poly);
    return out;
  };
  const auto a = real(pasted), b = real(cut);
  // A plane that grazes a face (every vertex within 1e-4 voxel of it) exists for one
  // method and not the other when rounding puts the face on either side of it; the
  // sliver between them is thinner than the tolerance.
  auto grazes = [&](const TmPolygons& p, const TmPolygon& poly) {
    for (int ax = 0; ax < 3; ++ax)
      for (double side : {0.0, t.shape().edge()}) {
        bool flat = true;
        for (const TmVertex& v : distinct(p, poly))
          flat = flat && std::abs(v.local[ax] - side) <= 1e-4;
        if (flat) return true;
      }
    return false;
  };
  size_t i = 0, j = 0;
  while (i < a.size() || j < b.size()) {
    if (j == b.size() || (i < a.size() && a[i].plane > b[j].plane)) {
      if (!grazes(pasted, a[i])) {
        why << "plane " << a[i].plane << " only pasted";
        return why.str();
      }
      ++i;
    } else if (i == a.size() || b[j].plane > a[i].plane) {
      if (!grazes(cut, b[j])) {
        why << "plane " << b[j].plane << " only intersected";
        return why.str();
      }
      ++j;
    } else {
      const double d = setDistance(g, distinct(pasted, a[i]), distinct(cut, b[j]));
      if (!(d <= 1e-4)) {
        why << "plane " << a[i].plane << ": vertices differ by " << d << " voxel";
        return why.str();
      }
      ++i, ++j;
    }
  }
  return "";
}

TEST(ZPlaneTemplate, PasteEqualsIntersectionOnRandomBlocks) {
  std::mt19937_64 rng(11);
  int compared = 0;
  for (const View& v : views()) {
    const ViewGrid g = gridFor(v);
    for (int log2 = 2; log2 <= 5; ++log2) {
      const TmBlockShape shape(g, log2, tmMargin(g));
      const TmTemplate t(shape);
      const uint32_t s = 1u << log2;
      std::uniform_int_distribution<uint32_t> at(0, 128 / s - 1);
      for (int n = 0; n < 25; ++n) {
        const format::BlockRecord b{at(rng) * s, at(rng) * s, at(rng) * s, uint8_t(log2), {}};
        const std::string why = compare(g, t, shape.place(b));
        ASSERT_EQ(why, "") << "direction " << v.direction.x << "," << v.direction.y << ","
                           << v.direction.z << " size " << s << " block " << b.x << "," << b.y
                           << "," << b.z;
        ++compared;
      }
    }
  }
  EXPECT_EQ(compared, int(views().size()) * 4 * 25);
}

// Offsets q at, just below and just above every subinterval end, where the set of
// edges a plane cuts changes.
TEST(ZPlaneTemplate, PasteEqualsIntersectionAtSwitchPoints) {
  int switches = 0;
  for (const View& v : views()) {
    const ViewGrid g = gridFor(v);
    for (int log2 = 2; log2 <= 5; ++log2) {
      const TmTemplate t(TmBlockShape(g, log2, tmMargin(g)));
      for (const auto& sub : t.subtemplates()) {
        ++switches;
        for (double q : {sub.qLo, std::nextafter(sub.qLo, 1.0), sub.qLo + 1e-9, sub.qHi - 1e-9,
                         std::nextafter(sub.qHi, 0.0), 0.5 * (sub.qLo + sub.qHi)}) {
          if (!(q >= 0 && q < 1)) continue;
          const glm::dvec3 bottom(17.25, -3.5, 40.0 + q);
          EXPECT_EQ(compare(g, t, bottom), "")
              << "direction " << v.direction.x << "," << v.direction.y << "," << v.direction.z
              << " size " << (1 << log2) << " q " << q << " in [" << sub.qLo << ", " << sub.qHi
              << ")";
        }
      }
    }
  }
  EXPECT_GT(switches, int(views().size()) * 4) << "oblique views should have several subtemplates";
}

// Every pasted vertex lies on the grown box's surface, on an integer plane, and the
// planes are exactly those strictly above the bottom corner and not above the top.
TEST(ZPlaneTemplate, VerticesLieOnTheBoxAndPlanesCoverIt) {
  for (const View& v : views()) {
    const ViewGrid g = gridFor(v);
    const TmBlockShape shape(g, 3, tmMargin(g));
    const TmTemplate t(shape);
    for (double q : {0.0, 0.13, 0.5, 0.77, 0.999}) {
      const glm::dvec3 bottom(3.0, 4.0, -7.0 + q);
      TmPolygons p;
      t.paste(bottom, p);
      const int32_t expectTop = int32_t(std::floor(bottom.z + shape.height()));
      const int32_t expectBottom = int32_t(std::floor(bottom.z)) + 1;
      ASSERT_FALSE(p.polygons.empty());
      EXPECT_LE(p.polygons.front().plane, expectTop);
      EXPECT_GE(p.polygons.back().plane, expectBottom);
      for (size_t i = 1; i < p.polygons.size(); ++i)
        EXPECT_EQ(p.polygons[i].plane, p.polygons[i - 1].plane - 1)
            << "back to front, one step apart";
      for (const TmVertex& w : p.vertices) {
        EXPECT_EQ(w.grid.z, std::round(w.grid.z));
        double onFace = 1e300;
        for (int ax = 0; ax < 3; ++ax) {
          EXPECT_GE(w.local[ax], -1e-9);
          EXPECT_LE(w.local[ax], shape.edge() + 1e-9);
          onFace = std::min({onFace, std::abs(w.local[ax]), std::abs(w.local[ax] - shape.edge())});
        }
        EXPECT_LT(onFace, 1e-9);
      }
    }
  }
}

TEST(ZPlaneTemplate, AxisAlignedViewsHaveOneSubtemplateOfSquares) {
  const ViewGrid g = gridFor({{0, -1, 0}});
  const TmBlockShape shape(g, 4, 0.0);
  const TmTemplate t(shape);
  ASSERT_EQ(t.subtemplates().size(), 1u);
  TmPolygons p;
  t.paste(glm::dvec3(0.0, 0.0, 0.25), p);
  EXPECT_EQ(p.polygons.size(), 16u);
  for (const TmPolygon& poly : p.polygons) EXPECT_EQ(distinct(p, poly).size(), 4u);
}

TEST(ZPlaneTemplate, ObliqueViewsSwitchSubtemplates) {
  const ViewGrid g = gridFor({{0.3, -0.8, 0.5}});
  const TmTemplate t(TmBlockShape(g, 3, tmMargin(g)));
  // Eight corners at distinct heights give eight subintervals.
  EXPECT_EQ(t.subtemplates().size(), 8u);
  double covered = 0;
  for (const auto& sub : t.subtemplates()) covered += sub.qHi - sub.qLo;
  EXPECT_DOUBLE_EQ(covered, 1.0);
}

}  // namespace
}  // namespace octvol
