// Clipping planes: every raycasting path still takes the same samples, a plane on
// a voxel boundary cuts what --subvolume cuts, blocks wholly removed are not
// projected, texture mapping removes the same side, and the flags are checked.
#include "lib/view/clip_planes.h"

#include <gtest/gtest.h>

#include <vector>

#include "format/error.h"
#include "lib/build/builder.h"
#include "lib/rc/renderer.h"
#include "lib/render/render_args.h"
#include "lib/tm/tm_renderer.h"
#include "tests/memory_source.h"
#include "tests/scenes.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

using test::identical;
using test::maxDifference;

class ClipPlanes : public testing::Test {
 protected:
  void SetUp() override {
    const glm::u32vec3 d(40, 36, 30);
    voxels_ = test::blobs(d, 5, {.count = 6, .minRadius = 4, .slope = 1.5});
    test::MemorySource source(voxels_, d, VoxelType::kUInt8);
    source.mutableInfo().spacing = {1.0, 1.0, 1.5};
    BuildOptions opt;
    opt.brickLog2 = 3;
    const std::string path = dir_.file("blobs.octv");
    buildOctreeVolume(source, path, opt);
    file_ = format::OctvFile::open(path);
  }
  test::TempDir dir_;
  std::vector<uint8_t> voxels_;
  std::unique_ptr<format::OctvFile> file_;
};

// Two planes through the middle, one oblique: they cut blocks and rays everywhere.
std::vector<ClipPlane> cuttingPlanes() {
  return {{glm::dvec3(1, 0.3, -0.2), -19.0}, {glm::dvec3(0, 0, -1), 30.0}};
}

TEST_F(ClipPlanes, ThePathsStillAgree) {
  Renderer rc(*file_, test::surfaceSetup(RcMethod::kTemplate));
  Renderer brute(*file_, test::surfaceSetup(RcMethod::kBrute));
  Renderer ref(*file_, test::surfaceSetup(RcMethod::kReference));
  for (const CameraSpec& c : test::hardViews(40, 6)) {
    FrameOptions f;
    f.camera = c;
    const Image whole = rc.render(f);
    f.clip = cuttingPlanes();
    const Image a = rc.render(f);
    EXPECT_TRUE(identical(a, brute.render(f))) << test::describe(c);
    EXPECT_LE(maxDifference(a, ref.render(f)), 1.0f / 255.0f) << test::describe(c);
    EXPECT_GT(maxDifference(a, whole), 0.2f) << "the planes cut nothing? " << test::describe(c);
  }
}

// x >= 11.5 (world: spacing 1 on x) is what --subvolume 12,0,0:... keeps: the voxel
// boxes from x = 11.5 on.
TEST_F(ClipPlanes, APlaneOnAVoxelBoundaryCutsWhatTheSubvolumeCuts) {
  RenderSetup sub = test::surfaceSetup(RcMethod::kTemplate);
  sub.subvolumeLo = glm::ivec3(12, 0, 0);
  sub.subvolumeHi = glm::ivec3(40, 36, 30);
  Renderer clipped(*file_, test::surfaceSetup(RcMethod::kTemplate)), boxed(*file_, sub);
  for (const CameraSpec& c : test::hardViews(40)) {
    FrameOptions f;
    f.camera = c;
    const Image b = boxed.render(f);
    f.clip = {{glm::dvec3(1, 0, 0), -11.5}};
    EXPECT_LE(maxDifference(clipped.render(f), b), 1.0f / 255.0f) << test::describe(c);
  }
}

TEST_F(ClipPlanes, BlocksWhollyRemovedAreNotProjected) {
  Renderer rc(*file_, test::surfaceSetup(RcMethod::kTemplate));
  FrameOptions f;
  f.camera.width = f.camera.height = 48;
  FrameStats whole, half, none;
  const Image all = rc.render(f, &whole);
  f.clip = {{glm::dvec3(1, 0, 0), -20.0}};
  rc.render(f, &half);
  EXPECT_LT(half.blocksProjected, whole.blocksProjected * 3 / 4);
  // A plane that keeps all the volume changes nothing; one that keeps none draws nothing.
  f.clip = {{glm::dvec3(1, 0, 0), 100.0}};
  EXPECT_TRUE(identical(rc.render(f), all));
  f.clip = {{glm::dvec3(1, 0, 0), -100.0}};
  const Image empty = rc.render(f, &none);
  EXPECT_EQ(none.blocksProjected, 0u);
  EXPECT_EQ(maxDifference(empty, Image(48, 48)), 0.0f);
}

// Texture mapping discards the removed side's fragments: what it draws where rc
// drew nothing (behind the planes) stays empty, and a plane keeping the whole volume
// changes no pixel.
TEST_F(ClipPlanes, TextureMappingRemovesTheSameSide) {
  TmSetup s;
  s.transferFunction = TransferFunction::preset("surface", 0, 255);
  TmRenderer tm(*file_, s);
  Renderer rc(*file_, test::surfaceSetup(RcMethod::kTemplate));
  for (const CameraSpec& c : test::hardViews(40)) {
    FrameOptions f;
    f.camera = c;
    const Image whole = tm.render(f);
    f.clip = {{glm::dvec3(1, 0, 0), 100.0}};
    EXPECT_TRUE(identical(tm.render(f), whole)) << test::describe(c);
    // Pixels tm draws (alpha > 0.1) where rc draws nothing: without planes, the
    // silhouette's fringe that tm's classified textures spread; with them, no more
    // than that fringe and the cut's edge.
    auto onlyTm = [](const Image& t, const Image& r) {
      int n = 0;
      for (uint32_t y = 0; y < t.height(); ++y)
        for (uint32_t x = 0; x < t.width(); ++x)
          if (t.pixel(x, y)[3] > 0.1f && r.pixel(x, y)[3] == 0.0f) ++n;
      return n;
    };
    FrameOptions plain;
    plain.camera = c;
    const int fringe = onlyTm(whole, rc.render(plain));
    f.clip = cuttingPlanes();
    const Image a = tm.render(f), b = rc.render(f);
    EXPECT_LE(onlyTm(a, b), fringe + 8) << test::describe(c);
    EXPECT_GT(maxDifference(a, whole), 0.2f) << test::describe(c);
  }
}

TEST(ClipPlaneFlags, AreParsedAndChecked) {
  const ClipPlane p = parseClipPlane("1,0,0,-5");
  EXPECT_EQ(p.normal, glm::dvec3(1, 0, 0));
  EXPECT_EQ(p.offset, -5.0);
  for (const char* bad : {"1,0,0", "0,0,0,1", "1,0,nan,0", "a,b,c,d", "1,0,0,0,0"})
    EXPECT_THROW(parseClipPlane(bad), UsageError) << bad;
  RenderArgs a;
  a.clip = std::vector<std::string>(7, "1,0,0,0");
  EXPECT_THROW(optionsFromArgs(a), UsageError) << "at most 6 planes";
  a.clip.resize(2);
  EXPECT_EQ(optionsFromArgs(a).frame.clip.size(), 2u);
}

}  // namespace
}  // namespace octvol
