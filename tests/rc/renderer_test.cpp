// The three raycasting paths take the same samples: rc and rc-brute give
// bit-identical images, rc and the full-volume reference agree within 1/255, on
// random views and on the views where templates are known to be fragile.
#include "lib/rc/renderer.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <functional>
#include <random>

#include "format/brick_codec.h"
#include "format/error.h"
#include "format/reader.h"
#include "lib/blocks/block_order.h"
#include "lib/build/builder.h"
#include "lib/image/metrics.h"
#include "lib/rc/rc_template.h"
#include "tests/memory_source.h"
#include "tests/scenes.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

// A few soft blobs and a thin tube: surfaces at many orientations, empty space.
std::vector<uint8_t> scene(const glm::u32vec3& d, uint64_t seed) {
  std::vector<uint8_t> v = test::blobs(d, seed, {.count = 4, .minRadius = 3, .slope = 1.5});
  for (uint32_t z = 0; z < d.z; ++z) v[d.x / 2 + size_t(d.x) * (d.y / 3 + size_t(d.y) * z)] = 200;
  return v;
}

using test::identical;
using test::maxDifference;

// The hard views, plus 12 random ones.
std::vector<CameraSpec> hardViews(uint32_t size) { return test::hardViews(size, 12); }

class RendererTest : public testing::Test {
 protected:
  void build(const glm::u32vec3& d, uint64_t seed, const glm::dvec3& spacing = glm::dvec3(1),
             int brickLog2 = 5) {
    dims_ = d;
    voxels_ = scene(d, seed);
    test::MemorySource src(voxels_, d, VoxelType::kUInt8);
    BuildOptions opt;
    opt.brickLog2 = brickLog2;
    opt.ranges = {parseRangeSpec("vis=40:255")};
    path_ = dir_.file("scene.octv");
    opt.overwrite = true;
    buildOctreeVolume(src, path_, opt);
    if (spacing != glm::dvec3(1)) test::setSpacing(path_, spacing);
    file_ = format::OctvFile::open(path_);
  }
  // Renders every hard view with rc, rc-brute and the reference from `s` (method
  // ignored), with `tweak` applied to each frame: rc must equal rc-brute bit for
  // bit and stay within 1/255 of the reference.
  void expectPathsAgree(RenderSetup s, uint32_t size,
                        const std::function<void(FrameOptions&)>& tweak) {
    s.method = RcMethod::kTemplate;
    Renderer rc(*file_, s);
    s.method = RcMethod::kBrute;
    Renderer brute(*file_, s);
    s.method = RcMethod::kReference;
    Renderer ref(*file_, s);
    for (const CameraSpec& c : hardViews(size)) {
      FrameOptions f;
      f.camera = c;
      tweak(f);
      const Image a = rc.render(f);
      EXPECT_TRUE(identical(a, brute.render(f)));
      EXPECT_LE(maxDifference(a, ref.render(f)), 1.0f / 255.0f);
    }
  }
  RenderSetup setup(RcMethod m) const { return test::surfaceSetup(m); }

  test::TempDir dir_;
  glm::u32vec3 dims_{0};
  std::vector<uint8_t> voxels_;
  std::string path_;
  std::unique_ptr<format::OctvFile> file_;
};

float coverage(const Image& a) {
  size_t n = 0;
  for (size_t i = 3; i < a.data().size(); i += 4) n += a.data()[i] > 0.01f;
  return float(n) / float(a.width() * a.height());
}

TEST_F(RendererTest, TemplatesAndBruteForceAreBitIdentical) {
  build({45, 38, 52}, 1);
  Renderer rc(*file_, setup(RcMethod::kTemplate)), brute(*file_, setup(RcMethod::kBrute));
  int drawn = 0;
  for (const CameraSpec& c : hardViews(96)) {
    FrameOptions f;
    f.camera = c;
    const Image a = rc.render(f), b = brute.render(f);
    EXPECT_TRUE(identical(a, b)) << "direction " << c.direction->x << "," << c.direction->y << ","
                                 << c.direction->z << " zoom " << c.zoom << ": max diff "
                                 << maxDifference(a, b);
    drawn += coverage(a) > 0.01f;
  }
  EXPECT_GT(drawn, 15) << "most views should show something";
}

TEST_F(RendererTest, TemplatesMatchTheReferenceWithin1Over255) {
  build({40, 44, 36}, 2);
  Renderer rc(*file_, setup(RcMethod::kTemplate)), ref(*file_, setup(RcMethod::kReference));
  for (const CameraSpec& c : hardViews(80)) {
    FrameOptions f;
    f.camera = c;
    EXPECT_LE(maxDifference(rc.render(f), ref.render(f)), 1.0f / 255.0f)
        << "direction " << c.direction->x << "," << c.direction->y << "," << c.direction->z;
  }
}

TEST_F(RendererTest, NonCubicAnisotropicAndHalfSteps) {
  build({70, 12, 33}, 3, glm::dvec3(0.8, 1.0, 2.5));
  expectPathsAgree(setup(RcMethod::kTemplate), 72, [](FrameOptions& f) { f.camera.step = 0.5; });
}

// A frame loads only the bricks of the blocks whose footprint meets the image; a
// later frame loads what it adds, and the images are those of a renderer that
// loaded everything first.
TEST_F(RendererTest, LoadsOnlyTheBricksAFrameNeeds) {
  build({64, 64, 64}, 9, glm::dvec3(1), 3);  // 8^3 bricks: 512 of them
  Renderer lazy(*file_, setup(RcMethod::kTemplate));
  FrameOptions zoomed;
  zoomed.camera.width = zoomed.camera.height = 64;
  zoomed.camera.zoom = 4;
  zoomed.camera.pan = {12, -6};
  FrameStats a, b;
  const Image first = lazy.render(zoomed, &a);
  FrameOptions whole = zoomed;
  whole.camera.zoom = 1;
  whole.camera.pan = {0, 0};
  lazy.render(whole, &b);
  const uint64_t all = lazy.setupStats().cache.bricksLoaded;
  EXPECT_GT(a.cache.bricksLoaded, 0u);
  EXPECT_LT(a.cache.bricksLoaded, all / 2)
      << "a quarter of the view should need a fraction of the bricks";
  EXPECT_GT(b.cache.bricksLoaded, 0u);
  EXPECT_EQ(a.cache.bricksLoaded + b.cache.bricksLoaded, all);
  EXPECT_EQ(lazy.setupStats().cache.bricksEvicted, 0u);
  EXPECT_EQ(lazy.setupStats().cache.bricksResident, all);
  EXPECT_LT(a.cache.bytesDecompressed, lazy.setupStats().cache.bytesDecompressed);
  FrameStats again;
  EXPECT_TRUE(identical(lazy.render(zoomed, &again), first));
  EXPECT_EQ(again.cache.bricksLoaded, 0u);
  EXPECT_EQ(again.cache.bricksDecompressed, 0u);
  Renderer fresh(*file_, setup(RcMethod::kTemplate));
  fresh.render(whole);
  EXPECT_TRUE(identical(fresh.render(zoomed), first));
}

// The budget decides what stays resident, never what a pixel gets: with room for
// almost nothing (every brick loaded, used and evicted again, over and over) every
// path draws the image it draws with everything resident, bit for bit, on every
// hard view, shaded and not, across the frames of one run.
TEST_F(RendererTest, ImageDoesNotDependOnTheMemoryBudget) {
  build({56, 40, 48}, 21, glm::dvec3(1), 3);
  for (RcMethod m : {RcMethod::kTemplate, RcMethod::kBrute, RcMethod::kReference}) {
    RenderSetup big = setup(m), tiny = setup(m);
    tiny.memoryBudget = 1;
    Renderer a(*file_, big), b(*file_, tiny);
    uint64_t evicted = 0;
    for (const CameraSpec& c : hardViews(40)) {
      for (bool shading : {true, false}) {
        FrameOptions f;
        f.camera = c;
        f.shading = shading;
        FrameStats sb;
        ASSERT_TRUE(identical(a.render(f), b.render(f, &sb)))
            << rcMethodName(m) << (shading ? " shaded" : " unshaded") << " direction "
            << c.direction->x << "," << c.direction->y << "," << c.direction->z;
        evicted += sb.cache.bricksEvicted;
      }
    }
    EXPECT_GT(evicted, 100u) << rcMethodName(m) << ": the tiny budget should evict all along";
    EXPECT_EQ(a.setupStats().cache.bricksEvicted, 0u);
  }
}

// The brick size changes which brick serves a sample and how blocks are split, not
// the samples nor their data: files of 8^3, 16^3 and 32^3 bricks render the same.
TEST_F(RendererTest, ImageDoesNotDependOnTheBrickSize) {
  std::vector<std::vector<Image>> images;
  for (int log2 : {5, 4, 3}) {
    file_.reset();
    build({61, 45, 38}, 4, glm::dvec3(1), log2);
    std::vector<Image> these;
    for (RcMethod m : {RcMethod::kTemplate, RcMethod::kReference}) {
      Renderer r(*file_, setup(m));
      for (const CameraSpec& c : hardViews(48)) {
        FrameOptions f;
        f.camera = c;
        these.push_back(r.render(f));
      }
    }
    images.push_back(std::move(these));
  }
  for (size_t k = 1; k < images.size(); ++k)
    for (size_t i = 0; i < images[0].size(); ++i)
      ASSERT_TRUE(identical(images[0][i], images[k][i]))
          << "view " << i << ": bricks of " << (32 >> k) << "^3 against 32^3";
}

TEST_F(RendererTest, SameImageOnAnyThreadCount) {
  build({48, 48, 48}, 4);
  Renderer rc(*file_, setup(RcMethod::kTemplate));
  FrameOptions f;
  f.camera.width = f.camera.height = 160;
  f.camera.azimuthDeg = 37;
  Image one, two;
  {
    tbb::global_control g(tbb::global_control::max_allowed_parallelism, 1);
    one = rc.render(f);
  }
  {
    tbb::global_control g(tbb::global_control::max_allowed_parallelism, 2);
    two = rc.render(f);
  }
  EXPECT_TRUE(identical(one, two));
  EXPECT_TRUE(identical(rc.render(f), two)) << "not repeatable";
}

TEST_F(RendererTest, EarlyTerminationSkipsWorkNotPixels) {
  build({48, 48, 48}, 5);
  Renderer rc(*file_, setup(RcMethod::kTemplate));
  FrameOptions on, off;
  on.camera.width = on.camera.height = off.camera.width = off.camera.height = 128;
  off.earlyTermination = false;
  FrameStats a, b;
  const Image ia = rc.render(on, &a), ib = rc.render(off, &b);
  EXPECT_LT(a.samples, b.samples);
  EXPECT_LE(maxDifference(ia, ib), 1.0f / 255.0f);  // rays stop with under 1/512 left
}

TEST_F(RendererTest, SubvolumeProjectsOnlyItsBlocks) {
  build({48, 48, 48}, 6);
  RenderSetup s = setup(RcMethod::kTemplate);
  s.subvolumeLo = glm::ivec3(0, 0, 0);
  s.subvolumeHi = glm::ivec3(24, 48, 48);
  Renderer half(*file_, s), whole(*file_, setup(RcMethod::kTemplate));
  EXPECT_LT(half.setupStats().blocks, whole.setupStats().blocks);
  s.method = RcMethod::kReference;
  Renderer ref(*file_, s);
  FrameOptions f;
  f.camera.width = f.camera.height = 96;
  EXPECT_LE(maxDifference(half.render(f), ref.render(f)), 1.0f / 255.0f);
}

TEST_F(RendererTest, UnknownSelectionIsAnError) {
  build({20, 20, 20}, 7);
  RenderSetup s = setup(RcMethod::kTemplate);
  s.selection = "nope";
  try {
    Renderer r(*file_, s);
    FAIL() << "accepted a missing selection";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("vis"), std::string::npos) << e.what();
  }
}

TEST_F(RendererTest, DerivedSelectionWhenNoneCovers) {
  build({40, 40, 40}, 8);
  RenderSetup s = setup(RcMethod::kTemplate);
  s.transferFunction = TransferFunction::preset("ramp", 0, 255);  // support from 0: none covers
  Renderer r(*file_, s);
  EXPECT_NE(r.setupStats().selectionNote.find("derived"), std::string::npos);
  // Every leaf qualifies: whole octants are merged up to the brick size (32^3), and
  // the blocks still cover the 5^3 leaves exactly once.
  const ChosenSelection c = chooseSelection(*file_, "", 0, 255);
  uint64_t covered = 0;
  bool merged = false;
  for (const format::BlockRecord& b : c.blocks) {
    covered += uint64_t(1) << (3 * b.log2Size);
    merged |= b.log2Size == 5;
    EXPECT_LE(b.log2Size, 5);
  }
  EXPECT_TRUE(merged);
  EXPECT_LT(c.blocks.size(), 125u);
  EXPECT_EQ(covered, 125u * 512u);
  s.method = RcMethod::kReference;
  Renderer ref(*file_, s);
  FrameOptions f;
  f.camera.width = f.camera.height = 64;
  f.shading = false;
  EXPECT_LE(maxDifference(r.render(f), ref.render(f)), 1.0f / 255.0f);
}

TEST_F(RendererTest, MaximumIntensityProjectionAgrees) {
  build({40, 40, 40}, 9);
  RenderSetup s = setup(RcMethod::kTemplate);
  s.transferFunction = TransferFunction::preset("ramp", 40, 255);  // the stored range
  expectPathsAgree(s, 64, [](FrameOptions& f) { f.mip = true; });
}

// Shaded by the frame's table over normals (the default) or exactly, the three paths
// take and shade the same samples; the two evaluations differ, by at most the
// table's error (lib/shade/frame_shading.h), here through compositing and depth cueing.
TEST_F(RendererTest, EveryPathShadesByTheSameTableOrExactly) {
  build({44, 40, 38}, 4, glm::dvec3(1.0, 0.7, 1.6));
  EXPECT_FALSE(FrameOptions{}.exactShading) << "the table is the default";
  for (bool exact : {false, true})
    expectPathsAgree(setup(RcMethod::kTemplate), 80, [exact](FrameOptions& f) {
      f.exactShading = exact;
      f.lighting.depthCue = 0.3f;
    });
  Renderer rc(*file_, setup(RcMethod::kTemplate));
  float worst = 0;
  for (const CameraSpec& c : hardViews(80)) {
    FrameOptions f;
    f.camera = c;
    const Image table = rc.render(f);
    f.exactShading = true;
    worst = std::max(worst, maxDifference(table, rc.render(f)));
  }
  std::printf("rc shaded by the table vs exactly: max difference %.2e\n", double(worst));
  EXPECT_GT(worst, 0.0f);
  EXPECT_LE(worst, 1.0f / 255.0f);
}

TEST_F(RendererTest, ReusedImageGivesTheSameFrame) {
  build({30, 30, 30}, 10);
  Renderer rc(*file_, setup(RcMethod::kTemplate));
  FrameOptions f;
  f.camera.width = f.camera.height = 70;
  Image reused;
  rc.render(f, reused);
  f.camera.azimuthDeg = 100;
  const Image fresh = rc.render(f);
  rc.render(f, reused);
  EXPECT_TRUE(identical(fresh, reused));
}

// A ramp over the value range is visible everywhere but at its lowest value, the
// background: rays skip the cells and regions of background (they are flagged though
// the value lies in the support) and the images still agree with the reference,
// which flags nothing; at half steps too, where a region holds more samples.
TEST_F(RendererTest, RampBackgroundSkippedWithoutChangingAPixel) {
  build({45, 38, 52}, 10);
  RenderSetup s = setup(RcMethod::kTemplate);
  s.transferFunction = TransferFunction::preset("ramp", 0, 255);
  Renderer rc(*file_, s);
  s.method = RcMethod::kReference;
  Renderer ref(*file_, s);
  FrameOptions f;
  f.camera.width = f.camera.height = 96;
  FrameStats skipped, all;
  EXPECT_LE(maxDifference(rc.render(f, &skipped), ref.render(f, &all)), 1.0f / 255.0f);
  EXPECT_LT(skipped.samples, all.samples * 3 / 4) << "the background should be skipped";
  expectPathsAgree(s, 80, [](FrameOptions& fr) { fr.camera.step = 0.5; });
}

// Rays sparser than pixels: every path casts the same sparse rays and refines the
// same pixels, so rc and rc-brute stay bit-identical; without refinement each pixel
// is a blend of rays that agree with the reference's within 1/255, so the blend does.
TEST_F(RendererTest, SparseRaysKeepThePathsInAgreement) {
  build({45, 38, 52}, 6);
  Renderer rc(*file_, setup(RcMethod::kTemplate)), brute(*file_, setup(RcMethod::kBrute)),
      ref(*file_, setup(RcMethod::kReference));
  for (const CameraSpec& c : hardViews(150)) {
    FrameOptions f;
    f.camera = c;
    f.rays.spacing = 2.5;
    FrameStats st;
    const Image a = rc.render(f, &st);
    EXPECT_GT(st.sparseRays, 0u);
    EXPECT_TRUE(identical(a, brute.render(f)));
    f.rays.refine = 1e30f;
    EXPECT_LE(maxDifference(rc.render(f), ref.render(f)), 1.0f / 255.0f + 1e-6f);
  }
}

// auto spacing is the projected voxel: where a pixel is larger than a voxel it casts
// one ray per pixel, and the image is that of spacing 1.
TEST_F(RendererTest, SparseRaysAutoIsOneRayPerPixelWherePixelsExceedVoxels) {
  build({48, 48, 48}, 7);
  Renderer rc(*file_, setup(RcMethod::kTemplate));
  FrameOptions exact, autoRays;
  exact.camera.width = exact.camera.height = 60;  // 48 sqrt(3) voxels over 60 pixels
  autoRays = exact;
  autoRays.rays.spacing = 0;
  FrameStats st;
  const Image a = rc.render(autoRays, &st);
  EXPECT_EQ(st.raySpacing, 1.0);
  EXPECT_EQ(st.sparseRays, 0u);
  EXPECT_EQ(st.pixelRays, 60u * 60u);
  EXPECT_TRUE(identical(a, rc.render(exact)));
}

// Where pixels are smaller than voxels, auto casts about one ray per projected voxel;
// refinement casts more where rays disagree and brings the image closer to one ray
// per pixel. Neither depends on the thread count or the memory budget.
TEST_F(RendererTest, SparseRaysCastFewerRaysAndRefineWhereTheyDisagree) {
  build({48, 48, 48}, 8);
  Renderer rc(*file_, setup(RcMethod::kTemplate));
  RenderSetup tiny = setup(RcMethod::kTemplate);
  tiny.memoryBudget = 1;
  Renderer small(*file_, tiny);
  FrameOptions f;
  f.camera.width = f.camera.height = 250;  // about 3 pixels a voxel
  f.camera.azimuthDeg = 23;
  const Image exact = rc.render(f);
  f.rays.spacing = 0;
  f.rays.refine = 1e30f;
  FrameStats coarse, refined;
  const Image blended = rc.render(f, &coarse);
  f.rays.refine = 2.0f / 255.0f;
  const Image sharp = rc.render(f, &refined);
  EXPECT_GT(coarse.raySpacing, 2.5);
  EXPECT_LT(coarse.raySpacing, 3.5);
  EXPECT_EQ(coarse.pixelRays, 0u);
  EXPECT_LT(coarse.sparseRays, 250u * 250u / 6);
  EXPECT_GT(refined.pixelRays, 0u);
  EXPECT_LT(refined.pixelRays, 250u * 250u / 2);
  const ImageDifference b = compareImages(blended, exact), s = compareImages(sharp, exact);
  EXPECT_LT(s.rmse, b.rmse);
  EXPECT_LT(s.rmse, 0.01);
  EXPECT_LT(b.rmse, 0.05);
  EXPECT_TRUE(identical(sharp, small.render(f))) << "depends on the memory budget";
  {
    tbb::global_control g(tbb::global_control::max_allowed_parallelism, 1);
    EXPECT_TRUE(identical(sharp, rc.render(f))) << "depends on the thread count";
  }
}

TEST_F(RendererTest, SparseRaysRefuseBadSettings) {
  build({20, 20, 20}, 9);
  Renderer rc(*file_, setup(RcMethod::kTemplate));
  FrameOptions f;
  f.camera.width = f.camera.height = 32;
  f.rays.spacing = -1;
  EXPECT_THROW(rc.render(f), UsageError);
  f.rays.spacing = std::nan("");
  EXPECT_THROW(rc.render(f), UsageError);
  f.rays.spacing = 2;
  f.rays.refine = -0.5f;
  EXPECT_THROW(rc.render(f), UsageError);
}

TEST(BlockOrder, FrontToBackIsAVisibilityOrder) {
  // Every block appears once, and no block comes after one it lies in front of
  // (for a parallel view, block A is in front of B when A's box is entirely on the
  // viewer's side along every axis where they are separated).
  std::vector<format::BlockRecord> blocks;
  for (uint32_t z = 0; z < 4; ++z)
    for (uint32_t y = 0; y < 4; ++y)
      for (uint32_t x = 0; x < 4; ++x) blocks.push_back({x * 4, y * 4, z * 4, 2, {}});
  auto key = [](const format::BlockRecord& b) {
    uint64_t k = 0;
    for (int i = 0; i < 10; ++i)
      k |= uint64_t(b.x >> i & 1) << (3 * i) | uint64_t(b.y >> i & 1) << (3 * i + 1) |
           uint64_t(b.z >> i & 1) << (3 * i + 2);
    return k;
  };
  std::sort(blocks.begin(), blocks.end(), [&](auto& a, auto& b) { return key(a) < key(b); });
  for (const glm::dvec3 d : {glm::dvec3(1, 2, 3), glm::dvec3(-1, 0.5, -2), glm::dvec3(0, 0, -1)}) {
    const auto order = frontToBack(blocks, 4, RaySource{d, std::nullopt});
    ASSERT_EQ(order.size(), blocks.size());
    for (size_t i = 0; i < order.size(); ++i)
      for (size_t j = i + 1; j < order.size(); ++j) {
        const auto& a = blocks[order[i]];
        const auto& b = blocks[order[j]];
        // b must not lie wholly in front of a along the view direction in one axis
        // while level in the others.
        const glm::dvec3 delta = glm::dvec3(b.x, b.y, b.z) - glm::dvec3(a.x, a.y, a.z);
        const double along = delta.x * d.x + delta.y * d.y + delta.z * d.z;
        const bool sameLine = (delta.x == 0) + (delta.y == 0) + (delta.z == 0) == 2;
        if (sameLine) {
          EXPECT_GE(along, 0) << "block " << j << " drawn after one behind it";
        }
      }
  }
}

}  // namespace
}  // namespace octvol

namespace octvol {
namespace {

// The same guarantees on a real scan: VolPack's brainsmall (128x128x84 uint8).
TEST(RendererRealVolume, BrainsmallPathsAgree) {
  const std::string den = "/usr/share/doc/libvolpack1-dev/examples/brainsmall.den";
  if (!std::filesystem::exists(den)) GTEST_SKIP() << den << " is not installed";
  test::TempDir dir;
  RawParams raw;
  raw.dims = {128, 128, 84};
  raw.headerBytes = 62;
  auto src = openVolume(den, &raw);
  BuildOptions opt;
  opt.ranges = {parseRangeSpec("head=60:255")};
  buildOctreeVolume(*src, dir.file("b.octv"), opt);
  auto file = format::OctvFile::open(dir.file("b.octv"));
  for (const char* preset : {"surface", "translucent"}) {
    SCOPED_TRACE(preset);
    RenderSetup s;
    s.transferFunction = TransferFunction::preset(preset, 0, 255);
    s.method = RcMethod::kTemplate;
    Renderer rc(*file, s);
    s.method = RcMethod::kBrute;
    Renderer brute(*file, s);
    s.method = RcMethod::kReference;
    Renderer ref(*file, s);
    for (double az : {0.0, 45.0, 90.0, 200.0}) {
      FrameOptions f;
      f.camera.width = f.camera.height = 96;
      f.camera.azimuthDeg = az;
      const Image a = rc.render(f);
      EXPECT_TRUE(identical(a, brute.render(f))) << "azimuth " << az;
      EXPECT_LE(maxDifference(a, ref.render(f)), 1.0f / 255.0f) << "azimuth " << az;
      EXPECT_GT(coverage(a), 0.05f);
    }
  }
}

// Counting a frame's tiles for a progress display changes no pixel, on every path,
// with sparse rays and their refinement pass, and for MIP; the count reaches its
// total, which covers every pass.
TEST_F(RendererTest, CountingProgressChangesNothingAndReachesTheTotal) {
  build({45, 38, 52}, 3);
  const auto variants = std::vector<std::function<void(FrameOptions&)>>{
      [](FrameOptions&) {},
      [](FrameOptions& f) { f.rays.spacing = 3; },  // sparse rays, then pixels cast again
      [](FrameOptions& f) { f.mip = true; },
  };
  for (RcMethod m : {RcMethod::kTemplate, RcMethod::kBrute, RcMethod::kReference}) {
    Renderer r(*file_, setup(m));
    for (size_t v = 0; v < variants.size(); ++v) {
      SCOPED_TRACE(std::string(rcMethodName(m)) + " variant " + std::to_string(v));
      FrameOptions f;
      f.camera.width = 100;  // tiles of 32: 4 x 3, the last row and column partial
      f.camera.height = 70;
      f.camera.azimuthDeg = 40;
      variants[v](f);
      Image counted, plain;
      WorkCounter work;
      work.start(999);  // an earlier frame's count: the frame starts its own
      r.render(f, counted, nullptr, &work);
      r.render(f, plain);
      EXPECT_TRUE(identical(counted, plain));
      const uint64_t tiles = 12 + (v == 1 ? 2 : 0);  // 100x70 at spacing 3: 35x25 rays
      EXPECT_EQ(work.total(), tiles);
      EXPECT_EQ(work.done(), work.total());
      EXPECT_EQ(work.fraction(), 1.0);
    }
  }
}

}  // namespace
}  // namespace octvol
