// Transfer functions, presets and --window speak the file's real units: a CT stored
// with scl_inter -1024 and a function in Hounsfield units classifies exactly as the
// same voxels without scaling and the function shifted by 1024.
#include "lib/render/real_values.h"

#include <gtest/gtest.h>

#include <cmath>
#include <vector>

#include "format/error.h"
#include "lib/build/builder.h"
#include "lib/rc/renderer.h"
#include "lib/render/render_args.h"
#include "lib/render/render_job.h"
#include "tests/memory_source.h"
#include "tests/scenes.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

// A CT-like int16 volume in stored units (0 = air at -1024 HU): soft tissue around
// 1064 (40 HU) and a bone core around 2024 (1000 HU).
std::vector<int16_t> ctVoxels(const glm::u32vec3& d) {
  std::vector<int16_t> v(size_t(d.x) * d.y * d.z);
  for (uint32_t z = 0; z < d.z; ++z)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t x = 0; x < d.x; ++x) {
        const glm::dvec3 p(x, y, z), c(glm::dvec3(d) / 2.0 - 0.5);
        const double r = glm::length(p - c);
        double hu = -1024;
        if (r < 9) hu = 40 + 10 * std::sin(x * 0.7);
        if (r < 5) hu = 1000 - 30 * r;
        v[(size_t(z) * d.y + y) * d.x + x] = int16_t(std::lround(hu + 1024));
      }
  return v;
}

std::string buildCt(test::TempDir& dir, const std::string& name, double slope, double inter,
                    const std::vector<std::string>& ranges = {}) {
  const glm::u32vec3 d(24, 22, 20);
  const std::vector<int16_t> v = ctVoxels(d);
  test::MemorySource source(v, d, VoxelType::kInt16);
  source.mutableInfo().sclSlope = slope;
  source.mutableInfo().sclInter = inter;
  BuildOptions opt;
  opt.brickLog2 = 3;
  for (const std::string& r : ranges) opt.ranges.push_back(parseRangeSpec(r));
  const std::string path = dir.file(name);
  buildOctreeVolume(source, path, opt);
  return path;
}

const char* kBoneHu = R"(octvol-tf 1
interpolation quadratic
300 1 1 1 0
700 1 0.9 0.8 1
3000 1 1 1 1
)";

const char* kBoneStored = R"(octvol-tf 1
interpolation quadratic
1324 1 1 1 0
1724 1 0.9 0.8 1
4024 1 1 1 1
)";

Image render(const std::string& path, const std::string& tf, const std::string& window = "") {
  RenderArgs a;
  a.file = path;
  a.output = "unused.png";
  if (!tf.empty()) a.tf = tf;
  a.window = window;
  if (tf.empty()) a.preset = "bone";
  const RenderOptions o = optionsFromArgs(a);
  const auto file = format::OctvFile::open(path);
  RenderSetup s;
  s.transferFunction = runTransferFunction(o, *file);
  FrameOptions f;
  f.camera.width = f.camera.height = 40;
  return Renderer(*file, s).render(f);
}

TEST(RealValues, ATransferFunctionInHuSelectsWhatTheStoredOneShiftedBy1024Does) {
  test::TempDir dir;
  const std::string ct = buildCt(dir, "ct.octv", 1, -1024);
  const std::string plain = buildCt(dir, "plain.octv", 1, 0);
  test::writeFile(dir.file("hu.tf"), kBoneHu, std::strlen(kBoneHu));
  test::writeFile(dir.file("stored.tf"), kBoneStored, std::strlen(kBoneStored));
  const Image hu = render(ct, dir.file("hu.tf"));
  EXPECT_TRUE(test::identical(hu, render(plain, dir.file("stored.tf"))));
  // And the same HU function read as stored values shows another picture: soft
  // tissue, stored near 1064, lies past 700 there and shows as bone.
  EXPECT_GT(test::maxDifference(hu, render(plain, dir.file("hu.tf"))), 0.2f);
}

// octbuild --range is in real units too: bone=300:3000 on the CT (scl_inter -1024)
// stores the blocks, and the stored-unit bounds, that bone=1324:4024 stores on the
// same voxels without scaling; with a slope of -2 the ends swap. A range read as
// stored values would select soft tissue here (stored near 1064).
TEST(RealValues, OctbuildRangesAreInRealUnits) {
  test::TempDir dir;
  const std::string ct = buildCt(dir, "ct.octv", 1, -1024, {"bone=300:3000"});
  const std::string plain = buildCt(dir, "plain.octv", 1, 0, {"bone=1324:4024"});
  const std::string flipped = buildCt(dir, "flipped.octv", -2, 0, {"bone=-8048:-2648"});
  const auto a = format::OctvFile::open(ct), b = format::OctvFile::open(plain),
             c = format::OctvFile::open(flipped);
  const format::SelectionRecord *sa = a->findSelection("bone"), *sb = b->findSelection("bone"),
                                *sc = c->findSelection("bone");
  ASSERT_TRUE(sa && sb && sc);
  EXPECT_EQ(sa->lo, 1324);
  EXPECT_EQ(sa->hi, 4024);
  EXPECT_EQ(sc->lo, 1324);
  EXPECT_EQ(sc->hi, 4024);
  const auto ba = a->blocks(*sa), bb = b->blocks(*sb);
  ASSERT_EQ(ba.size(), bb.size());
  EXPECT_EQ(std::memcmp(ba.data(), bb.data(), ba.size() * sizeof(ba[0])), 0);
  EXPECT_GT(ba.size(), 0u);
  const std::string soft = buildCt(dir, "soft.octv", 1, 0, {"bone=300:3000"});
  const auto d = format::OctvFile::open(soft);
  EXPECT_GT(d->blocks(*d->findSelection("bone")).size(), ba.size());
}

TEST(RealValues, ANegativeSlopeTurnsTheFunctionRoundAndKeepsIt) {
  const TransferFunction tf = TransferFunction::parse(kBoneHu, "hu.tf");
  const TransferFunction stored = tf.overStoredValues(-2, 100);
  for (double s : {-2000.0, -500.0, -300.0, -150.0, 0.0, 45.0}) {
    const auto a = tf.at(-2 * s + 100), b = stored.at(s);
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(a[size_t(c)], b[size_t(c)], 1e-5) << s;
  }
  EXPECT_THROW(tf.overStoredValues(0, 1), UsageError);
  EXPECT_THROW(tf.overStoredValues(std::nan(""), 1), UsageError);
}

TEST(RealValues, AWindowPlacesThePresetInRealUnits) {
  test::TempDir dir;
  const std::string ct = buildCt(dir, "ct.octv", 1, -1024);
  const std::string plain = buildCt(dir, "plain.octv", 1, 0);
  // The bone window in HU on the CT equals the window shifted by 1024 on the plain file.
  EXPECT_TRUE(test::identical(render(ct, "", "400,1800"), render(plain, "", "1424,1800")));
  EXPECT_GT(test::maxDifference(render(ct, "", "400,1800"), render(ct, "", "40,400")), 0.2f);
  RenderOptions o;
  o.window = glm::dvec2(400, 1800);
  const auto file = format::OctvFile::open(ct);
  EXPECT_EQ(presetRange(o, *file), std::make_pair(-500.0, 1300.0));
  o.window.reset();
  const auto [lo, hi] = presetRange(o, *file);
  EXPECT_EQ(lo, -1024.0);
  EXPECT_GT(hi, 900.0);
}

// One hot voxel does not stretch the preset: the range ends at the histogram's
// 99.9th percentile, not at the maximum.
TEST(RealValues, PresetsSpanThePercentilesNotAnOutlier) {
  test::TempDir dir;
  const glm::u32vec3 d(20, 20, 20);
  std::vector<uint8_t> v(size_t(d.x) * d.y * d.z);
  for (size_t i = 0; i < v.size(); ++i) v[i] = uint8_t(i % 101);  // 0..100
  v[4321] = 255;
  test::MemorySource source(v, d, VoxelType::kUInt8);
  BuildOptions opt;
  buildOctreeVolume(source, dir.file("hot.octv"), opt);
  const auto file = format::OctvFile::open(dir.file("hot.octv"));
  ASSERT_EQ(file->header().valueMax, 255.0);
  const auto [lo, hi] = presetRange(RenderOptions{}, *file);
  EXPECT_EQ(lo, 0.0);
  EXPECT_NEAR(hi, 100.0, 1.0);
}

// A file octbuild marked as labels renders as one without --labels.
TEST(RealValues, AFileMarkedAsLabelsIsDrawnAsALabelMap) {
  test::TempDir dir;
  const glm::u32vec3 d(16, 16, 16);
  std::vector<uint8_t> v(size_t(d.x) * d.y * d.z, 0);
  for (size_t i = 0; i < v.size() / 2; ++i) v[i] = uint8_t(1 + i % 3);
  test::MemorySource source(v, d, VoxelType::kUInt8);
  BuildOptions opt;
  opt.labels = true;
  buildOctreeVolume(source, dir.file("l.octv"), opt);
  const auto file = format::OctvFile::open(dir.file("l.octv"));
  ASSERT_TRUE(file->labels());
  RenderOptions o;
  EXPECT_TRUE(renderSetup(o, *file).labels.has_value());
  o.preset = "surface";  // asked for intensities: given them
  EXPECT_FALSE(renderSetup(o, *file).labels.has_value());
}

TEST(RealValues, WindowFlagsAreChecked) {
  RenderArgs a;
  a.window = "40";
  EXPECT_THROW(optionsFromArgs(a), UsageError);
  a.window = "40,0";
  EXPECT_THROW(optionsFromArgs(a), UsageError);
  a.window = "40,-3";
  EXPECT_THROW(optionsFromArgs(a), UsageError);
  a.window = "40,400";
  a.tf = "x.tf";
  EXPECT_THROW(optionsFromArgs(a), UsageError) << "a tf file says its own values";
  a.tf.clear();
  EXPECT_EQ(*optionsFromArgs(a).window, glm::dvec2(40, 400));
}

}  // namespace
}  // namespace octvol
