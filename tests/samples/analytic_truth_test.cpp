// The Marschner-Lobb ground truth: its gradient against finite differences, its
// value range against the generated volume, its convergence in the step, and its
// agreement with octrender's reference raycaster on the generated uint8 volume: close
// (same grid, classification and shading) but not equal (reconstruction and
// quantization error), with the same silhouette.
#include "samples/analytic_truth.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <random>
#include <string>
#include <vector>

#include "format/error.h"
#include "format/reader.h"
#include "lib/build/builder.h"
#include "lib/image/downsample.h"
#include "lib/image/metrics.h"
#include "lib/rc/renderer.h"
#include "tests/memory_source.h"
#include "tests/test_util.h"

namespace octvol::samples {
namespace {

SampleSpec mlSpec(bool float32 = false) {
  SampleSpec spec = defaultSpec(SampleKind::kMarschnerLobb);
  spec.float32 = float32;
  return spec;
}

std::vector<uint8_t> generateAll(const SampleSpec& spec) {
  std::vector<uint8_t> v(spec.totalBytes());
  SampleGenerator(spec).fillSlab(0, spec.dims.z, v.data());
  return v;
}

// A small oblique view of the whole volume, at the given step.
TruthOptions truthView(double step, uint32_t size = 48, const char* preset = "surface",
                       uint32_t dims = 41) {
  TruthOptions o;
  o.volume = mlSpec();
  o.volume.dims = glm::u32vec3(dims);
  const ValueRange range = storedValueRange(SampleGenerator(o.volume));
  o.transferFunction = TransferFunction::preset(preset, range.lo, range.hi);
  o.camera.width = o.camera.height = size;
  o.camera.azimuthDeg = 35;
  o.camera.elevationDeg = 25;
  o.camera.step = step;
  return o;
}

// Share of pixels where exactly one of the images is at least half opaque.
double silhouetteMismatch(const Image& a, const Image& b) {
  size_t differ = 0;
  const size_t count = size_t(a.width()) * a.height();
  for (size_t i = 0; i < count; ++i)
    differ += (a.data()[i * 4 + 3] >= 0.5f) != (b.data()[i * 4 + 3] >= 0.5f);
  return double(differ) / double(count);
}

double covered(const Image& a) {
  size_t n = 0;
  for (size_t i = 3; i < a.data().size(); i += 4) n += a.data()[i] >= 0.5f;
  return double(n) / double(a.width() * a.height());
}

TEST(MarschnerLobbTruth, GradientMatchesFiniteDifferences) {
  std::mt19937_64 rng(5);
  std::uniform_real_distribution<double> u(-1.0, 1.0);
  std::vector<glm::dvec3> points = {{0, 0, 0.3}, {0, 0, -1}, {1e-13, 0, 0.5}};
  for (int i = 0; i < 200; ++i) points.emplace_back(u(rng), u(rng), u(rng));
  constexpr double h = 1e-6;
  for (const glm::dvec3& p : points) {
    const glm::dvec3 g = marschnerLobbGradient(p.x, p.y, p.z);
    const glm::dvec3 fd(
        (marschnerLobb(p.x + h, p.y, p.z) - marschnerLobb(p.x - h, p.y, p.z)) / (2 * h),
        (marschnerLobb(p.x, p.y + h, p.z) - marschnerLobb(p.x, p.y - h, p.z)) / (2 * h),
        (marschnerLobb(p.x, p.y, p.z + h) - marschnerLobb(p.x, p.y, p.z - h)) / (2 * h));
    for (int a = 0; a < 3; ++a)
      EXPECT_NEAR(g[a], fd[a], 1e-5 * (1 + std::abs(fd[a])))
          << "axis " << a << " at " << p.x << "," << p.y << "," << p.z;
  }
}

TEST(MarschnerLobbTruth, CoordinatesAreTheGeneratorsGrid) {
  // The stored voxel is the function at the mapped integer coordinate, as the truth maps it.
  const SampleSpec spec = mlSpec(true);
  std::vector<float> v(size_t(spec.dims.x) * spec.dims.y * spec.dims.z);
  SampleGenerator(spec).fillSlab(0, spec.dims.z, v.data());
  const glm::u32vec3 d = spec.dims;
  for (const glm::u32vec3& p : {glm::u32vec3(0), glm::u32vec3(40, 3, 17), glm::u32vec3(20)}) {
    const double f = marschnerLobb(marschnerLobbCoord(p.x, d.x), marschnerLobbCoord(p.y, d.y),
                                   marschnerLobbCoord(p.z, d.z));
    EXPECT_EQ(v[(size_t(p.z) * d.y + p.y) * d.x + p.x], float(f));
  }
  EXPECT_EQ(marschnerLobbCoord(0, 41), -1.0);
  EXPECT_EQ(marschnerLobbCoord(40, 41), 1.0);
  EXPECT_EQ(marschnerLobbCoord(7.5, 1), 0.0);
  EXPECT_DOUBLE_EQ(marschnerLobbCoordScale(41), 0.05);
}

TEST(MarschnerLobbTruth, ValueRangeIsTheGeneratedVolumes) {
  const std::vector<uint8_t> v = generateAll(mlSpec());
  const auto [lo, hi] = std::minmax_element(v.begin(), v.end());
  const ValueRange r = storedValueRange(SampleGenerator(mlSpec()));
  EXPECT_EQ(r.lo, double(*lo));
  EXPECT_EQ(r.hi, double(*hi));
  EXPECT_GT(r.hi - r.lo, 200.0);  // uint8: the 0..255 scale
  const ValueRange f = storedValueRange(SampleGenerator(mlSpec(true)));
  EXPECT_GE(f.lo, 0.0);
  EXPECT_LE(f.hi, 1.0);
  EXPECT_NEAR(f.lo * kUint8Scale, r.lo, 0.5);
  EXPECT_NEAR(f.hi * kUint8Scale, r.hi, 0.5);
}

// Compositing is a Riemann sum of the ray integral, first order in the step: with a
// smooth transfer function (translucent) each halving gains about 6 dB (measured at
// 64x64: step 1/8 vs 1/16 55.9 dB, 1/16 vs 1/32 63.6 dB). The surface preset's opacity
// reaches 1 within one table interval, so whether a grazing ray hits a thin crest of the
// signal depends on where its samples fall, and it converges slowly and unevenly (step
// 1/8 vs 1/16 34.4 dB, 1/16 vs 1/32 34.9 dB, 1/32 vs 1/64 43.1 dB).
TEST(MarschnerLobbTruth, ConvergesAsTheStepShrinks) {
  const Image coarse = renderMarschnerLobbTruth(truthView(1.0, 64, "translucent"));
  const Image fine = renderMarschnerLobbTruth(truthView(0.125, 64, "translucent"));
  const Image finer = renderMarschnerLobbTruth(truthView(0.0625, 64, "translucent"));
  const double psnrFine = compareImages(fine, finer).psnr;
  const double psnrCoarse = compareImages(coarse, finer).psnr;
  const double psnrSurface = compareImages(renderMarschnerLobbTruth(truthView(0.125, 64)),
                                           renderMarschnerLobbTruth(truthView(0.0625, 64)))
                                 .psnr;
  std::printf(
      "truth, translucent: step 1/8 vs 1/16 PSNR %.2f dB, step 1 vs 1/16 %.2f dB; surface: "
      "step 1/8 vs 1/16 %.2f dB\n",
      psnrFine, psnrCoarse, psnrSurface);
  EXPECT_GT(psnrFine, 45.0);
  EXPECT_GT(psnrFine, psnrCoarse + 12.0) << "an eighth of the step must shrink the error";
  EXPECT_GT(psnrSurface, 30.0);
  EXPECT_GT(covered(fine), 0.2);
}

TEST(MarschnerLobbTruth, SupersamplingIsTheBoxFilteredLargeRender) {
  TruthOptions o = truthView(0.5, 20);
  o.camera.pan = glm::dvec2(1.5, -2.0);
  o.supersample = 3;
  const Image small = renderMarschnerLobbTruth(o);
  o.supersample = 1;
  o.camera.width = o.camera.height = 60;
  o.camera.pan *= 3.0;
  const Image large = renderMarschnerLobbTruth(o);
  ASSERT_EQ(small.width(), 20u);
  EXPECT_EQ(small.data(), downsample(large, 3).data());
}

TEST(MarschnerLobbTruth, RefusesOtherKindsAndBadFactors) {
  TruthOptions o = truthView(1.0, 8);
  o.supersample = 9;
  EXPECT_THROW(renderMarschnerLobbTruth(o), UsageError);
  o.supersample = 1;
  o.volume = defaultSpec(SampleKind::kKnot);
  EXPECT_THROW(renderMarschnerLobbTruth(o), UsageError);
}

// The generated uint8 volumes (41^3 and 81^3) through octbuild's pipeline, and
// octrender's reference raycaster on them.
class TruthAgainstReference : public testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = new test::TempDir;
    for (uint32_t n : {41u, 81u}) {
      SampleSpec spec = mlSpec();
      spec.dims = glm::u32vec3(n);
      const std::vector<uint8_t> voxels = generateAll(spec);
      test::MemorySource src(voxels, spec.dims, VoxelType::kUInt8);
      BuildOptions opt;
      opt.overwrite = true;
      buildOctreeVolume(src, dir_->file("ml" + std::to_string(n) + ".octv"), opt);
    }
  }
  static void TearDownTestSuite() {
    delete dir_;
    dir_ = nullptr;
  }
  // The reference with the truth's view and transfer function, every ray to its end.
  static Image referenceImage(const format::OctvFile& file, const TruthOptions& o) {
    RenderSetup setup;
    setup.method = RcMethod::kReference;
    setup.transferFunction = o.transferFunction;
    Renderer reference(file, setup);
    FrameOptions frame;
    frame.camera = o.camera;
    frame.earlyTermination = false;
    return reference.render(frame);
  }
  static test::TempDir* dir_;
};
test::TempDir* TruthAgainstReference::dir_ = nullptr;

// Measured at 64x64, step 1/8, no early termination, against the 41^3 uint8 volume:
// surface 17.6 dB, translucent 24.1 dB (the same with a float32 volume, so it is nearly
// all reconstruction: Marschner-Lobb at 41^3 puts its ripples near the grid's Nyquist
// limit, the case the signal was designed to show; unshaded, translucent gives 37.2 dB,
// so most of it is the Zucker-Hummel normals). At 81^3 translucent rises to 35.0 dB:
// the difference shrinks as the grid refines, so it is reconstruction error and not a
// mismatch of conventions (a wrong axis or offset would not shrink).
TEST_F(TruthAgainstReference, CloseButNotEqualWithTheSameSilhouette) {
  auto file = format::OctvFile::open(dir_->file("ml41.octv"));
  const ValueRange range = storedValueRange(SampleGenerator(mlSpec()));
  ASSERT_EQ(file->header().valueMin, range.lo);
  ASSERT_EQ(file->header().valueMax, range.hi);
  struct Band {
    const char* preset;
    double lo, hi;
  };
  for (const Band& band : {Band{"surface", 14.0, 24.0}, Band{"translucent", 20.0, 30.0}}) {
    SCOPED_TRACE(band.preset);
    const TruthOptions o = truthView(0.125, 64, band.preset);
    const Image ref = referenceImage(*file, o);
    const Image truth = renderMarschnerLobbTruth(o);
    const ImageDifference d = compareImages(ref, truth);
    std::printf(
        "%s: reference (41^3 uint8) vs truth, step 1/8, 64x64: PSNR %.2f dB, SSIM %.4f, "
        "max %.4f; silhouette mismatch %.4f (coverage %.3f vs %.3f)\n",
        band.preset, d.psnr, d.ssim, d.maxAbs, silhouetteMismatch(ref, truth), covered(ref),
        covered(truth));
    EXPECT_GT(d.psnr, band.lo);
    EXPECT_LT(d.psnr, band.hi) << "reconstruction error must show";
    EXPECT_GT(d.maxAbs, 1.0 / 255.0);
    EXPECT_LT(silhouetteMismatch(ref, truth), 0.03);
    EXPECT_GT(covered(truth), 0.2);
  }
}

TEST_F(TruthAgainstReference, DifferenceShrinksOnAFinerGrid) {
  auto coarse = format::OctvFile::open(dir_->file("ml41.octv"));
  auto fine = format::OctvFile::open(dir_->file("ml81.octv"));
  const TruthOptions o41 = truthView(0.125, 64, "translucent");
  const TruthOptions o81 = truthView(0.125, 64, "translucent", 81);
  const double psnr41 =
      compareImages(referenceImage(*coarse, o41), renderMarschnerLobbTruth(o41)).psnr;
  const double psnr81 =
      compareImages(referenceImage(*fine, o81), renderMarschnerLobbTruth(o81)).psnr;
  std::printf("translucent reference vs truth: 41^3 %.2f dB, 81^3 %.2f dB\n", psnr41, psnr81);
  EXPECT_GT(psnr81, psnr41 + 6.0);
}

// octsample truth: the flags reach the renderer unchanged (the file equals the library's
// image), and bad ones are refused with a message.
TEST(MarschnerLobbTruth, OctsampleTruthWritesTheLibrarysImage) {
  test::TempDir dir;
  const std::string out = dir.file("t.exr");
  const std::string octsample = "'" + test::tool("octsample") + "'";
  test::RunResult r = test::run(octsample + " truth ml -o '" + out +
                                "' --size 24x20 --step 0.5 --supersample 2 --azimuth 50 "
                                "--elevation -10 --zoom 1.3 --preset translucent --depth-cue 0.3 "
                                "--dims 33,29,25");
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_NE(r.out.find("33x29x25 uint8"), std::string::npos) << r.out;
  TruthOptions o;
  o.volume.dims = glm::u32vec3(33, 29, 25);
  const ValueRange range = storedValueRange(SampleGenerator(o.volume));
  o.transferFunction = TransferFunction::preset("translucent", range.lo, range.hi);
  o.camera.width = 24;
  o.camera.height = 20;
  o.camera.step = 0.5;
  o.camera.azimuthDeg = 50;
  o.camera.elevationDeg = -10;
  o.camera.zoom = 1.3;
  o.lighting.depthCue = 0.3f;
  o.supersample = 2;
  const Image written = readImage(out);
  EXPECT_EQ(written.data(), renderMarschnerLobbTruth(o).data());

  // float32: the same picture over the [0, 1] scale, up to float rounding.
  r = test::run(
      octsample + " truth ml -o '" + dir.file("f.exr") +
      "' --size 24x20 --step 0.5 --supersample 2 --azimuth 50 --elevation -10 "
      "--zoom 1.3 --preset translucent --depth-cue 0.3 --dims 33,29,25 --type float32 -q");
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_EQ(r.out, "");
  EXPECT_GT(compareImages(readImage(dir.file("f.exr")), written).psnr, 40.0);

  struct Bad {
    std::string args;
    std::string keyword;
  };
  for (const Bad& b : std::vector<Bad>{{"knot", "marschner-lobb"},
                                       {"ml --type int16", "--type"},
                                       {"ml --size 0x4", "--size"},
                                       {"ml --supersample 9", "--supersample"},
                                       {"ml --preset bone --tf x.tf", "--tf"},
                                       {"ml --dims 4,4", "--dims"}}) {
    SCOPED_TRACE(b.args);
    const std::string bad = dir.file("bad.png");
    const test::RunResult e = test::run(octsample + " truth " + b.args + " -o '" + bad + "'");
    EXPECT_EQ(e.exitCode, 1) << e.out;
    EXPECT_NE(e.out.find(b.keyword), std::string::npos) << e.out;
    EXPECT_FALSE(std::filesystem::exists(bad));
  }
}

}  // namespace
}  // namespace octvol::samples
