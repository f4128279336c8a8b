// Rendering with hostile or extreme parameters: huge zooms and steps, files that
// claim huge volumes, vectors and transfer functions at the ends of double, and the
// messages for inputs a user gets wrong. Each frame either agrees with the
// reference (rc bit-identical to rc-brute, within 1/255 of the reference) or is
// refused with a UsageError; none is a silent blank, none allocates in proportion to
// what the file claims rather than to what the frame shows.
#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

#include "format/error.h"
#include "format/reader.h"
#include "format/writer.h"
#include "lib/build/builder.h"
#include "lib/rc/rc_template.h"
#include "lib/rc/renderer.h"
#include "lib/shade/transfer_function.h"
#include "lib/tm/tm_renderer.h"
#include "lib/util/peak_rss.h"
#include "tests/memory_source.h"
#include "tests/scenes.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// Share of pixels with some opacity.
float coverage(const Image& a) {
  size_t n = 0;
  for (size_t i = 3; i < a.data().size(); i += 4) n += a.data()[i] > 0.01f;
  return float(n) / float(a.width() * a.height());
}

class ExtremeRender : public testing::Test {
 protected:
  // A smooth wave filling the volume: every ray through it meets material, so a
  // blank frame is always wrong.
  void build(const glm::u32vec3& d, int brickLog2 = 5) {
    voxels_ = test::wave(d);
    test::MemorySource src(voxels_, d, VoxelType::kUInt8);
    BuildOptions opt;
    opt.brickLog2 = brickLog2;
    opt.overwrite = true;
    path_ = dir_.file("wave.octv");
    buildOctreeVolume(src, path_, opt);
    file_ = format::OctvFile::open(path_);
  }
  RenderSetup setup(RcMethod m) const { return test::surfaceSetup(m); }
  static FrameOptions frame(uint32_t size) {
    FrameOptions f;
    f.camera.width = f.camera.height = size;
    return f;
  }
  // rc, rc-brute and the reference on one frame: rc bit-identical to rc-brute and
  // within 1/255 of the reference, and covering at least `minCoverage` of the image
  // (the volume's share of it: all of it once zoomed in). Returns rc's stats.
  FrameStats expectPathsAgree(const FrameOptions& f, const std::string& what,
                              float minCoverage = 0.3f) {
    Renderer rc(*file_, setup(RcMethod::kTemplate)), brute(*file_, setup(RcMethod::kBrute)),
        ref(*file_, setup(RcMethod::kReference));
    FrameStats st;
    const Image a = rc.render(f, &st), b = brute.render(f), r = ref.render(f);
    EXPECT_TRUE(test::identical(a, b)) << what << ": rc differs from rc-brute";
    EXPECT_LE(test::maxDifference(a, r), 1.0f / 255.0f) << what << ": rc against the reference";
    EXPECT_GE(coverage(r), minCoverage) << what << ": the reference should see the wave";
    EXPECT_GE(coverage(a), minCoverage) << what << ": rc drew a blank (or partly blank) image";
    return st;
  }

  test::TempDir dir_;
  std::vector<uint8_t> voxels_;
  std::string path_;
  std::unique_ptr<format::OctvFile> file_;
};

// ---- 1. templates bounded by the image -------------------------------------------

// At zoom 40 a 32^3 block spans some 1200 pixels of a 64-pixel image: its whole
// template held 1.6 M entries (20 MB; 2.3 GB at zoom 100 on 512^2). Now no more
// entries than the image has pixels, in all templates together.
TEST_F(ExtremeRender, HugeZoomKeepsTemplatesWithinTheImage) {
  build({64, 64, 64});
  for (double zoom : {10.0, 40.0, 1e12}) {
    FrameOptions f = frame(64);
    f.camera.zoom = zoom;
    const FrameStats st = expectPathsAgree(f, "zoom " + std::to_string(zoom), 1.0f);
    EXPECT_LE(st.templateBytes, 64u * 64u * sizeof(RcTemplate::Entry)) << "zoom " << zoom;
  }
}

// A step of 2000 voxels grew the extended block by 1000 voxels on every axis: a
// template of 1000 x 1000 pixels and more per block size (24 GB at --step 1e5).
TEST_F(ExtremeRender, HugeStepKeepsTemplatesWithinTheImage) {
  build({64, 64, 64});
  for (double step : {50.0, 2000.0, 1e5}) {
    FrameOptions f = frame(64);
    f.camera.step = step;
    const FrameStats st = expectPathsAgree(f, "step " + std::to_string(step));
    EXPECT_LE(st.templateBytes, 64u * 64u * sizeof(RcTemplate::Entry)) << "step " << step;
  }
}

// ---- 2. nothing allocated in proportion to what a file claims ----------------------

// A valid file claiming `edge`^3 voxels in bricks of 128^3, none of them stored
// (every voxel the background 0), values 0..255: a few MB on disk.
std::string craftHugeEmptyFile(const test::TempDir& dir, uint32_t edge) {
  format::VolumeLayout l;
  l.dims = {edge, edge, edge};
  l.brickLog2 = 7;
  l.leafLog2 = 3;
  while ((1u << l.rootLog2) < edge) ++l.rootLog2;
  const std::string path = dir.file("huge.octv");
  format::Writer w(path, l, true);
  format::Tables t;
  t.nodes.push_back(format::Node{0, 0, format::kNoChildren, format::kNodeHomogeneous});
  t.valueMin = 0;
  t.valueMax = 255;
  w.finish(t);
  w.commit();
  return path;
}

// 5160^3 = 137 G voxels: deriving blocks took three per-leaf arrays (2.4 GB) and
// 10 s, and the reference streamed 68921 fill bricks (158 GB) through the cache.
// Now each method draws the (empty) frame in well under a second, allocating little.
TEST(ExtremeRenderFiles, HugeEmptyVolumeRendersFastWithoutBigAllocations) {
  test::TempDir dir;
  const std::string path = craftHugeEmptyFile(dir, 5160);
  auto file = format::OctvFile::open(path);
  FrameOptions f;
  f.camera.width = f.camera.height = 32;
  const double rssBefore = peakRssMiB();
  for (RcMethod m : {RcMethod::kTemplate, RcMethod::kBrute, RcMethod::kReference}) {
    const auto start = Clock::now();
    Renderer r(*file, test::surfaceSetup(m));
    const Image image = r.render(f);
    EXPECT_LT(since(start), 5.0) << rcMethodName(m);
    EXPECT_EQ(coverage(image), 0.0f) << rcMethodName(m);  // every voxel is transparent
  }
  {
    const auto start = Clock::now();
    TmSetup s;
    s.transferFunction = TransferFunction::preset("surface", 0, 255);
    s.threads = 2;
    TmRenderer tm(*file, s);
    const Image image = tm.render(f);
    EXPECT_LT(since(start), 5.0) << "tm";
    EXPECT_EQ(coverage(image), 0.0f) << "tm";
  }
  EXPECT_LT(peakRssMiB() - rssBefore, 400.0) << "peak RSS grew (MiB)";
}

// The reference's per-brick lists cannot stream through the cache: for 80^3 bricks
// (82 MB of lists) over a small budget it refuses before allocating, saying why.
TEST(ExtremeRenderFiles, ReferenceRefusesListsBeyondTheBudget) {
  test::TempDir dir;
  const std::string path = craftHugeEmptyFile(dir, 80 * 128);
  auto file = format::OctvFile::open(path);
  RenderSetup s = test::surfaceSetup(RcMethod::kReference);
  s.memoryBudget = 1;
  const auto start = Clock::now();
  try {
    Renderer r(*file, s);
    ADD_FAILURE() << "the reference should refuse 512000 bricks' lists under a 64 MiB floor";
  } catch (const UsageError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("needs"), std::string::npos) << what;
    EXPECT_NE(what.find("memory budget"), std::string::npos) << what;
    EXPECT_NE(what.find("--subvolume"), std::string::npos) << what;
  }
  EXPECT_LT(since(start), 5.0);
  // A subvolume of it fits.
  s.subvolumeLo = glm::ivec3(0);
  s.subvolumeHi = glm::ivec3(1024);
  EXPECT_NO_THROW(Renderer(*file, s));
}

// A thin volume whose bricks are mostly unstored: the reference loaded every brick
// (its padded copy 18 times the voxels on the thin axis); blocks that are background
// throughout, under a transfer function that hides the background, add nothing and
// are not loaded, and the image is unchanged against rc.
TEST(ExtremeRenderFiles, ReferenceSkipsBricksThatAreBackgroundThroughout) {
  test::TempDir dir;
  const glm::u32vec3 d(512, 512, 2);
  std::vector<uint8_t> v(size_t(d.x) * d.y * d.z, 0);
  for (uint32_t y = 200; y < 260; ++y)
    for (uint32_t x = 200; x < 260; ++x)
      for (uint32_t z = 0; z < 2; ++z) v[(size_t(z) * d.y + y) * d.x + x] = 200;
  test::MemorySource src(v, d, VoxelType::kUInt8);
  BuildOptions opt;
  opt.overwrite = true;
  buildOctreeVolume(src, dir.file("thin.octv"), opt);
  auto file = format::OctvFile::open(dir.file("thin.octv"));
  Renderer ref(*file, test::surfaceSetup(RcMethod::kReference)),
      rc(*file, test::surfaceSetup(RcMethod::kTemplate));
  FrameOptions f;
  f.camera.width = f.camera.height = 64;
  FrameStats st;
  const Image a = ref.render(f, &st);
  EXPECT_LE(test::maxDifference(a, rc.render(f)), 1.0f / 255.0f);
  EXPECT_GT(coverage(a), 0.0f);
  EXPECT_LT(st.cache.bricksLoaded, 64u) << "of 256 bricks";
}

// A thin volume's textures hold the voxels inside it: 4 texels deep for 2 slices
// (with the apron), not a whole block's 34. The 4096x4096x2 volume of the issue took
// 190 MB of textures for 32 MB of voxels (831 MB peak); the image is unchanged and
// within the usual bound of the reference.
TEST(ExtremeRenderFiles, ThinVolumeTexturesHoldOnlyWhatLiesInside) {
  test::TempDir dir;
  const glm::u32vec3 d(256, 256, 2);
  std::vector<uint8_t> v(size_t(d.x) * d.y * d.z, 0);
  for (uint32_t y = 0; y < d.y; ++y)
    for (uint32_t x = 0; x < d.x; ++x)
      for (uint32_t z = 0; z < 2; ++z)
        v[(size_t(z) * d.y + y) * d.x + x] = uint8_t(60 + (x + y) / 4);  // smooth
  test::MemorySource src(v, d, VoxelType::kUInt8);
  BuildOptions opt;
  opt.overwrite = true;
  opt.levels = 1;
  buildOctreeVolume(src, dir.file("thin.octv"), opt);
  auto file = format::OctvFile::open(dir.file("thin.octv"));
  TmSetup s;
  s.transferFunction = TransferFunction::preset("surface", 0, 255);
  s.threads = 2;
  TmRenderer tm(*file, s);
  Renderer ref(*file, test::surfaceSetup(RcMethod::kReference));
  FrameOptions f;
  f.camera.width = f.camera.height = 64;
  f.camera.elevationDeg = 60;
  const Image a = tm.render(f);
  EXPECT_GT(coverage(a), 0.0f);
  FrameOptions all = f;
  all.earlyTermination = false;
  all.exactShading = true;
  EXPECT_LE(test::maxDifference(a, ref.render(all)), 0.05f);
  // Every block is 32 x 32 x 2 voxels: colour (4 bytes) and gradient (8) per texel of
  // 34 x 34 x 4, against 34^3 before.
  const uint64_t blocks = (d.x / 32) * (d.y / 32);
  EXPECT_LE(tm.textureBytes(), blocks * 34 * 34 * 4 * 12) << "of " << blocks * 34 * 34 * 34 * 12;
}

// ---- 3. no silent blank frames ----------------------------------------------------

TEST_F(ExtremeRender, TinyAndHugeVectorsAreNormalised) {
  build({48, 48, 48});
  Renderer rc(*file_, setup(RcMethod::kTemplate));
  FrameOptions unit = frame(48), tiny = frame(48);
  unit.camera.direction = glm::dvec3(1, 0, 0);
  tiny.camera.direction = glm::dvec3(1e-200, 0, 0);
  const Image a = rc.render(unit);
  EXPECT_TRUE(test::identical(a, rc.render(tiny))) << "--direction 1e-200,0,0";
  FrameOptions up1 = frame(48), upHuge = frame(48);
  up1.camera.up = glm::dvec3(1, 1, 1);
  upHuge.camera.up = glm::dvec3(1e300, 1e300, 1e300);
  const Image b = rc.render(up1);
  EXPECT_GT(coverage(b), 0.3f);
  EXPECT_TRUE(test::identical(b, rc.render(upHuge))) << "--up 1e300,1e300,1e300";
  expectPathsAgree(upHuge, "up 1e300");
}

TEST_F(ExtremeRender, ZoomStepAndPanBeyondFloatsAreRefused) {
  build({32, 32, 32});
  Renderer rc(*file_, setup(RcMethod::kTemplate));
  auto refused = [&](const std::function<void(CameraSpec&)>& tweak, const std::string& flag) {
    FrameOptions f = frame(32);
    tweak(f.camera);
    try {
      rc.render(f);
      ADD_FAILURE() << flag << ": rendered (blank) instead of refusing";
    } catch (const UsageError& e) {
      EXPECT_NE(std::string(e.what()).find(flag), std::string::npos) << e.what();
    }
  };
  refused([](CameraSpec& c) { c.zoom = 1e300; }, "--zoom");
  refused([](CameraSpec& c) { c.step = 1e300; }, "--step");
  refused([](CameraSpec& c) { c.pan = glm::dvec2(1e300, 0); }, "--pan");
  refused([](CameraSpec& c) { c.pan = glm::dvec2(INFINITY, 0); }, "--pan");
  refused([](CameraSpec& c) { c.direction = glm::dvec3(NAN, 0, 1); }, "--direction");
  refused([](CameraSpec& c) { c.up = glm::dvec3(INFINITY, 0, 1); }, "--up");
}

// Texture mapping at a zoom where its float vertices lost the polygons' edges.
TEST_F(ExtremeRender, TextureMappingAgreesWithTheReferenceAtHugeZoom) {
  build({48, 48, 48});
  TmSetup s;
  s.transferFunction = TransferFunction::preset("surface", 0, 255);
  s.threads = 2;
  TmRenderer tm(*file_, s);
  Renderer ref(*file_, setup(RcMethod::kReference));
  for (double zoom : {1e9, 1e12}) {
    FrameOptions f = frame(48);
    f.camera.zoom = zoom;
    const Image a = tm.render(f), r = ref.render(f);
    EXPECT_EQ(coverage(a), 1.0f) << "zoom " << zoom;
    EXPECT_LE(test::maxDifference(a, r), 0.05f) << "zoom " << zoom;
  }
}

TEST(ExtremeRenderTransferFunction, ValuesBeyondFloatAreRefused) {
  const std::string text = "octvol-tf 1\ninterpolation linear\n-1e308 1 1 1 0\n1e308 1 1 1 1\n";
  try {
    TransferFunction::parse(text, "wide.tf");
    ADD_FAILURE() << "control points at +-1e308 classify every sample to transparent";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("1e38"), std::string::npos) << e.what();
  }
  EXPECT_THROW(TransferFunction({{1e39, 1, 1, 1, 0}, {1e40, 1, 1, 1, 1}}, TfInterpolation::kLinear),
               UsageError);
  // Distinct doubles that are one float.
  EXPECT_THROW(
      TransferFunction({{1.0, 1, 1, 1, 0}, {1.0 + 1e-12, 1, 1, 1, 1}}, TfInterpolation::kLinear),
      UsageError);
  EXPECT_NO_THROW(
      TransferFunction({{-1e38, 1, 1, 1, 0}, {1e38, 1, 1, 1, 1}}, TfInterpolation::kLinear));
}

// ---- 4. messages -----------------------------------------------------------------

TEST(ExtremeRenderTransferFunction, ByteOrderMarkIsAccepted) {
  const std::string text = "\xEF\xBB\xBFoctvol-tf 1\ninterpolation linear\n0 1 1 1 0\n1 1 1 1 1\n";
  const TransferFunction tf = TransferFunction::parse(text, "bom.tf");
  EXPECT_EQ(tf.points().size(), 2u);
}

TEST(ExtremeRenderTransferFunction, FolderIsNamedAsOne) {
  test::TempDir dir;
  try {
    TransferFunction::load(dir.path().string());
    ADD_FAILURE() << "a folder loaded as a transfer function";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("is a folder"), std::string::npos) << e.what();
  }
}

TEST_F(ExtremeRender, SubvolumeCornersPastTheVolumeAreClamped) {
  build({32, 32, 32});
  const std::string out = dir_.file("sub.png");
  const test::RunResult r = test::run(test::tool("octrender") + " render " + path_ + " -o " + out +
                                      " --size 32x32 --subvolume 0,0,0:1e10,1e10,1e10 -q");
  EXPECT_EQ(r.exitCode, 0) << r.out;
  const test::RunResult bad =
      test::run(test::tool("octrender") + " render " + path_ + " -o " + dir_.file("bad.png") +
                " --size 32x32 --subvolume 40,0,0:1e10,1e10,1e10 -q");
  EXPECT_EQ(bad.exitCode, 1) << bad.out;
  EXPECT_NE(bad.out.find("32x32x32"), std::string::npos) << bad.out;
  EXPECT_NE(bad.out.find("40,0,0"), std::string::npos) << bad.out;
  const test::RunResult frac =
      test::run(test::tool("octrender") + " render " + path_ + " -o " + dir_.file("frac.png") +
                " --size 32x32 --subvolume 0.5,0,0:8,8,8 -q");
  EXPECT_EQ(frac.exitCode, 1) << frac.out;
  EXPECT_NE(frac.out.find("whole"), std::string::npos) << frac.out;
}

}  // namespace
}  // namespace octvol
