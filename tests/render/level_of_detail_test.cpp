// Levels of detail: a level of the pyramid is drawn as a volume (rc and rc-brute
// bit-identical, rc within 1/255 of the reference, on the hard views), in the same
// place as level 0 (the same object, a coarser picture), at the level the rule picks.
#include "lib/render/level_of_detail.h"

#include <gtest/gtest.h>

#include <cmath>

#include "format/error.h"
#include "format/reader.h"
#include "lib/build/builder.h"
#include "lib/image/metrics.h"
#include "lib/rc/renderer.h"
#include "tests/memory_source.h"
#include "tests/scenes.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

class LevelOfDetail : public testing::Test {
 protected:
  void build(const std::vector<uint8_t>& voxels, const glm::u32vec3& d) {
    test::MemorySource src(voxels, d, VoxelType::kUInt8);
    BuildOptions opt;
    opt.ranges = {parseRangeSpec("vis=40:255")};
    opt.overwrite = true;
    buildOctreeVolume(src, dir_.file("v.octv"), opt);
    file_ = format::OctvFile::open(dir_.file("v.octv"));
  }
  test::TempDir dir_;
  std::unique_ptr<format::OctvFile> file_;
};

// A ball off the volume's centre, so that a level drawn shifted or scaled shows.
std::vector<uint8_t> ball(const glm::u32vec3& d, const glm::dvec3& centre, double radius) {
  std::vector<uint8_t> v(size_t(d.x) * d.y * d.z);
  for (uint32_t z = 0; z < d.z; ++z)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t x = 0; x < d.x; ++x) {
        const double r = glm::length(glm::dvec3(x, y, z) - centre);
        v[x + size_t(d.x) * (y + size_t(d.y) * z)] =
            uint8_t(std::clamp(128 + 12 * (radius - r), 0.0, 255.0));
      }
  return v;
}

glm::dvec2 alphaCentroid(const Image& im) {
  double sum = 0;
  glm::dvec2 c(0);
  for (uint32_t y = 0; y < im.height(); ++y)
    for (uint32_t x = 0; x < im.width(); ++x) {
      const double a = im.data()[(size_t(y) * im.width() + x) * 4 + 3];
      sum += a;
      c += a * glm::dvec2(x, y);
    }
  return c / sum;
}

TEST_F(LevelOfDetail, EveryLevelKeepsThePathsInAgreement) {
  const glm::u32vec3 d(90, 76, 100);
  build(test::blobs(d, 3, {.count = 6, .minRadius = 6, .slope = 1.5}), d);
  ASSERT_EQ(file_->levelCount(), 3);
  for (int k = 1; k < file_->levelCount(); ++k) {
    SCOPED_TRACE(testing::Message() << "level " << k);
    const format::OctvFile& level = file_->levelOf(k);
    Renderer rc(level, test::surfaceSetup(RcMethod::kTemplate)),
        brute(level, test::surfaceSetup(RcMethod::kBrute)),
        ref(level, test::surfaceSetup(RcMethod::kReference));
    int drawn = 0;
    for (const CameraSpec& c : test::hardViews(64, 4)) {
      SCOPED_TRACE(test::describe(c));
      FrameOptions f;
      f.camera = c;
      const Image a = rc.render(f);
      EXPECT_TRUE(test::identical(a, brute.render(f)));
      EXPECT_LE(test::maxDifference(a, ref.render(f)), 1.0f / 255.0f);
      drawn += alphaCentroid(a).x == alphaCentroid(a).x;  // not NaN: something is drawn
    }
    EXPECT_GT(drawn, 10);
  }
}

TEST_F(LevelOfDetail, ACoarserLevelDrawsTheSameObjectInTheSamePlace) {
  const glm::u32vec3 d(96, 80, 72);
  build(ball(d, {30, 50, 40}, 16), d);
  ASSERT_EQ(file_->levelCount(), 3);
  for (const CameraSpec& c : test::hardViews(96, 3)) {
    SCOPED_TRACE(test::describe(c));
    FrameOptions f;
    f.camera = c;
    const Image full = Renderer(*file_, test::surfaceSetup(RcMethod::kTemplate)).render(f);
    const glm::dvec2 at = alphaCentroid(full);
    if (!(at.x == at.x)) continue;  // the ball is outside this view
    for (int k = 1; k < file_->levelCount(); ++k) {
      SCOPED_TRACE(testing::Message() << "level " << k);
      const Image coarse =
          Renderer(file_->levelOf(k), test::surfaceSetup(RcMethod::kTemplate)).render(f);
      const ImageDifference diff = compareImages(coarse, full);
      EXPECT_LT(diff.rmse, k == 1 ? 0.03 : 0.06);
      // A shift of a level's voxel centres by a fraction of a voxel would show here.
      const glm::dvec2 shift = alphaCentroid(coarse) - at;
      EXPECT_LT(glm::length(shift), 0.15 * c.zoom) << shift.x << "," << shift.y;
    }
  }
}

TEST_F(LevelOfDetail, AutoPicksTheCoarsestLevelNoLargerThanAPixel) {
  const glm::u32vec3 d(128, 128, 128);
  build(ball(d, {60, 64, 70}, 30), d);
  ASSERT_EQ(file_->levelCount(), 3);
  CameraSpec c;
  // The bounding sphere's diameter (128 sqrt 3 = 221.7 voxels) fits the image.
  const auto choose = [&](uint32_t size, double bias = 1.0, double zoom = 1.0) {
    c.width = c.height = size;
    c.zoom = zoom;
    LodRequest r;
    r.bias = bias;
    return chooseLevel(*file_, c, r);
  };
  EXPECT_EQ(choose(256).level, 0) << "a voxel is 1.15 pixels";
  EXPECT_EQ(choose(200).level, 0) << "0.90 pixels, level 1's 1.80";
  EXPECT_EQ(choose(100).level, 1) << "level 1's voxel is 0.90 pixels";
  EXPECT_EQ(choose(50).level, 2) << "coarser than level 2 there is none";
  EXPECT_EQ(choose(16).level, 2);
  EXPECT_EQ(choose(100, 2.0).level, 2) << "bias 2: up to two pixels";
  EXPECT_EQ(choose(100, 0.5).level, 0);
  EXPECT_EQ(choose(50, 1.0, 2.0).level, 1) << "zoom 2 doubles the voxel's size";
  EXPECT_NEAR(choose(100).voxelPixels, 2 * 100 / (128 * std::sqrt(3.0)), 1e-9);
  LodRequest fixed;
  fixed.level = 2;
  EXPECT_EQ(chooseLevel(*file_, c, fixed).level, 2);
  fixed.level = 3;
  EXPECT_THROW(chooseLevel(*file_, c, fixed), UsageError);
  LodRequest bad;
  bad.bias = 0;
  EXPECT_THROW(chooseLevel(*file_, c, bad), UsageError);
  // Anisotropic voxels count by their longest side: spacing 1,1,3 makes level 0's
  // voxel 3 units long, so at 100 pixels no coarser level is small enough.
  test::setSpacing(dir_.file("v.octv"), {1, 1, 3});
  file_ = format::OctvFile::open(dir_.file("v.octv"));
  EXPECT_EQ(choose(100).level, 0);
}

TEST_F(LevelOfDetail, ASubvolumeWidensToTheLevelsVoxelsThatMeetIt) {
  const glm::u32vec3 d(96, 80, 72);
  build(ball(d, {30, 50, 40}, 16), d);
  RenderSetup s = test::surfaceSetup(RcMethod::kTemplate);
  s.subvolumeLo = glm::ivec3(3, 0, 5);
  s.subvolumeHi = glm::ivec3(10, 80, 17);
  const RenderSetup one = setupForLevel(*file_, s, 1);
  EXPECT_EQ(*one.subvolumeLo, glm::ivec3(1, 0, 2));
  EXPECT_EQ(*one.subvolumeHi, glm::ivec3(5, 40, 9));
  const RenderSetup two = setupForLevel(*file_, s, 2);
  EXPECT_EQ(*two.subvolumeLo, glm::ivec3(0, 0, 1));
  EXPECT_EQ(*two.subvolumeHi, glm::ivec3(3, 20, 5));
  // Checked against level 0, as a level-0 renderer checks it.
  s.subvolumeLo = glm::ivec3(200, 0, 0);
  s.subvolumeHi = glm::ivec3(300, 10, 10);
  EXPECT_THROW(setupForLevel(*file_, s, 1), UsageError);
}

TEST(LevelGrid, SamplesStayWhereLevelZerosLieInTheWorld) {
  CameraSpec c;
  c.width = 40;
  c.height = 30;
  c.direction = glm::dvec3(0.3, -0.8, 0.5);
  c.step = 0.5;
  const ViewGrid g0 = makeViewGrid(c, {50, 40, 30}, {1, 1, 1});
  for (int level : {1, 2, 3}) {
    const ViewGrid g = levelGrid(g0, level);
    const double s = double(1 << level);
    EXPECT_DOUBLE_EQ(g.pixelsPerVoxel, g0.pixelsPerVoxel * s);
    EXPECT_FLOAT_EQ(g.stepWorld, g0.stepWorld * float(s));
    EXPECT_LE(g.kNear * s, g0.kNear + 2 * s) << "the depth range still spans the volume";
    for (int j : {0, 29})
      for (int i : {0, 17, 39})
        for (int k : {-3, 0, 5}) {
          // Level-0 position of the level's sample: v0 = s v + (s - 1) / 2.
          const glm::dvec3 there = glm::dvec3(g.volumeFromGrid(i, j, k)) * s + 0.5 * (s - 1);
          const glm::dvec3 here(g0.volumeFromGrid(i, j, int(k * s)));
          EXPECT_LT(glm::length(there - here), 1e-3) << level << " " << i << " " << j << " " << k;
        }
  }
  EXPECT_EQ(levelGrid(g0, 0).base, g0.base);
}

}  // namespace
}  // namespace octvol
