// Block selection, end to end through octbuild's library call and the reader:
// every stored selection obeys the rule, on random and structured volumes.
#include "lib/select/region_selector.h"

#include <gtest/gtest-spi.h>
#include <gtest/gtest.h>

#include <cmath>
#include <functional>
#include <random>

#include "format/reader.h"
#include "lib/build/builder.h"
#include "tests/memory_source.h"
#include "tests/selection_check.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

// Random spheres of random values over a background of 0, plus sparse noise.
template <class T>
std::vector<T> blobs(const glm::u32vec3& d, uint64_t seed, double maxValue, int count) {
  std::mt19937_64 rng(seed);
  std::vector<T> v(size_t(d.x) * d.y * d.z, T(0));
  std::uniform_real_distribution<double> u(0, 1);
  for (int i = 0; i < count; ++i) {
    const double cx = u(rng) * d.x, cy = u(rng) * d.y, cz = u(rng) * d.z;
    const double r = 1 + u(rng) * 0.25 * std::max({d.x, d.y, d.z});
    const double value = 1 + u(rng) * (maxValue - 1);
    for (uint32_t z = 0; z < d.z; ++z)
      for (uint32_t y = 0; y < d.y; ++y)
        for (uint32_t x = 0; x < d.x; ++x) {
          const double dist = std::hypot(x - cx, y - cy, z - cz);
          if (dist < r) v[x + size_t(d.x) * (y + size_t(d.y) * z)] = T(value * (1 - dist / r));
        }
  }
  for (size_t i = 0; i < v.size(); i += 997) v[i] = T(u(rng) * maxValue);
  return v;
}

template <class T>
void checkAllSelections(const std::vector<T>& v, const glm::u32vec3& d, VoxelType type,
                        BuildOptions opt) {
  test::TempDir dir;
  test::MemorySource src(v, d, type);
  const std::string path = dir.file("v.octv");
  buildOctreeVolume(src, path, opt);
  auto f = format::OctvFile::open(path);
  const auto ranges = effectiveRanges(opt, type);
  ASSERT_EQ(f->selections().size(), ranges.size());
  for (size_t i = 0; i < ranges.size(); ++i) {
    SCOPED_TRACE("range " + ranges[i].name);
    const format::SelectionRecord& rec = f->selections()[i];
    EXPECT_EQ(rec.lo, ranges[i].lo);
    EXPECT_EQ(rec.hi, ranges[i].hi);
    test::checkSelection(test::nonEmptyMask(v, d, ranges[i].lo, ranges[i].hi), d, f->blocks(rec),
                         rec, opt.ratios);
  }
}

TEST(BlockSelection, RandomBlobsUInt8OddDims) {
  for (uint64_t seed = 1; seed <= 4; ++seed) {
    const glm::u32vec3 d(37 + seed * 11, 29 + seed * 5, 41);
    BuildOptions opt;
    opt.ranges = {parseRangeSpec("a=1:255"), parseRangeSpec("mid=60:120"),
                  parseRangeSpec("top=200:255")};
    checkAllSelections(blobs<uint8_t>(d, seed, 255, 6), d, VoxelType::kUInt8, opt);
  }
}

TEST(BlockSelection, Int16NegativeRangesAndStraddling) {
  // Values that jump across a range without landing in it still make their
  // neighbourhood non-empty (a trilinear sample between them passes through it).
  const glm::u32vec3 d(30, 30, 30);
  std::vector<int16_t> v(size_t(d.x) * d.y * d.z, int16_t(-1000));
  for (uint32_t z = 10; z < 20; ++z)
    for (uint32_t y = 0; y < 30; ++y) v[15 + d.x * (y + d.y * z)] = 1000;
  BuildOptions opt;
  opt.background = -1000;
  opt.ranges = {parseRangeSpec("gap=-10:10"), parseRangeSpec("low=-1000:-999")};
  checkAllSelections(v, d, VoxelType::kInt16, opt);
  test::TempDir dir;
  test::MemorySource src(v, d, VoxelType::kInt16);
  buildOctreeVolume(src, dir.file("g.octv"), opt);
  auto f = format::OctvFile::open(dir.file("g.octv"));
  EXPECT_GT(f->selections()[0].nonEmptyVoxels, 0u);
}

TEST(BlockSelection, UInt16CustomRatiosLargeAndTinyBlocks) {
  const glm::u32vec3 d(70, 65, 66);
  BuildOptions opt;
  opt.ratios = BlockRatios::parse("64:0.2,32:0.3,16:0.5,8:0.6,4:0.9,2:1");
  opt.ranges = {parseRangeSpec("all=1:65535"), parseRangeSpec("hi=30000:65535")};
  checkAllSelections(blobs<uint16_t>(d, 7, 60000, 5), d, VoxelType::kUInt16, opt);
}

TEST(BlockSelection, SmallBricksAndThinSlab) {
  BuildOptions opt;
  opt.brickLog2 = 3;  // slabs (32) hold several brick layers
  opt.ranges = {parseRangeSpec("x=1:255")};
  const glm::u32vec3 slab(1, 45, 40);
  checkAllSelections(blobs<uint8_t>(slab, 3, 255, 4), slab, VoxelType::kUInt8, opt);
  const glm::u32vec3 tall(9, 10, 130);
  checkAllSelections(blobs<uint8_t>(tall, 4, 255, 8), tall, VoxelType::kUInt8, opt);
}

TEST(BlockSelection, FloatWithNaNTreatedAsEmpty) {
  const glm::u32vec3 d(33, 34, 35);
  std::vector<float> v = blobs<float>(d, 11, 1.0, 5);
  for (size_t i = 0; i < v.size(); i += 13) v[i] = std::nanf("");
  BuildOptions opt;
  opt.nan = NanPolicy::kEmpty;
  opt.ranges = {parseRangeSpec("f=0.25:0.75")};
  checkAllSelections(v, d, VoxelType::kFloat32, opt);
}

TEST(BlockSelection, EmptyAndFullVolumes) {
  const glm::u32vec3 d(20, 21, 22);
  BuildOptions opt;
  opt.ranges = {parseRangeSpec("r=10:20")};
  std::vector<uint8_t> empty(size_t(d.x) * d.y * d.z, 0);
  checkAllSelections(empty, d, VoxelType::kUInt8, opt);
  std::vector<uint8_t> full(size_t(d.x) * d.y * d.z, 15);
  checkAllSelections(full, d, VoxelType::kUInt8, opt);
  // A full volume is covered by the largest blocks that fit its octants.
  test::TempDir dir;
  test::MemorySource src(full, d, VoxelType::kUInt8);
  buildOctreeVolume(src, dir.file("f.octv"), opt);
  auto f = format::OctvFile::open(dir.file("f.octv"));
  EXPECT_EQ(f->selections()[0].blockCount, 1u);
  EXPECT_EQ(f->selections()[0].coveredVoxels, uint64_t(d.x) * d.y * d.z);
}

TEST(BlockSelection, ClassifierMatchesComparisons) {
  RangeClassifier<int16_t> c(-5, 7);
  EXPECT_EQ(c(-6), 1);
  EXPECT_EQ(c(-5), 2);
  EXPECT_EQ(c(7), 2);
  EXPECT_EQ(c(8), 4);
  RangeClassifier<float> f(0.5, 0.5);
  EXPECT_EQ(f(std::nanf("")), 0);
  EXPECT_EQ(f(0.5f), 2);
  EXPECT_EQ(f(std::nextafter(0.5f, 1.0f)), 4);
}

TEST(BlockSelection, VoxelsInVolumeClipsAtFaces) {
  EXPECT_EQ(voxelsInVolume({0, 0, 0}, 8, {5, 8, 20}), 5u * 8 * 8);
  EXPECT_EQ(voxelsInVolume({8, 0, 16}, 8, {5, 8, 20}), 0u);
  EXPECT_EQ(voxelsInVolume({0, 0, 16}, 8, {5, 8, 20}), 5u * 8 * 4);
}

}  // namespace
}  // namespace octvol

namespace octvol {
namespace {

int failuresOf(const std::function<void()>& f) {
  testing::TestPartResultArray results;
  {
    testing::ScopedFakeTestPartResultReporter reporter(
        testing::ScopedFakeTestPartResultReporter::INTERCEPT_ONLY_CURRENT_THREAD, &results);
    f();
  }
  return results.size();
}

// The checker itself must be able to fail: a selection missing one block, or with a
// block that breaks its r, is caught.
TEST(BlockSelection, CheckerCatchesBrokenSelections) {
  const glm::u32vec3 d(40, 40, 40);
  std::vector<uint8_t> v = blobs<uint8_t>(d, 5, 255, 6);
  test::TempDir dir;
  test::MemorySource src(v, d, VoxelType::kUInt8);
  BuildOptions opt;
  buildOctreeVolume(src, dir.file("c.octv"), opt);
  auto f = format::OctvFile::open(dir.file("c.octv"));
  const format::SelectionRecord& rec = f->selections()[0];
  const auto mask = test::nonEmptyMask(v, d, rec.lo, rec.hi);
  std::vector<format::BlockRecord> blocks(f->blocks(rec).begin(), f->blocks(rec).end());
  ASSERT_GT(blocks.size(), 2u);
  std::vector<format::BlockRecord> missing(blocks.begin() + 1, blocks.end());
  EXPECT_GT(failuresOf([&] { test::checkSelection(mask, d, missing, rec, opt.ratios); }), 0);
  BlockRatios strict = opt.ratios;
  strict.r[3] = strict.r[4] = strict.r[5] = 0.01f;
  EXPECT_GT(failuresOf([&] { test::checkSelection(mask, d, blocks, rec, strict); }), 0);
  EXPECT_EQ(failuresOf([&] { test::checkSelection(mask, d, blocks, rec, opt.ratios); }), 0);
}

}  // namespace
}  // namespace octvol
