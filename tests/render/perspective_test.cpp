// Perspective views (CameraSpec::fieldOfViewDeg, octrender --perspective): rays out
// of one eye. What is held here:
//   - the grid is a perspective one: rays leave the eye, span the field of view, and
//     project back onto their own pixels; a near ball looks larger than a far one by
//     the ratio of their distances; a narrow field approaches the parallel image;
//   - the three raycasting paths still take the same samples: rc (which then
//     intersects every block with every ray) and rc-brute bit for bit, rc within
//     1/255 of the reference, on the hard views at several fields, presets,
//     spacings, an oblique affine, clip planes, sparse rays and pyramid levels; a
//     plane on a voxel boundary cuts what the subvolume cuts;
//   - blocks are ordered front to back from the eye: a ray from any eye (outside,
//     inside, on a splitting plane) meets them in their order;
//   - the image depends neither on the thread count nor on the memory budget;
//   - an eye inside the volume (--distance below 1) keeps the paths in agreement;
//   - a field of view outside (0, 180), or a bad eye distance, is refused, naming the flag.
// Texture mapping under perspective is held in tests/tm/tm_renderer_test.cpp.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <functional>
#include <glm/geometric.hpp>
#include <glm/matrix.hpp>
#include <glm/trigonometric.hpp>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "format/error.h"
#include "format/reader.h"
#include "lib/blocks/block_order.h"
#include "lib/build/builder.h"
#include "lib/image/metrics.h"
#include "lib/rc/renderer.h"
#include "tests/memory_source.h"
#include "tests/scenes.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

using test::describe;
using test::identical;
using test::maxDifference;

constexpr float kTolerance = 1.0f / 255.0f;

// The hard views (and 4 random ones) seen through a field of `fov` degrees.
std::vector<CameraSpec> perspectiveViews(uint32_t size, double fov, int randomViews = 4) {
  std::vector<CameraSpec> views = test::hardViews(size, randomViews);
  for (CameraSpec& c : views) c.fieldOfViewDeg = fov;
  return views;
}

// The share of pixels with some coverage.
float coverage(const Image& a) {
  size_t n = 0;
  for (size_t i = 3; i < a.data().size(); i += 4) n += a.data()[i] > 0.01f;
  return float(n) / float(a.width() * a.height());
}

// rc, rc-brute and the reference of one setup (its method ignored).
struct ThreePaths {
  ThreePaths(const format::OctvFile& file, RenderSetup s)
      : rc(file, with(s, RcMethod::kTemplate)),
        brute(file, with(s, RcMethod::kBrute)),
        ref(file, with(s, RcMethod::kReference)) {}
  static RenderSetup with(RenderSetup s, RcMethod m) {
    s.method = m;
    return s;
  }
  // rc == rc-brute bit for bit and rc within 1/255 of the reference on `f`; returns
  // rc's image.
  Image expectAgree(const FrameOptions& f) {
    const Image a = rc.render(f);
    EXPECT_TRUE(identical(a, brute.render(f))) << describe(f.camera);
    EXPECT_LE(maxDifference(a, ref.render(f)), kTolerance) << describe(f.camera);
    return a;
  }
  Renderer rc, brute, ref;
};

class Perspective : public testing::Test {
 protected:
  void SetUp() override { build(glm::dvec3(1)); }
  void build(const glm::dvec3& spacing) {
    const glm::u32vec3 d(40, 44, 36);
    voxels_ = test::blobs(d, 2, {.count = 5, .minRadius = 3, .slope = 1.5});
    test::MemorySource src(voxels_, d, VoxelType::kUInt8);
    BuildOptions opt;
    opt.brickLog2 = 3;  // 8^3 bricks: blocks cut every ray many times
    opt.ranges = {parseRangeSpec("vis=40:255")};
    opt.overwrite = true;
    path_ = dir_.file("scene.octv");
    file_.reset();
    buildOctreeVolume(src, path_, opt);
    if (spacing != glm::dvec3(1)) test::setSpacing(path_, spacing);
    file_ = format::OctvFile::open(path_);
  }
  RenderSetup setup(const char* preset) const {
    RenderSetup s = test::surfaceSetup(RcMethod::kTemplate);
    s.transferFunction = TransferFunction::preset(preset, 0, 255);
    return s;
  }

  test::TempDir dir_;
  std::vector<uint8_t> voxels_;
  std::string path_;
  std::unique_ptr<format::OctvFile> file_;
};

// ---- The grid ----------------------------------------------------------------

// Rays leave the eye, which sees the bounding sphere under the field of view; each
// sample lies a whole number of steps (plus the phase) from the eye along its ray and
// projects back onto its own pixel. Zoom narrows the field; pan moves the image plane
// as it does in a parallel view.
TEST(PerspectiveGrid, RaysLeaveTheEyeAndSpanTheFieldOfView) {
  const glm::u32vec3 dims(40, 44, 36);
  const glm::dvec3 spacing(0.8, 1.0, 1.7);
  const glm::dvec3 centre = 0.5 * (glm::dvec3(dims) - 1.0);  // volume coordinates
  const double radius = 0.5 * glm::length(glm::dvec3(dims) * spacing);
  for (double fov : {1.0, 30.0, 90.0, 170.0}) {
    SCOPED_TRACE(testing::Message() << "field of view " << fov);
    CameraSpec c;
    c.width = 64;
    c.height = 48;
    c.direction = glm::dvec3(0.42, -0.71, 0.33);
    c.fieldOfViewDeg = fov;
    const ViewGrid g = makeViewGrid(c, dims, spacing);
    ASSERT_TRUE(g.perspective);
    const double half = glm::radians(fov) / 2;
    const glm::dvec3 toCentre = (centre - g.eyeD) * spacing;  // world
    EXPECT_NEAR(glm::length(toCentre), radius / std::sin(half), 1e-9 * g.eyeDistance);
    EXPECT_NEAR(glm::dot(glm::normalize(toCentre), glm::normalize(*c.direction)), 1.0, 1e-12);
    // The pixel edges of the smaller side (the height), through the image centre,
    // lie the field of view apart.
    auto world = [&](double i, double j) { return g.w0 + i * g.wx + j * g.wy; };
    const double across =
        std::acos(glm::dot(glm::normalize(world(31.5, -0.5)), glm::normalize(world(31.5, 47.5))));
    EXPECT_NEAR(across, 2 * half, 1e-9);
    for (int j : {0, 17, 47})
      for (int i : {0, 40, 63}) {
        const GridRay r = g.ray(i, j);
        // A step is stepWorld long in the world, along the pixel's direction.
        const glm::dvec3 stepWorld = glm::dvec3(r.dir) * spacing;
        EXPECT_NEAR(glm::length(stepWorld), double(g.stepWorld), 1e-6);
        EXPECT_NEAR(glm::dot(glm::normalize(stepWorld), glm::normalize(world(i, j))), 1.0, 1e-6);
        for (int k : {0, g.kFar / 2, g.kFar}) {
          const glm::dvec3 p = glm::dvec3(r.origin) + double(k) * glm::dvec3(r.dir);
          const glm::dvec3 v = g.pixelFromVolume * (p - g.eyeD);
          // Float sample positions lie a few ulps of the volume's extent (1e-5 voxel)
          // off the ray: seen from the eye, a thousandth of a pixel where the volume
          // is; sample 0 lies a third of a voxel from the eye at 170 degrees.
          if (k > 0) {
            EXPECT_NEAR(v.x / v.z, i, 1e-3) << i << "," << j << "," << k;
            EXPECT_NEAR(v.y / v.z, j, 1e-3) << i << "," << j << "," << k;
          }
          EXPECT_NEAR(glm::length((p - g.eyeD) * spacing), (g.firstStep + k) * g.stepWorld,
                      1e-4 * g.eyeDistance);
        }
      }
    // The depth range spans the bounding sphere (from a phase past the eye, where the
    // eye stands nearer to the sphere than a step: 0.16 voxel at 170 degrees).
    EXPECT_LE(g.firstStep * g.stepWorld, std::max(g.eyeDistance - radius, double(g.stepWorld)));
    EXPECT_GE((g.firstStep + g.kFar) * g.stepWorld, g.eyeDistance + radius);

    // Zoom 2 halves the tangent of the half field.
    CameraSpec zoomed = c;
    zoomed.zoom = 2;
    const ViewGrid z = makeViewGrid(zoomed, dims, spacing);
    auto zworld = [&](double i, double j) { return z.w0 + i * z.wx + j * z.wy; };
    const double zacross =
        std::acos(glm::dot(glm::normalize(zworld(31.5, -0.5)), glm::normalize(zworld(31.5, 47.5))));
    EXPECT_NEAR(std::tan(zacross / 2), std::tan(half) / 2, 1e-9);
    EXPECT_EQ(z.eyeD, g.eyeD) << "zoom narrows the field, the eye stays";

    // Pan: the volume centre lands on the pixel it lands on in the parallel view.
    CameraSpec panned = c;
    panned.pan = {5.0, -3.0};
    const ViewGrid pg = makeViewGrid(panned, dims, spacing);
    const glm::dvec3 v = pg.pixelFromVolume * (centre - pg.eyeD);
    panned.fieldOfViewDeg = 0;
    const ViewGrid parallel = makeViewGrid(panned, dims, spacing);
    const glm::dvec3 u = parallel.gridFromVolume * (centre - parallel.baseD);
    // The parallel grid places by its float vectors (gridFromVolume): 1e-7 pixel off.
    EXPECT_NEAR(v.x / v.z, u.x, 1e-6);
    EXPECT_NEAR(v.y / v.z, u.y, 1e-6);
  }
}

// A level of the pyramid sees the volume from level 0's eye along level 0's rays,
// its samples twice (four times...) as far apart; a sparse grid's ray (a, b) is the
// ray through pixel (a, b) times the spacing, with the same eye and depths.
TEST(PerspectiveGrid, LevelAndSparseGridsKeepTheEyeAndTheRays) {
  const glm::u32vec3 dims(50, 40, 30);
  CameraSpec c;
  c.width = 40;
  c.height = 30;
  c.direction = glm::dvec3(0.3, -0.8, 0.5);
  c.fieldOfViewDeg = 70;
  c.pan = {3, -2};
  const glm::dvec3 spacing(1.0, 1.2, 0.9);
  const ViewGrid g0 = makeViewGrid(c, dims, spacing);
  auto pixelOf = [&](const glm::dvec3& p) {
    const glm::dvec3 v = g0.pixelFromVolume * (p - g0.eyeD);
    return glm::dvec2(v) / v.z;
  };
  auto distance = [&](const glm::dvec3& p) { return glm::length((p - g0.eyeD) * spacing); };
  for (int level : {1, 2, 3}) {
    const ViewGrid g = levelGrid(g0, level);
    const double s = double(1 << level);
    ASSERT_TRUE(g.perspective);
    EXPECT_LT(glm::length(g.eyeD * s + 0.5 * (s - 1) - g0.eyeD), 1e-9 * g0.eyeDistance);
    EXPECT_FLOAT_EQ(g.stepWorld, g0.stepWorld * float(s));
    for (int j : {0, 29})
      for (int i : {0, 17, 39}) {
        const GridRay r = g.ray(i, j);
        for (int k : {0, g.kFar / 2, g.kFar}) {
          // Level-0 position of the level's sample: v0 = s v + (s - 1) / 2.
          const glm::dvec3 p =
              (glm::dvec3(r.origin) + double(k) * glm::dvec3(r.dir)) * s + 0.5 * (s - 1);
          const glm::dvec2 at = pixelOf(p);
          EXPECT_NEAR(at.x, i, 2e-3) << level << " " << i << " " << j << " " << k;
          EXPECT_NEAR(at.y, j, 2e-3) << level << " " << i << " " << j << " " << k;
          EXPECT_NEAR(distance(p), (g.firstStep + k) * g.stepWorld, 1e-3);
        }
      }
    // The same depth phase (in world units) and a depth range spanning the sphere.
    const double phase0 = (g0.firstStep - std::floor(g0.firstStep)) * g0.stepWorld;
    EXPECT_NEAR((g.firstStep - std::floor(g.firstStep)) * g.stepWorld, phase0, 1e-6);
    EXPECT_LE(g.firstStep * g.stepWorld, g0.eyeDistance - g0.radius);
    EXPECT_GE((g.firstStep + g.kFar) * g.stepWorld, g0.eyeDistance + g0.radius);
  }
  for (double pixels : {2.0, 3.5}) {
    const ViewGrid g = sparserGrid(g0, pixels);
    EXPECT_EQ(g.eyeD, g0.eyeD);
    EXPECT_EQ(g.firstStep, g0.firstStep);
    for (int b = 0; b < int(g.height); ++b)
      for (int a = 0; a < int(g.width); ++a) {
        const GridRay r = g.ray(a, b);
        const glm::dvec3 p = glm::dvec3(r.origin) + double(g.kFar) * glm::dvec3(r.dir);
        const glm::dvec2 at = pixelOf(p);
        EXPECT_NEAR(at.x, a * pixels, 2e-3) << pixels << ": " << a << "," << b;
        EXPECT_NEAR(at.y, b * pixels, 2e-3) << pixels << ": " << a << "," << b;
      }
  }
}

// Two equal balls, one near the eye and one far, on either side of the view axis:
// in a parallel view they are drawn the same size; in perspective each one's image
// radius is its radius over its distance, so the near one looks larger by the ratio
// of the distances.
TEST(PerspectiveImage, ANearBallLooksLargerByTheRatioOfTheDistances) {
  test::TempDir dir;
  const glm::u32vec3 d(64, 32, 32);
  const glm::dvec3 nearBall(12, 15.5, 9), farBall(52, 15.5, 23);
  const double r = 6;
  std::vector<uint8_t> v(size_t(d.x) * d.y * d.z);
  for (uint32_t z = 0; z < d.z; ++z)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t x = 0; x < d.x; ++x) {
        const glm::dvec3 p(x, y, z);
        const double e = r - std::min(glm::length(p - nearBall), glm::length(p - farBall));
        v[x + size_t(d.x) * (y + size_t(d.y) * z)] = uint8_t(std::clamp(128 + 100 * e, 0.0, 255.0));
      }
  test::MemorySource src(v, d, VoxelType::kUInt8);
  BuildOptions opt;
  opt.brickLog2 = 3;
  buildOctreeVolume(src, dir.file("balls.octv"), opt);
  const auto file = format::OctvFile::open(dir.file("balls.octv"));
  Renderer rc(*file, test::surfaceSetup(RcMethod::kTemplate));
  FrameOptions f;
  f.camera.width = f.camera.height = 96;
  f.camera.direction = glm::dvec3(1, 0, 0);  // the eye on the -x side: nearBall is near
  f.shading = false;
  // The radius of each ball's silhouette (alpha > 0.5), in pixels: the far ball
  // (z = 23) lies in the image's upper half, the near one in the lower.
  auto radii = [&](const Image& im) {
    double upper = 0, lower = 0;
    for (uint32_t y = 0; y < im.height(); ++y)
      for (uint32_t x = 0; x < im.width(); ++x)
        if (im.pixel(x, y)[3] > 0.5f) (y < im.height() / 2 ? upper : lower) += 1;
    return glm::dvec2(std::sqrt(lower / M_PI), std::sqrt(upper / M_PI));  // near, far
  };
  const glm::dvec2 parallel = radii(rc.render(f));
  ASSERT_GT(parallel.y, 3.0);
  // Equal balls, equal silhouettes up to the pixel grid.
  EXPECT_NEAR(parallel.x / parallel.y, 1.0, 0.05);
  f.camera.fieldOfViewDeg = 60;
  const glm::dvec2 persp = radii(rc.render(f));
  const double eyeDistance = 0.5 * glm::length(glm::dvec3(d)) / std::sin(glm::radians(30.0));
  const double centreX = 0.5 * (d.x - 1);
  const double expected =
      (eyeDistance + farBall.x - centreX) / (eyeDistance + nearBall.x - centreX);
  std::printf("perspective 60: near/far silhouette radius %.3f, distance ratio %.3f\n",
              persp.x / persp.y, expected);
  // A silhouette's radius is uncertain by about half a pixel of its 5-9: 10% of the
  // ratio. The parallel view's ratio is 1; the distances' is 1.68.
  EXPECT_NEAR(persp.x / persp.y, expected, 0.1 * expected);
}

// ---- Perspective is not the parallel view -------------------------------------

// The field of view is not ignored: every view differs from the parallel view of the
// same camera (at 30 degrees the volume's near side is 1.7 times as large as its far
// side: silhouettes move by several pixels).
TEST_F(Perspective, DiffersFromTheParallelView) {
  Renderer rc(*file_, setup("surface"));
  for (const CameraSpec& c : perspectiveViews(64, 30, 0)) {
    FrameOptions parallel, persp;
    parallel.camera = persp.camera = c;
    parallel.camera.fieldOfViewDeg = 0;
    const Image a = rc.render(parallel), b = rc.render(persp);
    if (coverage(a) < 0.01f) continue;  // zoom x8 may look at empty space
    EXPECT_GT(maxDifference(a, b), 0.2f) << describe(c);
  }
}

// A narrow field approaches the parallel view, the difference shrinking with the
// field: at 0.5 degrees rays fan out by a quarter degree, a lateral shift of at most
// 0.15 voxel across the volume's depth, and samples lie on spheres about a distant eye
// (0.08 voxel off the planes at the rim); at 0.05 degrees a tenth of that. The
// parallel view takes its depth phase from the perspective one's on the view axis:
// samples a fraction of a step apart along grazing rays would differ by up to 0.6 at
// silhouettes however narrow the field (the perspective phase counts from the eye,
// the parallel one from the centre plane).
TEST_F(Perspective, ANarrowFieldApproachesTheParallelView) {
  Renderer rc(*file_, setup("surface"));
  double worstRmse[2] = {0, 0}, worstMax = 0;
  for (const CameraSpec& c : perspectiveViews(64, 0, 0)) {
    if (c.zoom != 1) continue;  // zoom x8 may show empty space, x1/8 a few pixels
    ImageDifference diff[2];
    for (int n = 0; n < 2; ++n) {
      FrameOptions persp, parallel;
      persp.camera = parallel.camera = c;
      persp.camera.fieldOfViewDeg = n == 0 ? 0.5 : 0.05;
      const ViewGrid g = makeViewGrid(persp.camera, file_->dims(), glm::dvec3(1));
      const double axial = g.firstStep - g.eyeDistance / g.stepWorld;  // steps from the centre
      parallel.camera.depthPhase = axial - std::floor(axial);
      if (parallel.camera.depthPhase >= 1) parallel.camera.depthPhase = 0;  // rounded up to 1
      diff[n] = compareImages(rc.render(persp), rc.render(parallel));
      worstRmse[n] = std::max(worstRmse[n], diff[n].rmse);
    }
    worstMax = std::max(worstMax, diff[1].maxAbs);
    // Measured: RMSE up to 1.3e-2 at 0.5 degrees (one grazed silhouette pixel flips
    // from opaque to clear), 3.3e-4 at 0.05, a tenth of the former or less on every
    // view, as geometry has it; the largest pixel difference at 0.05 degrees 0.021.
    // An image misplaced by half a pixel would not shrink with the field, and costs
    // an RMSE of 1e-2 and more on these silhouettes.
    EXPECT_LE(diff[0].rmse, 0.02) << describe(c);
    EXPECT_LE(diff[1].rmse, 1e-3) << describe(c);
    EXPECT_LE(diff[1].rmse, 0.2 * diff[0].rmse) << describe(c);
    EXPECT_LE(diff[1].maxAbs, 0.04) << describe(c);
  }
  std::printf(
      "perspective vs parallel, same depth phase: RMSE %.1e at 0.5 degrees, %.1e at "
      "0.05 (max difference %.3f)\n",
      worstRmse[0], worstRmse[1], worstMax);
}

// ---- The paths agree ------------------------------------------------------------

TEST_F(Perspective, RcIsRcBruteAndWithin1Over255OfTheReference) {
  for (const char* preset : {"surface", "translucent"}) {
    ThreePaths paths(*file_, setup(preset));
    for (double fov : {30.0, 90.0})
      for (bool early : {true, false}) {
        SCOPED_TRACE(testing::Message() << preset << " field of view " << fov
                                        << (early ? "" : " no early termination"));
        int drawn = 0;
        for (const CameraSpec& c : perspectiveViews(64, fov)) {
          FrameOptions f;
          f.camera = c;
          f.earlyTermination = early;
          drawn += coverage(paths.expectAgree(f)) > 0.01f;
        }
        EXPECT_GT(drawn, 12) << "most views should show something";
      }
  }
}

// One degree puts the eye 115 radii away (its rays' first samples some 3900 steps out);
// 170 degrees puts it 0.4% of a radius off the bounding sphere, with rays fanning
// out to 85 degrees and blocks near the eye covering much of the image.
TEST_F(Perspective, ExtremeFieldsKeepThePathsInAgreement) {
  ThreePaths paths(*file_, setup("surface"));
  const std::vector<CameraSpec> views = perspectiveViews(64, 0, 0);
  for (double fov : {1.0, 170.0, 179.0})
    for (size_t v : {0u, 4u, 5u, 10u, 12u, 13u}) {
      FrameOptions f;
      f.camera = views[v];
      f.camera.fieldOfViewDeg = fov;
      SCOPED_TRACE(testing::Message() << "field of view " << fov);
      paths.expectAgree(f);
    }
}

TEST_F(Perspective, AnisotropicSpacingAndHalfStepsKeepThePathsInAgreement) {
  build(glm::dvec3(0.8, 1.0, 2.5));
  ThreePaths paths(*file_, setup("surface"));
  for (const CameraSpec& c : perspectiveViews(64, 50)) {
    FrameOptions f;
    f.camera = c;
    f.camera.step = 0.5;
    f.lighting.depthCue = 0.3f;
    paths.expectAgree(f);
  }
}

// An oblique affine (a turn and anisotropic spacing): the eye and rays are placed in
// the world, and the paths still agree; the world view is index space's view turned
// back by the same rotation, perspective included.
TEST(PerspectiveWorld, AnObliqueAffineKeepsThePathsInAgreement) {
  test::TempDir dir;
  const glm::u32vec3 d(30, 26, 22);
  const std::vector<uint8_t> v = test::blobs(d, 7, {.count = 5, .minRadius = 3, .slope = 1.5});
  test::MemorySource src(v, d, VoxelType::kUInt8);
  test::setObliqueWorld(src.mutableInfo());
  BuildOptions opt;
  opt.brickLog2 = 3;
  buildOctreeVolume(src, dir.file("oblique.octv"), opt);
  const auto file = format::OctvFile::open(dir.file("oblique.octv"));
  ThreePaths paths(*file, test::surfaceSetup(RcMethod::kTemplate));
  RenderSetup s = test::surfaceSetup(RcMethod::kTemplate);
  s.space = CameraSpace::kIndex;
  Renderer index(*file, s);
  for (const CameraSpec& c : perspectiveViews(48, 40)) {
    FrameOptions f;
    f.camera = c;
    const Image world = paths.expectAgree(f);
    f.camera = test::obliqueTurnedBack(c);
    EXPECT_LE(maxDifference(world, index.render(f)), kTolerance) << describe(c);
  }
}

// Two planes, one oblique, through the middle: rays are cut at per-ray depths.
TEST_F(Perspective, ClipPlanesKeepThePathsInAgreement) {
  const std::vector<ClipPlane> planes = {{glm::dvec3(1, 0.3, -0.2), -19.0},
                                         {glm::dvec3(0.2, -0.4, -1), 24.0}};
  ThreePaths paths(*file_, setup("surface"));
  for (double fov : {30.0, 100.0})
    for (const CameraSpec& c : perspectiveViews(64, fov)) {
      FrameOptions f;
      f.camera = c;
      const Image whole = paths.rc.render(f);
      f.clip = planes;
      const Image cut = paths.expectAgree(f);
      if (coverage(whole) > 0.01f) {
        EXPECT_GT(maxDifference(cut, whole), 0.2f) << "the planes cut nothing? " << describe(c);
      }
    }
}

// x >= 11.5 is what --subvolume 12,0,0:... keeps (the voxel boxes from x = 11.5 on),
// whichever way the rays run: each ray's samples are cut where it crosses the plane.
TEST_F(Perspective, APlaneOnAVoxelBoundaryCutsWhatTheSubvolumeCuts) {
  RenderSetup sub = setup("surface");
  sub.subvolumeLo = glm::ivec3(12, 0, 0);
  sub.subvolumeHi = glm::ivec3(40, 44, 36);
  Renderer clipped(*file_, setup("surface")), boxed(*file_, sub);
  for (const CameraSpec& c : perspectiveViews(64, 70)) {
    FrameOptions f;
    f.camera = c;
    const Image b = boxed.render(f);
    f.clip = {{glm::dvec3(1, 0, 0), -11.5}};
    EXPECT_LE(maxDifference(clipped.render(f), b), kTolerance) << describe(c);
  }
}

// ---- What the image does not depend on -----------------------------------------

TEST_F(Perspective, SameImageOnAnyThreadCountAndMemoryBudget) {
  RenderSetup tiny = setup("surface");
  tiny.memoryBudget = 1;  // room for almost nothing: every brick loaded and evicted
  for (RcMethod m : {RcMethod::kTemplate, RcMethod::kReference}) {
    RenderSetup s = setup("surface");
    s.method = tiny.method = m;
    Renderer big(*file_, s), small(*file_, tiny);
    uint64_t evicted = 0;
    for (const CameraSpec& c : perspectiveViews(48, 60, 0)) {
      FrameOptions f;
      f.camera = c;
      Image one, two;
      {
        tbb::global_control g(tbb::global_control::max_allowed_parallelism, 1);
        one = big.render(f);
      }
      {
        tbb::global_control g(tbb::global_control::max_allowed_parallelism, 2);
        two = big.render(f);
      }
      EXPECT_TRUE(identical(one, two)) << rcMethodName(m) << " threads " << describe(c);
      FrameStats st;
      EXPECT_TRUE(identical(small.render(f, &st), two)) << rcMethodName(m) << " " << describe(c);
      evicted += st.cache.bricksEvicted;
    }
    EXPECT_GT(evicted, 100u) << rcMethodName(m) << ": the tiny budget should evict all along";
  }
}

// ---- Sparse rays and levels ------------------------------------------------------

// Rays two pixels apart: every path casts the same sparse rays (the sparse grid's
// rays out of the same eye) and refines the same pixels; unrefined, each pixel is a
// blend of rays within 1/255 of the reference's, so the blend is too.
TEST_F(Perspective, SparseRaysKeepThePathsInAgreement) {
  ThreePaths paths(*file_, setup("surface"));
  for (const CameraSpec& c : perspectiveViews(80, 45)) {
    FrameOptions f;
    f.camera = c;
    f.rays.spacing = 2;
    FrameStats st;
    const Image a = paths.rc.render(f, &st);
    EXPECT_GT(st.sparseRays, 0u);
    EXPECT_LT(st.pixelRays, 80u * 80u) << "some pixels are blended";
    EXPECT_TRUE(identical(a, paths.brute.render(f))) << describe(c);
    f.rays.refine = 1e30f;  // no pixel casts its own ray: the blend alone
    EXPECT_LE(maxDifference(paths.rc.render(f), paths.ref.render(f)), kTolerance + 1e-6f)
        << describe(c);
  }
}

// Levels of the pyramid under perspective: the paths agree, and a coarser level is
// drawn in the same place as level 0 (its eye and rays are level 0's, in the level's
// coordinates).
TEST(PerspectiveLevels, EveryLevelKeepsThePathsInAgreementInThePlaceOfLevelZero) {
  test::TempDir dir;
  test::buildPartsScene(dir.file("parts.octv"), 3);
  const auto file = format::OctvFile::open(dir.file("parts.octv"));
  ASSERT_EQ(file->levelCount(), 3);
  auto centroid = [](const Image& im) {
    double sum = 0;
    glm::dvec2 c(0);
    for (uint32_t y = 0; y < im.height(); ++y)
      for (uint32_t x = 0; x < im.width(); ++x) {
        sum += im.pixel(x, y)[3];
        c += double(im.pixel(x, y)[3]) * glm::dvec2(x, y);
      }
    return c / sum;
  };
  Renderer levelZero(*file, test::surfaceSetup(RcMethod::kTemplate));
  for (int k = 1; k < file->levelCount(); ++k) {
    SCOPED_TRACE(testing::Message() << "level " << k);
    ThreePaths paths(file->levelOf(k), test::surfaceSetup(RcMethod::kTemplate));
    for (const CameraSpec& c : perspectiveViews(64, 60)) {
      FrameOptions f;
      f.camera = c;
      const Image coarse = paths.expectAgree(f);
      if (c.zoom != 1) continue;
      const Image fine = levelZero.render(f);
      // A coarser picture moves the centroid of these blobs a little: measured up to
      // 0.22 pixels at level 1 and 0.62 at level 2 (whose voxel is 2.5 pixels; the
      // parallel view's moves up to 0.81 there). A level seen from an eye misplaced
      // by one of its voxels would move everything by 1.2 pixels (level 1) or more.
      // PerspectiveGrid.LevelAndSparseGridsKeepTheEyeAndTheRays holds the exact rays.
      const glm::dvec2 shift = centroid(coarse) - centroid(fine);
      EXPECT_LT(glm::length(shift), k == 1 ? 0.35 : 1.0)
          << shift.x << "," << shift.y << " " << describe(c);
    }
  }
}

// ---- Order from an eye -----------------------------------------------------------

// The parameter interval of the ray e + t d inside the closed box [lo, hi], t >= 0.
bool rayMeets(const glm::dvec3& e, const glm::dvec3& d, const glm::dvec3& lo, const glm::dvec3& hi,
              double& t0, double& t1) {
  t0 = 0;
  t1 = std::numeric_limits<double>::infinity();
  for (int a = 0; a < 3; ++a) {
    if (d[a] == 0) {
      // Half-open, as blocks own samples: a ray in a box's high face is not in it.
      if (e[a] < lo[a] || e[a] >= hi[a]) return false;
      continue;
    }
    double u = (lo[a] - e[a]) / d[a], v = (hi[a] - e[a]) / d[a];
    if (u > v) std::swap(u, v);
    t0 = std::max(t0, u);
    t1 = std::min(t1, v);
  }
  return t0 < t1;
}

// For each of many rays from `eye` (towards every box's centre, towards random points
// of `within`, and in random directions), the boxes it passes through, sorted by where
// it enters them, must come in the order `position` gives. Boxes a ray only grazes
// (an edge, a corner: a run shorter than `graze`) are left out: no sample lies in
// both then. Returns the number of consecutive pairs checked.
size_t expectRaysMeetBoxesInOrder(const std::vector<glm::dvec3>& lo,
                                  const std::vector<glm::dvec3>& hi,
                                  const std::vector<size_t>& position, const glm::dvec3& eye,
                                  const glm::dvec3& withinLo, const glm::dvec3& withinHi,
                                  uint64_t seed, double graze = 1e-6) {
  std::vector<glm::dvec3> directions;
  for (size_t b = 0; b < lo.size(); ++b) directions.push_back(0.5 * (lo[b] + hi[b]) - eye);
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> n(0, 1);
  for (int r = 0; r < 1500; ++r) {
    const glm::dvec3 at = withinLo + glm::dvec3(u(rng), u(rng), u(rng)) * (withinHi - withinLo);
    directions.push_back(at - eye);
    directions.push_back(glm::dvec3(n(rng), n(rng), n(rng)));
  }
  size_t pairs = 0;
  int failures = 0;
  for (const glm::dvec3& d : directions) {
    if (d == glm::dvec3(0)) continue;
    std::vector<std::pair<double, size_t>> hits;
    for (size_t b = 0; b < lo.size(); ++b) {
      double t0, t1;
      if (rayMeets(eye, d, lo[b], hi[b], t0, t1) && (t1 - t0) * glm::length(d) > graze)
        hits.push_back({t0, b});
    }
    std::sort(hits.begin(), hits.end());
    for (size_t h = 1; h < hits.size(); ++h, ++pairs) {
      const size_t a = hits[h - 1].second, b = hits[h].second;
      if (position[a] < position[b]) continue;
      if (++failures <= 5)
        ADD_FAILURE() << "from eye (" << eye.x << "," << eye.y << "," << eye.z << ") along (" << d.x
                      << "," << d.y << "," << d.z << "): box " << a << " at " << lo[a].x << ","
                      << lo[a].y << "," << lo[a].z << " is met before box " << b << " at "
                      << lo[b].x << "," << lo[b].y << "," << lo[b].z << " but ordered after it";
    }
  }
  return pairs;
}

// Checks the octree order from many eyes on the blocks of `file`'s selection `name`:
// eyes where frames put them (60 and 170 degrees, the latter just off the bounding
// sphere), inside the volume, and `special` ones. Returns the pairs checked.
size_t expectOrderFromEyes(const format::OctvFile& file, const std::string& name,
                           const std::vector<glm::dvec3>& special) {
  const std::vector<format::BlockRecord> blocks = chooseSelection(file, name, 0, 0).blocks;
  EXPECT_TRUE(std::any_of(blocks.begin(), blocks.end(), [&](auto& b) {
    return b.log2Size != blocks[0].log2Size;
  })) << "blocks of several sizes, so that octants of several levels are ordered";
  std::vector<glm::dvec3> lo, hi;
  for (const format::BlockRecord& b : blocks) {
    lo.push_back(glm::dvec3(b.x, b.y, b.z) - 0.5);
    hi.push_back(lo.back() + double(1u << b.log2Size));
  }
  const glm::dvec3 volumeLo(-0.5), volumeHi = glm::dvec3(file.dims()) - 0.5;
  std::vector<glm::dvec3> eyes = special;
  for (double fov : {60.0, 170.0})
    for (const CameraSpec& c : perspectiveViews(32, fov, 0))
      eyes.push_back(makeViewGrid(c, file.dims(), glm::dvec3(1)).eyeD);
  std::mt19937_64 rng(3);
  std::uniform_real_distribution<double> u(0, 1);
  for (int e = 0; e < 6; ++e)
    eyes.push_back(volumeLo + glm::dvec3(u(rng), u(rng), u(rng)) * (volumeHi - volumeLo));
  size_t pairs = 0;
  for (size_t e = 0; e < eyes.size(); ++e) {
    const std::vector<uint32_t> order =
        frontToBack(blocks, file.header().rootLog2, RaySource{{0, 0, 1}, eyes[e]});
    EXPECT_EQ(order.size(), blocks.size());
    std::vector<size_t> position(blocks.size(), blocks.size());
    for (size_t n = 0; n < order.size(); ++n) position[order[n]] = n;
    EXPECT_EQ(std::count(position.begin(), position.end(), blocks.size()), 0)
        << "not a permutation";
    pairs += expectRaysMeetBoxesInOrder(lo, hi, position, eyes[e], volumeLo, volumeHi, e);
  }
  return pairs;
}

// The octree order from an eye, on built scenes' selections (blocks of 4^3 to 32^3
// in depth-first order, a root of 64): the fixture's and the parts scene's (a larger
// volume, 16^3 bricks). Special eyes lie on the planes that split octants (4 c - 0.5;
// the root's middle at 31.5), on several at once, a hair off them, and within half a
// voxel of them (between a plane and the voxel boundary 4 c, where a half-voxel slip
// in the octants' middles would show).
TEST_F(Perspective, RaysFromAnyEyeMeetTheBlocksInTheirOrder) {
  const std::vector<glm::dvec3> special = {glm::dvec3(31.5, 31.5, 31.5),
                                           glm::dvec3(15.5, 23.5, 7.5),
                                           glm::dvec3(31.5, 10.2, 20.7),
                                           glm::dvec3(7.5, 39.5, -10),
                                           glm::dvec3(60, 15.5, 31.5),
                                           glm::dvec3(47.5, 47.5, 40),
                                           glm::dvec3(31.5 + 1e-9, 15.5 - 1e-9, 3),
                                           glm::dvec3(31.75, 15.25, 23.6)};
  EXPECT_GT(expectOrderFromEyes(*file_, "vis", special), 100000u) << "rays cross many blocks";
  test::buildPartsScene(dir_.file("parts.octv"), 1);
  const auto parts = format::OctvFile::open(dir_.file("parts.octv"));
  EXPECT_GT(expectOrderFromEyes(*parts, "vis", special), 20000u) << "rays cross many blocks";
}

// ---- Bad fields of view -----------------------------------------------------------

// An eye inside the volume (CameraSpec::eyeDistance below one radius: a fly-through):
// blocks around and behind the eye, rays that start inside blocks, footprints of the
// whole image. The paths still agree, at the centre, off it, on the sphere and just
// outside, and the eye's distance changes the picture (the flag is not ignored). The
// block order from eyes inside is held by RaysFromAnyEyeMeetTheBlocksInTheirOrder.
TEST_F(Perspective, AnEyeInsideTheVolumeKeepsThePathsInAgreement) {
  ThreePaths paths(*file_, setup("translucent"));
  const std::vector<CameraSpec> views = perspectiveViews(48, 90, 0);
  for (double distance : {0.0, 0.35, 0.8, 1.0, 1.2})
    for (size_t v : {0u, 5u, 10u, 13u}) {
      FrameOptions f;
      f.camera = views[v];
      f.camera.eyeDistance = distance;
      f.earlyTermination = distance < 0.5;
      SCOPED_TRACE(testing::Message() << "eye at " << distance << " radii");
      paths.expectAgree(f);
    }
  FrameOptions near, far;
  near.camera = far.camera = views[13];
  near.camera.eyeDistance = 0.35;
  EXPECT_GT(maxDifference(paths.rc.render(near), paths.rc.render(far)), 0.1f);
}

// That the grid of camera `c` is refused with a UsageError naming `flag`.
void expectGridRefused(const CameraSpec& c, const std::string& flag, const std::string& what) {
  try {
    makeViewGrid(c, {20, 20, 20}, glm::dvec3(1));
    ADD_FAILURE() << "accepted " << what;
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find(flag), std::string::npos) << e.what();
  }
}

TEST(PerspectiveFlags, AnEyeDistanceIsCheckedAndNeedsAPerspective) {
  CameraSpec c;
  c.width = c.height = 32;
  c.eyeDistance = 0.5;
  expectGridRefused(c, "--perspective", "a distance without --perspective");
  c.fieldOfViewDeg = 60;
  const double inf = std::numeric_limits<double>::infinity();
  for (double bad : {-0.1, 2e6, std::nan(""), inf}) {
    c.eyeDistance = bad;
    expectGridRefused(c, "--distance", "an eye distance of " + std::to_string(bad));
  }
  c.eyeDistance = 0;
  const ViewGrid g = makeViewGrid(c, {20, 20, 20}, glm::dvec3(1));
  EXPECT_NEAR(glm::length(g.eyeD - glm::dvec3(9.5)), 0.0, 1e-9);  // the centre
  EXPECT_EQ(g.kNear, 0);
  EXPECT_NEAR(g.firstStep, 1.0 / 3.0, 1e-12);  // the depth phase from the eye
}

TEST(PerspectiveFlags, AFieldOfViewOutsideZeroTo180IsRefusedNamingTheFlag) {
  const double inf = std::numeric_limits<double>::infinity();
  for (double bad : {-1.0, -1e-9, 180.0, 200.0, std::nan(""), inf, -inf}) {
    CameraSpec c;
    c.width = c.height = 32;
    c.fieldOfViewDeg = bad;
    expectGridRefused(c, "--perspective", "a field of view of " + std::to_string(bad));
  }
  CameraSpec ok;
  ok.fieldOfViewDeg = 179.9;
  EXPECT_NO_THROW(makeViewGrid(ok, {20, 20, 20}, glm::dvec3(1)));
}

TEST_F(Perspective, TheRendererRefusesABadFieldOfView) {
  Renderer rc(*file_, setup("surface"));
  FrameOptions f;
  f.camera.width = f.camera.height = 32;
  f.camera.fieldOfViewDeg = 180;
  EXPECT_THROW(rc.render(f), UsageError);
  f.camera.fieldOfViewDeg = std::nan("");
  EXPECT_THROW(rc.render(f), UsageError);
}

}  // namespace
}  // namespace octvol
