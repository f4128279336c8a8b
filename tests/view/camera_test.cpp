// makeViewGrid (lib/view/camera.h) against what its header promises, on random
// views of random, often anisotropic volumes: the grid's basis is orthogonal in world
// units, a pixel and a step long; zoom 1 fits the volume's bounding sphere in the
// smaller image side; pan moves the grid by whole pixels; angles, direction, up and
// roll give one grid wherever they describe one view; kNear..kFar holds every sample
// inside the volume; and a grid supersampled N times (as octrender --supersample
// makes it) has N x N sub-pixels that average to the base grid's pixel centres.
#include "lib/view/camera.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <glm/geometric.hpp>
#include <glm/matrix.hpp>
#include <glm/trigonometric.hpp>
#include <glm/vector_relational.hpp>
#include <limits>
#include <random>
#include <sstream>
#include <string>

#include "format/error.h"
#include "tests/scenes.h"

namespace octvol {
namespace {

struct Case {
  CameraSpec camera;
  glm::u32vec3 dims{0};
  glm::dvec3 spacing{1};
  ViewGrid grid() const { return makeViewGrid(camera, dims, spacing); }
};

std::string describe(const Case& c) {
  std::ostringstream s;
  s << test::describe(c.camera) << " up (" << c.camera.up.x << "," << c.camera.up.y << ","
    << c.camera.up.z << ") roll " << c.camera.rollDeg << ", dims " << c.dims.x << "x" << c.dims.y
    << "x" << c.dims.z << " spacing (" << c.spacing.x << "," << c.spacing.y << "," << c.spacing.z
    << ")";
  return s.str();
}

class Random {
 public:
  explicit Random(uint64_t seed) : rng_(seed) {}
  double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng_); }
  int pick(int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng_); }  // 0..n-1
  glm::dvec3 direction() {
    std::normal_distribution<double> n(0, 1);
    const glm::dvec3 d(n(rng_), n(rng_), n(rng_));
    return glm::length(d) < 1e-3 ? glm::dvec3(1, 0, 0) : d;
  }

 private:
  std::mt19937_64 rng_;
};

// A random view of a random volume (4..200 voxels a side, spacing 0.3..3 per axis
// half of the time), images of 1..64 pixels a side.
Case randomCase(Random& r) {
  Case c;
  for (int a = 0; a < 3; ++a) c.dims[a] = uint32_t(4 + r.pick(197));
  if (r.pick(2))
    for (int a = 0; a < 3; ++a) c.spacing[a] = std::exp(r.uniform(std::log(0.3), std::log(3.0)));
  CameraSpec& cam = c.camera;
  cam.width = uint32_t(1 + r.pick(64));
  cam.height = uint32_t(1 + r.pick(64));
  const glm::dvec3 d = r.direction();
  cam.direction = d;
  do {
    cam.up = r.pick(2) ? glm::dvec3(0, 0, 1) : r.direction();
  } while (glm::length(glm::cross(glm::normalize(d), glm::normalize(cam.up))) < 0.05);
  cam.rollDeg = r.pick(2) ? r.uniform(-180, 180) : 0;
  cam.zoom = std::exp(r.uniform(std::log(0.25), std::log(4.0)));
  cam.pan = {r.uniform(-1, 1) * cam.width, r.uniform(-1, 1) * cam.height};
  cam.step = std::exp(r.uniform(std::log(0.3), std::log(3.0)));
  return c;
}

// World vectors (x right, y front, z up) of the grid's volume vectors.
glm::dvec3 world(const glm::vec3& v, const glm::dvec3& spacing) { return glm::dvec3(v) * spacing; }

double diameter(const Case& c) { return glm::length(glm::dvec3(c.dims) * c.spacing); }

double minSpacing(const Case& c) { return std::min({c.spacing.x, c.spacing.y, c.spacing.z}); }

// Pixel and depth coordinates, relative to pixel (0, 0) at k = 0, of a volume point.
glm::dvec3 gridCoords(const ViewGrid& g, const glm::dvec3& volume) {
  return g.gridFromVolume * (volume - g.baseD);
}

// The size of a view in world units: the volume's diameter plus the image at its
// pan. The grid's float vectors round by ~6e-8 of their length, so points it puts
// in one place agree to a small fraction of this.
double extent(const Case& c) {
  const double pixel = diameter(c) / std::min(c.camera.width, c.camera.height) / c.camera.zoom;
  return diameter(c) + pixel * (c.camera.width + c.camera.height + std::abs(c.camera.pan.x) +
                                std::abs(c.camera.pan.y));
}

// Volume point `p` lies at pixel coordinates `at` of `g`, `k` steps from the view
// plane k = 0: within 1e-4 pixel across the view, and within float rounding of the
// view's extent in depth (where a step may be far shorter than a pixel).
void expectAtPixel(const Case& c, const ViewGrid& g, const glm::dvec3& p, const glm::dvec2& at,
                   const std::string& what, double k = 0) {
  const glm::dvec3 u = gridCoords(g, p);
  EXPECT_NEAR(u.x, at.x, 1e-4) << what;
  EXPECT_NEAR(u.y, at.y, 1e-4) << what;
  const glm::dvec3 q =
      g.baseD + at.x * glm::dvec3(g.ex) + at.y * glm::dvec3(g.ey) + k * glm::dvec3(g.ez);
  EXPECT_LE(glm::length((p - q) * c.spacing), 1e-6 * extent(c))
      << what << ": " << u.z << " steps off the view plane";
}

// Where the volume centre lies in steps from k = 0: a third of a step (of a voxel,
// for longer steps) before it (CameraSpec::depthPhase).
double centreDepth(const Case& c) {
  return -c.camera.depthPhase * std::min(1.0, 1.0 / c.camera.step);
}

// Within `tol`, scaled by the larger magnitude when above 1.
void expectNear(const glm::dvec3& a, const glm::dvec3& b, double tol, const std::string& what) {
  const double scale = std::max({1.0, glm::length(a), glm::length(b)});
  EXPECT_LE(glm::length(a - b), tol * scale) << what << ": (" << a.x << "," << a.y << "," << a.z
                                             << ") vs (" << b.x << "," << b.y << "," << b.z << ")";
}

// Two grids of one view: the same vectors (to float rounding) and k range.
void expectSameGrid(const ViewGrid& a, const ViewGrid& b, const std::string& what) {
  SCOPED_TRACE(what);
  EXPECT_EQ(a.width, b.width);
  EXPECT_EQ(a.height, b.height);
  expectNear(glm::dvec3(a.ex), glm::dvec3(b.ex), 1e-5, "ex");
  expectNear(glm::dvec3(a.ey), glm::dvec3(b.ey), 1e-5, "ey");
  expectNear(glm::dvec3(a.ez), glm::dvec3(b.ez), 1e-5, "ez");
  expectNear(a.baseD, b.baseD, 1e-5, "base");
  EXPECT_EQ(a.kNear, b.kNear);
  EXPECT_EQ(a.kFar, b.kFar);
}

// ---- the basis ---------------------------------------------------------------

// In world units (volume vectors times the spacing) ex, ey and ez are orthogonal,
// ex and ey one pixel (the bounding sphere's diameter over the smaller side, over
// the zoom) and ez one step (in units of the smallest spacing) along the viewing
// direction; (i, j, k) is right-handed, j running down the image; with no roll, up
// points up the image. The volume centre lies at the image centre moved by the pan,
// at k = 0. gridFromVolume inverts [ex ey ez], and a gradient per voxel maps to view
// space (x right, y up, z forward) per world unit.
TEST(Camera, GridBasisIsOrthogonalInWorldUnits) {
  Random r(1);
  for (int n = 0; n < 400; ++n) {
    const Case c = randomCase(r);
    SCOPED_TRACE(describe(c));
    const ViewGrid g = c.grid();
    const glm::dvec3 ex = world(g.ex, c.spacing), ey = world(g.ey, c.spacing),
                     ez = world(g.ez, c.spacing);
    const double pixel = diameter(c) / std::min(c.camera.width, c.camera.height) / c.camera.zoom;
    const double step = c.camera.step * minSpacing(c);
    EXPECT_NEAR(glm::length(ex), pixel, 1e-6 * pixel);
    EXPECT_NEAR(glm::length(ey), pixel, 1e-6 * pixel);
    EXPECT_NEAR(glm::length(ez), step, 1e-6 * step);
    EXPECT_FLOAT_EQ(g.stepWorld, float(step));
    const glm::dvec3 right = glm::normalize(ex), down = glm::normalize(ey),
                     forward = glm::normalize(ez);
    EXPECT_NEAR(glm::dot(right, down), 0, 1e-6);
    EXPECT_NEAR(glm::dot(right, forward), 0, 1e-6);
    EXPECT_NEAR(glm::dot(down, forward), 0, 1e-6);
    EXPECT_NEAR(glm::dot(glm::cross(right, down), forward), 1, 1e-6);
    EXPECT_NEAR(glm::dot(forward, glm::normalize(*c.camera.direction)), 1, 1e-6);
    if (c.camera.rollDeg == 0) {
      const glm::dvec3 up = glm::normalize(c.camera.up);
      EXPECT_NEAR(glm::dot(right, up), 0, 1e-6);
      EXPECT_LT(glm::dot(down, up), 0);
    }
    // The centre, at the pan.
    expectAtPixel(
        c, g, (glm::dvec3(c.dims) - 1.0) / 2.0,
        {0.5 * (c.camera.width - 1) - c.camera.pan.x, 0.5 * (c.camera.height - 1) + c.camera.pan.y},
        "the volume centre", centreDepth(c));
    const glm::dmat3 identity =
        g.gridFromVolume * glm::dmat3(glm::dvec3(g.ex), glm::dvec3(g.ey), glm::dvec3(g.ez));
    for (int a = 0; a < 3; ++a) expectNear(identity[a], glm::dmat3(1.0)[a], 1e-9, "inverse");
    EXPECT_EQ(g.base, glm::vec3(g.baseD));
    // The gradient of f(world) = w . a is a * spacing per voxel.
    const glm::dvec3 a = r.direction();
    const glm::dvec3 view = glm::dvec3(g.viewFromVolumeGradient * glm::vec3(a * c.spacing));
    expectNear(view, {glm::dot(a, right), -glm::dot(a, down), glm::dot(a, forward)}, 1e-5,
               "gradient in view space");
    EXPECT_EQ(g.towardsViewer, glm::vec3(0, 0, -1));
  }
}

// ---- zoom --------------------------------------------------------------------

// At zoom 1 with no pan every corner of the volume's voxel box projects inside the
// image, within half the smaller side of its centre; seen across the box's diagonal
// the two ends of it reach exactly that far (the sphere fits, no looser), and at
// zoom z, z times as far.
TEST(Camera, ZoomOneFitsTheBoundingSphereInTheImage) {
  Random r(2);
  for (int n = 0; n < 400; ++n) {
    Case c = randomCase(r);
    c.camera.pan = {0, 0};
    const bool acrossDiagonal = n % 2;
    const glm::dvec3 diagonal = glm::dvec3(c.dims) * c.spacing;
    if (acrossDiagonal) {
      c.camera.direction = glm::cross(diagonal, r.direction());
      c.camera.up = glm::cross(*c.camera.direction, r.direction());
    }
    for (double zoom : {1.0, 0.4, 2.5}) {
      c.camera.zoom = zoom;
      SCOPED_TRACE(describe(c));
      const ViewGrid g = c.grid();
      const double w = c.camera.width, h = c.camera.height;
      double reach = 0;
      for (int k = 0; k < 8; ++k) {
        const glm::dvec3 corner((k & 1) ? c.dims.x - 0.5 : -0.5, (k & 2) ? c.dims.y - 0.5 : -0.5,
                                (k & 4) ? c.dims.z - 0.5 : -0.5);
        const glm::dvec3 u = gridCoords(g, corner);
        reach = std::max(reach, glm::length(glm::dvec2(u.x - 0.5 * (w - 1), u.y - 0.5 * (h - 1))));
        if (zoom <= 1) {
          EXPECT_GE(u.x, -0.5 - 1e-9);
          EXPECT_LE(u.x, w - 0.5 + 1e-9);
          EXPECT_GE(u.y, -0.5 - 1e-9);
          EXPECT_LE(u.y, h - 0.5 + 1e-9);
        }
      }
      const double sphere = 0.5 * std::min(w, h) * zoom;  // the sphere's radius in pixels
      EXPECT_LE(reach, sphere * (1 + 1e-6) + 1e-5);
      if (acrossDiagonal) {
        EXPECT_NEAR(reach, sphere, 1e-5 * sphere + 1e-5);
      }
    }
  }
}

// ---- pan ---------------------------------------------------------------------

// A pan of (px, py) whole pixels keeps the vectors and the k range bit for bit and
// moves the grid by px columns and py rows up: pixel (i, j) of the panned grid is
// pixel (i + px, j - py) of the unpanned one.
TEST(Camera, WholePixelPanMovesTheGridByWholePixels) {
  Random r(3);
  for (int n = 0; n < 300; ++n) {
    Case c = randomCase(r);
    c.camera.pan = {0, 0};
    const ViewGrid g0 = c.grid();
    const glm::ivec2 pan(r.pick(41) - 20, r.pick(41) - 20);
    c.camera.pan = glm::dvec2(pan);
    SCOPED_TRACE(describe(c));
    const ViewGrid g = c.grid();
    EXPECT_EQ(g.ex, g0.ex);
    EXPECT_EQ(g.ey, g0.ey);
    EXPECT_EQ(g.ez, g0.ez);
    EXPECT_EQ(g.gridFromVolume, g0.gridFromVolume);
    EXPECT_EQ(g.kNear, g0.kNear);
    EXPECT_EQ(g.kFar, g0.kFar);
    expectAtPixel(c, g0, g.baseD, glm::dvec2(pan.x, -pan.y), "the panned grid's pixel (0, 0)");
    for (int j = 0; j < int(g.height); j += 7)
      for (int i = 0; i < int(g.width); i += 5)
        expectAtPixel(c, g0, glm::dvec3(g.rayOrigin(i, j)), glm::dvec2(i + pan.x, j - pan.y),
                      "the panned grid's pixel " + std::to_string(i) + "," + std::to_string(j));
  }
}

// ---- the ways to say where the camera looks ----------------------------------

// Azimuth and elevation put the eye at (sin az cos el, cos az cos el, sin el) from
// the centre with up +z: the explicit direction from there gives the same grid.
// az = el = 0 looks along -y with +z up the image (x then runs right to left);
// straight down, az/el picks an up of its own, the one --direction (0,0,-1) needs
// to be told.
TEST(Camera, AnglesAndDirectionAgree) {
  Random r(4);
  for (int n = 0; n < 200; ++n) {
    Case c = randomCase(r);
    c.camera.up = {0, 0, 1};
    const double az = r.uniform(-360, 360), el = r.uniform(-89, 89);
    Case angles = c;
    angles.camera.direction.reset();
    angles.camera.azimuthDeg = az;
    angles.camera.elevationDeg = el;
    const double a = glm::radians(az), e = glm::radians(el);
    c.camera.direction =
        -glm::dvec3(std::sin(a) * std::cos(e), std::cos(a) * std::cos(e), std::sin(e));
    expectSameGrid(angles.grid(), c.grid(),
                   describe(c) + " as az " + std::to_string(az) + " el " + std::to_string(el));
  }
  Case c;
  c.dims = {20, 30, 40};
  c.camera.width = c.camera.height = 16;
  c.camera.azimuthDeg = c.camera.elevationDeg = 0;
  ViewGrid g = c.grid();
  expectNear(glm::normalize(glm::dvec3(g.ez)), {0, -1, 0}, 1e-7, "az 0 el 0: forward");
  expectNear(glm::normalize(glm::dvec3(g.ey)), {0, 0, -1}, 1e-7, "az 0 el 0: down the image");
  expectNear(glm::normalize(glm::dvec3(g.ex)), {-1, 0, 0}, 1e-7, "az 0 el 0: right");
  c.camera.azimuthDeg = 90;
  g = c.grid();
  expectNear(glm::normalize(glm::dvec3(g.ez)), {-1, 0, 0}, 1e-7, "az 90 el 0: forward");
  expectNear(glm::normalize(glm::dvec3(g.ey)), {0, 0, -1}, 1e-7, "az 90 el 0: down the image");
  for (double el : {90.0, -90.0}) {
    c.camera.azimuthDeg = 0;
    c.camera.elevationDeg = el;
    ViewGrid down;
    ASSERT_NO_THROW(down = c.grid());
    Case explicitly = c;
    explicitly.camera.direction = glm::dvec3(0, 0, el > 0 ? -1 : 1);
    explicitly.camera.up = {0, 1, 0};
    expectSameGrid(down, explicitly.grid(), "el " + std::to_string(el));
  }
}

// Roll by t is the up vector turned by t about the view axis (up' = cos t up -
// sin t right of the unrolled view); 360 degrees is none, 180 turns the image over.
// Only up's direction across the view axis counts, and only the direction's
// direction.
TEST(Camera, RollUpAndScaleAgree) {
  Random r(5);
  for (int n = 0; n < 200; ++n) {
    Case c = randomCase(r);
    c.camera.rollDeg = 0;
    SCOPED_TRACE(describe(c));
    const ViewGrid g0 = c.grid();
    const glm::dvec3 right = glm::normalize(world(g0.ex, c.spacing)),
                     up = -glm::normalize(world(g0.ey, c.spacing));
    const double t = r.uniform(-180, 180);
    Case rolled = c, turned = c;
    rolled.camera.rollDeg = t;
    turned.camera.up = std::cos(glm::radians(t)) * up - std::sin(glm::radians(t)) * right;
    expectSameGrid(rolled.grid(), turned.grid(), "roll " + std::to_string(t));
    rolled.camera.rollDeg = 360;
    expectSameGrid(rolled.grid(), g0, "roll 360");
    rolled.camera.rollDeg = 180;
    const ViewGrid over = rolled.grid();
    expectNear(glm::dvec3(over.ex), -glm::dvec3(g0.ex), 1e-6, "roll 180: ex");
    expectNear(glm::dvec3(over.ey), -glm::dvec3(g0.ey), 1e-6, "roll 180: ey");
    expectNear(glm::dvec3(over.ez), glm::dvec3(g0.ez), 1e-6, "roll 180: ez");
    for (double scale : {1e-3, 7.0, 1e3}) {
      Case scaled = c;
      scaled.camera.up = scale * c.camera.up + r.uniform(-3, 3) * *c.camera.direction;
      expectSameGrid(scaled.grid(), g0, "up times " + std::to_string(scale) + " plus direction");
      scaled = c;
      scaled.camera.direction = scale * *c.camera.direction;
      expectSameGrid(scaled.grid(), g0, "direction times " + std::to_string(scale));
    }
  }
}

// Up is a direction: how long it is does not count, however short or long. A tiny
// up across the view is not parallel to it (with --direction that would throw) and
// is not replaced by makeViewGrid's own (with the angles).
TEST(Camera, UpCountsOnlyByItsDirection) {
  Random r(8);
  for (int n = 0; n < 100; ++n) {
    Case c = randomCase(r);
    if (n % 2) {
      c.camera.direction.reset();
      c.camera.azimuthDeg = r.uniform(-180, 180);
      c.camera.elevationDeg = r.uniform(-80, 80);
      const double a = glm::radians(c.camera.azimuthDeg), e = glm::radians(c.camera.elevationDeg);
      const glm::dvec3 eye(std::sin(a) * std::cos(e), std::cos(a) * std::cos(e), std::sin(e));
      if (glm::length(glm::cross(eye, glm::normalize(c.camera.up))) < 0.05) c.camera.up = {0, 0, 1};
    }
    SCOPED_TRACE(describe(c));
    const ViewGrid g0 = c.grid();
    for (double scale : {1e-12, 1e-9, 1e9, 1e12}) {
      Case scaled = c;
      scaled.camera.up = scale * c.camera.up;
      try {
        expectSameGrid(scaled.grid(), g0, "up times " + std::to_string(scale));
      } catch (const UsageError& e) {
        ADD_FAILURE() << "up times " << scale << ": " << e.what();
      }
    }
  }
}

// ---- depth -------------------------------------------------------------------

// On every ray, however far panned or zoomed out, the samples at kNear and kFar lie
// outside the bounding sphere, in front and behind, so every sample inside the
// volume's box has kNear < k < kFar (checked by brute force over three times the
// range); the range is no longer than the sphere needs plus a few steps.
TEST(Camera, DepthRangeCoversTheVolumeOnEveryRay) {
  Random r(6);
  long inside = 0;
  for (int n = 0; n < 120; ++n) {
    Case c = randomCase(r);
    c.dims = glm::min(c.dims, glm::u32vec3(48));
    c.camera.width = std::min(c.camera.width, 24u);
    c.camera.height = std::min(c.camera.height, 24u);
    if (n % 3 == 0) c.camera.pan = {0, 0};
    SCOPED_TRACE(describe(c));
    const ViewGrid g = c.grid();
    const double radius = 0.5 * diameter(c), step = c.camera.step * minSpacing(c);
    EXPECT_EQ(g.kNear, -g.kFar);
    EXPECT_LE((g.kFar - g.kNear) * step, 2 * radius + 6 * step);
    const glm::dvec3 centre = 0.5 * (glm::dvec3(c.dims) - 1.0) * c.spacing;
    const glm::dvec3 forward = glm::normalize(*c.camera.direction);
    const glm::vec3 lo(-0.5f), hi = glm::vec3(c.dims) - 0.5f;
    const int span = g.kFar - g.kNear;
    for (int j = 0; j < int(g.height); ++j)
      for (int i = 0; i < int(g.width); ++i) {
        auto depth = [&](int k) {
          return glm::dot(glm::dvec3(g.volumeFromGrid(i, j, k)) * c.spacing - centre, forward);
        };
        EXPECT_LE(depth(g.kNear), -radius);
        EXPECT_GE(depth(g.kFar), radius);
        for (int k = g.kNear - span; k <= g.kFar + span; ++k) {
          const glm::vec3 p = g.volumeFromGrid(i, j, k);
          if (glm::all(glm::greaterThanEqual(p, lo)) && glm::all(glm::lessThan(p, hi))) {
            ++inside;
            ASSERT_TRUE(k > g.kNear && k < g.kFar) << "pixel " << i << "," << j << " k " << k;
          }
        }
      }
  }
  EXPECT_GT(inside, 100000);
}

// ---- supersampling -----------------------------------------------------------

// octrender --supersample N renders width and height times N with the pan times N:
// then ex and ey shrink by N, ez and the k range stay, and the N x N sub-pixels of
// each output pixel have centres whose mean is that pixel's centre.
TEST(Camera, SupersampledSubpixelsAverageToThePixelCentres) {
  Random r(7);
  for (int n = 0; n < 200; ++n) {
    Case c = randomCase(r);
    c.camera.width = std::min(c.camera.width, 20u);
    c.camera.height = std::min(c.camera.height, 20u);
    const int factor = std::array<int, 5>{2, 3, 4, 5, 8}[size_t(n % 5)];
    Case big = c;
    big.camera.width *= uint32_t(factor);
    big.camera.height *= uint32_t(factor);
    big.camera.pan *= double(factor);
    SCOPED_TRACE(describe(c) + " supersampled " + std::to_string(factor));
    const ViewGrid g = c.grid(), s = big.grid();
    EXPECT_EQ(s.ez, g.ez);
    EXPECT_EQ(s.kNear, g.kNear);
    EXPECT_EQ(s.kFar, g.kFar);
    expectNear(glm::dvec3(s.ex) * double(factor), glm::dvec3(g.ex), 1e-6, "ex");
    expectNear(glm::dvec3(s.ey) * double(factor), glm::dvec3(g.ey), 1e-6, "ey");
    for (int j = 0; j < int(g.height); ++j)
      for (int i = 0; i < int(g.width); ++i) {
        glm::dvec3 sum(0);
        for (int b = 0; b < factor; ++b)
          for (int a = 0; a < factor; ++a)
            sum += s.baseD + double(factor * i + a) * glm::dvec3(s.ex) +
                   double(factor * j + b) * glm::dvec3(s.ey);
        expectAtPixel(
            c, g, sum / double(factor * factor), glm::dvec2(i, j),
            "the mean of pixel " + std::to_string(i) + "," + std::to_string(j) + "'s sub-pixels");
      }
  }
}

// ---- what it refuses ---------------------------------------------------------

TEST(Camera, RefusesViewsItCannotRender) {
  const glm::u32vec3 dims(100, 80, 60);
  const glm::dvec3 spacing(1);
  const double nan = std::numeric_limits<double>::quiet_NaN();
  const double inf = std::numeric_limits<double>::infinity();
  auto refused = [&](auto change) {
    CameraSpec c;
    c.width = c.height = 32;
    change(c);
    EXPECT_THROW(makeViewGrid(c, dims, spacing), UsageError) << test::describe(c);
  };
  refused([](CameraSpec& c) { c.width = 0; });
  refused([](CameraSpec& c) { c.height = 16385; });
  for (double bad : {0.0, -1.0, nan, inf}) {
    refused([&](CameraSpec& c) { c.zoom = bad; });
    refused([&](CameraSpec& c) { c.step = bad; });
  }
  for (double bad : {nan, inf, -inf}) {
    refused([&](CameraSpec& c) { c.azimuthDeg = bad; });
    refused([&](CameraSpec& c) { c.elevationDeg = bad; });
    refused([&](CameraSpec& c) { c.rollDeg = bad; });
  }
  refused([](CameraSpec& c) { c.step = 1e-6; });  // ~1e8 samples a ray
  refused([](CameraSpec& c) { c.direction = glm::dvec3(0); });
  refused([](CameraSpec& c) { c.direction = glm::dvec3(0, 0, -2), c.up = {0, 0, 1}; });
  refused([](CameraSpec& c) { c.up = glm::dvec3(0); });
  CameraSpec c;
  c.width = 16384, c.height = 1;
  c.step = 0.01;
  EXPECT_NO_THROW(makeViewGrid(c, dims, spacing));
}

}  // namespace
}  // namespace octvol
