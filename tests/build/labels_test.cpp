// Label maps (octbuild --labels, format 1.4's content kind): integer voxels only, the
// levels made by mode (another reduction refused), the default selection "labels" of
// every label but 0, and the kind recorded in the file for every level.
#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "format/error.h"
#include "format/reader.h"
#include "lib/build/build_flags.h"
#include "lib/build/builder.h"
#include "lib/build/export.h"
#include "lib/build/nifti_writer.h"
#include "lib/volume/volume_source.h"
#include "tests/memory_source.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

using format::OctvFile;
using format::Reduction;

const glm::u32vec3 kDims(24, 20, 18);

// Three segments (labels 1, 2, 7) in background 0.
std::vector<uint8_t> segments() {
  std::vector<uint8_t> v(size_t(kDims.x) * kDims.y * kDims.z, 0);
  for (uint32_t z = 0; z < kDims.z; ++z)
    for (uint32_t y = 0; y < kDims.y; ++y)
      for (uint32_t x = 0; x < kDims.x; ++x) {
        uint8_t label = 0;
        if (x < 10 && y < 10) label = 1;
        if (x >= 12 && z >= 6) label = 2;
        if (y >= 15 && z < 5) label = 7;
        v[x + size_t(kDims.x) * (y + size_t(kDims.y) * z)] = label;
      }
  return v;
}

std::string expectUsageError(const std::function<void()>& f, const std::string& words) {
  try {
    f();
    ADD_FAILURE() << "no UsageError; expected one saying '" << words << "'";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    return e.what();
  }
  return {};
}

TEST(Labels, ALabelMapIsRecordedReducedByModeAndSelectsEveryLabelButZero) {
  test::TempDir dir;
  const std::vector<uint8_t> v = segments();
  test::MemorySource source(v, kDims, VoxelType::kUInt8);
  BuildOptions opt;
  opt.labels = true;
  opt.levels = 3;
  const std::string path = dir.file("l.octv");
  buildOctreeVolume(source, path, opt);
  const auto f = OctvFile::open(path);
  EXPECT_TRUE(f->labels());
  ASSERT_EQ(f->levelCount(), 3);
  for (int k = 1; k < 3; ++k) {
    EXPECT_EQ(f->reduction(k), Reduction::kMode) << k;
    EXPECT_TRUE(f->levelOf(k).labels()) << k;
  }
  ASSERT_EQ(f->selections().size(), 1u);
  const format::SelectionRecord& s = f->selections()[0];
  EXPECT_STREQ(s.name, "labels");
  EXPECT_EQ(s.lo, 1.0);
  EXPECT_EQ(s.hi, 255.0);
  EXPECT_GT(s.nonEmptyVoxels, 0u);
  // The histogram counts the labels: one bin per value, 0 .. 7.
  ASSERT_TRUE(f->histogram());
  EXPECT_EQ(f->histogram()->counts.size(), 8u);
  EXPECT_EQ(f->histogram()->counts[3], 0u);
}

// The default selection of a label map, for each integer type, whatever the background.
TEST(Labels, TheDefaultSelectionIsLabelsOneUp) {
  BuildOptions opt;
  opt.labels = true;
  opt.background = 5;
  const std::pair<VoxelType, double> highest[] = {
      {VoxelType::kUInt8, 255}, {VoxelType::kUInt16, 65535}, {VoxelType::kInt16, 32767}};
  for (const auto& [type, hi] : highest) {
    const auto ranges = effectiveRanges(opt, type);
    ASSERT_EQ(ranges.size(), 1u);
    EXPECT_EQ(ranges[0].name, "labels");
    EXPECT_EQ(ranges[0].lo, 1.0);
    EXPECT_EQ(ranges[0].hi, hi);
  }
  opt.ranges = {RangeSpec{"seven", 7, 7}};  // given ranges are kept
  EXPECT_EQ(effectiveRanges(opt, VoxelType::kUInt8)[0].name, "seven");
  opt.labels = false;
  opt.ranges.clear();
  EXPECT_EQ(effectiveRanges(opt, VoxelType::kUInt8)[0].name, "all");
}

TEST(Labels, FloatVoxelsAreRefusedAndNothingIsWritten) {
  test::TempDir dir;
  const std::vector<float> v(size_t(kDims.x) * kDims.y * kDims.z, 1.0f);
  test::MemorySource source(v, kDims, VoxelType::kFloat32);
  BuildOptions opt;
  opt.labels = true;
  const std::string path = dir.file("f.octv");
  const std::string message = expectUsageError([&] { buildOctreeVolume(source, path, opt); },
                                               "--labels: memory holds float32 voxels");
  EXPECT_NE(message.find("uint8, uint16 or int16"), std::string::npos) << message;
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

TEST(Labels, ImplyModeAndRefuseAnotherReduction) {
  BuildOptions opt;
  EXPECT_EQ(effectiveReduction(opt), Reduction::kMean);
  opt.labels = true;
  EXPECT_EQ(effectiveReduction(opt), Reduction::kMode);

  test::TempDir dir;
  const std::vector<uint8_t> v = segments();
  test::MemorySource source(v, kDims, VoxelType::kUInt8);
  for (Reduction r : {Reduction::kMean, Reduction::kMax}) {
    opt.reduction = r;
    expectUsageError([&] { buildOctreeVolume(source, dir.file("l.octv"), opt); },
                     "with --labels: a label map's levels are made by mode");
  }
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
  opt.reduction = Reduction::kMode;  // said explicitly: the same as implied
  opt.levels = 2;
  buildOctreeVolume(source, dir.file("l.octv"), opt);
  EXPECT_EQ(OctvFile::open(dir.file("l.octv"))->reduction(1), Reduction::kMode);
}

// An input that says it holds labels is built as a label map without --labels: a
// NIfTI whose intent code is NIFTI_INTENT_LABEL (aal and brodmann in mricron-data say
// so), and an .octv label map rebuilt. --intensity overrides it, --labels with it is
// refused, and so is another --reduce, naming --intensity. Exporting a label map to
// NIfTI writes the intent back, so the round trip keeps the kind.
TEST(Labels, AnInputThatSaysItHoldsLabelsIsBuiltAsOne) {
  test::TempDir dir;
  const std::vector<uint8_t> v = segments();
  NiftiWriteHeader h;
  h.dims = kDims;
  h.labels = true;
  const std::string atlas = dir.file("atlas.nii");
  writeNifti1(atlas, h,
              [&](uint32_t z0, uint32_t nz, void* dst) {
                const size_t slice = size_t(kDims.x) * kDims.y;
                std::memcpy(dst, v.data() + z0 * slice, nz * slice);
              },
              {});
  auto build = [&](const std::string& in, const std::string& out, BuildOptions opt) {
    const auto source = openVolume(in, VolumeOverrides{});
    buildOctreeVolume(*source, out, opt);
    return OctvFile::open(out);
  };
  BuildOptions plain;
  plain.levels = 2;
  const auto f = build(atlas, dir.file("a.octv"), plain);
  EXPECT_TRUE(f->labels());
  EXPECT_TRUE(f->findSelection("labels"));
  EXPECT_EQ(f->reduction(1), Reduction::kMode);
  BuildOptions intensity = plain;
  intensity.intensity = true;
  EXPECT_FALSE(build(atlas, dir.file("i.octv"), intensity)->labels());
  BuildOptions both = intensity;
  both.labels = true;
  expectUsageError([&] { build(atlas, dir.file("x.octv"), both); }, "contradict");
  BuildOptions mean = plain;
  mean.reduction = Reduction::kMean;
  expectUsageError([&] { build(atlas, dir.file("x.octv"), mean); }, "--intensity");
  // Rebuilt from the .octv: still a label map.
  EXPECT_TRUE(build(dir.file("a.octv"), dir.file("b.octv"), plain)->labels());
  // Exported and read back: the intent code is there again.
  exportNifti(*f, dir.file("back.nii"), {}, std::nullopt, SpaceUnit::kUnknown);
  EXPECT_TRUE(openVolume(dir.file("back.nii"), VolumeOverrides{})->info().labels);
  exportNifti(*OctvFile::open(dir.file("i.octv")), dir.file("plain.nii"), {}, std::nullopt,
              SpaceUnit::kUnknown);
  EXPECT_FALSE(openVolume(dir.file("plain.nii"), VolumeOverrides{})->info().labels);
}

// A rebuilt .octv keeps its scaling to real units (HDF5's attributes do not hold it;
// the reader takes it from the header), so its --range is read in the same units.
TEST(Labels, ARebuiltOctvKeepsItsScaling) {
  test::TempDir dir;
  const std::vector<uint8_t> v = segments();
  test::MemorySource source(v, kDims, VoxelType::kUInt8);
  source.mutableInfo().sclSlope = 2;
  source.mutableInfo().sclInter = -10;
  BuildOptions opt;
  opt.levels = 1;
  buildOctreeVolume(source, dir.file("s.octv"), opt);
  const auto again = openVolume(dir.file("s.octv"), VolumeOverrides{});
  EXPECT_EQ(again->info().sclSlope, 2);
  EXPECT_EQ(again->info().sclInter, -10);
  EXPECT_FALSE(again->info().labels);
}

// The flags as octbuild and octvol.build() spell them: --reduce counts only when given.
TEST(Labels, FlagsGoThroughBuildFlags) {
  BuildFlags flags;
  flags.labels = true;
  BuildOptions opt = buildOptionsFromFlags(flags);
  EXPECT_TRUE(opt.labels);
  EXPECT_FALSE(opt.reduction);
  EXPECT_EQ(effectiveReduction(opt), Reduction::kMode);
  flags.reduce = "mean";
  opt = buildOptionsFromFlags(flags);
  EXPECT_EQ(opt.reduction, Reduction::kMean);  // refused by the build, naming both flags
  flags = BuildFlags{};
  EXPECT_EQ(effectiveReduction(buildOptionsFromFlags(flags)), Reduction::kMean);
}

}  // namespace
}  // namespace octvol
