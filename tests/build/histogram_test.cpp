// octbuild's value histogram (format 1.4), counted while it streams: against a count of
// every voxel at the rule's layout, made here from the whole volume, for each voxel type,
// with value ranges that grow from slab to slab (so counted bins merge), NaN and Inf,
// other slab sizes and one thread; percentiles of volumes whose exact percentiles are
// known; every level reports level 0's.
#include <gtest/gtest.h>
#include <tbb/global_control.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <memory>
#include <vector>

#include "format/reader.h"
#include "format/value_histogram.h"
#include "lib/build/builder.h"
#include "tests/memory_source.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

using format::OctvFile;

// The histogram of `v` by the rule of value_histogram.h, from all of it at once.
template <class T>
format::ValueHistogram countAll(const std::vector<T>& v) {
  format::ValueHistogram h;
  h.integral = std::is_integral_v<T>;
  double lo = std::numeric_limits<double>::infinity(), hi = -lo;
  for (T x : v)
    if (std::isfinite(double(x))) lo = std::min(lo, double(x)), hi = std::max(hi, double(x));
  for (T x : v) {
    if (std::isnan(double(x))) ++h.nanVoxels;
    if (std::isinf(double(x))) ++(x > 0 ? h.posInfVoxels : h.negInfVoxels);
  }
  if (lo > hi) {
    h.valueMin = h.valueMax = std::nan("");
    return h;
  }
  const format::BinLayout l = format::binLayoutFor(lo, hi, h.integral);
  h.log2Width = l.log2Width;
  h.firstBin = l.first;
  h.valueMin = lo;
  h.valueMax = hi;
  h.counts.assign(l.count, 0);
  for (T x : v)
    if (std::isfinite(double(x)))
      ++h.counts[size_t(*format::binOf(double(x), l.log2Width) - l.first)];
  return h;
}

template <class T>
std::unique_ptr<OctvFile> build(const test::TempDir& dir, const std::vector<T>& v,
                                const glm::u32vec3& dims, VoxelType type, BuildOptions opt = {}) {
  test::MemorySource source(v, dims, type);
  opt.overwrite = true;
  opt.nan = NanPolicy::kEmpty;
  const std::string path = dir.file("h.octv");
  buildOctreeVolume(source, path, opt);
  return OctvFile::open(path);
}

void expectCounts(const OctvFile& f, const format::ValueHistogram& want) {
  ASSERT_TRUE(f.histogram());
  const format::Histogram& got = *f.histogram();
  EXPECT_EQ(got.log2Width, want.log2Width);
  EXPECT_EQ(got.firstBin, want.firstBin);
  EXPECT_EQ(std::vector<uint64_t>(got.counts.begin(), got.counts.end()), want.counts);
  EXPECT_EQ(got.integral, want.integral);
  EXPECT_EQ(got.nanVoxels, want.nanVoxels);
  EXPECT_EQ(got.posInfVoxels, want.posInfVoxels);
  EXPECT_EQ(got.negInfVoxels, want.negInfVoxels);
}

// The exact percentile (NumPy's "inverted_cdf") of the finite voxels.
template <class T>
double exactPercentile(const std::vector<T>& v, double fraction) {
  std::vector<double> sorted;
  for (T x : v)
    if (std::isfinite(double(x))) sorted.push_back(double(x));
  std::sort(sorted.begin(), sorted.end());
  const size_t i = size_t(std::ceil(fraction * double(sorted.size())));
  return sorted[i == 0 ? 0 : i - 1];
}

const glm::u32vec3 kDims(37, 21, 100);  // four slabs of 32 slices, the last one short

size_t voxelCount(const glm::u32vec3& d) { return size_t(d.x) * d.y * d.z; }

// Values whose range widens with z by orders of magnitude on both sides, so that each
// slab merges the bins counted before it; NaN, +Inf and -Inf sprinkled in.
std::vector<float> growingFloats(const glm::u32vec3& d) {
  std::vector<float> v(voxelCount(d));
  for (size_t i = 0; i < v.size(); ++i) {
    const uint32_t z = uint32_t(i / (size_t(d.x) * d.y));
    const double u = double((i * 2654435761u) % 10007) / 10007.0 - 0.3;
    v[i] = float(u * std::pow(10.0, double(z) / 12.0));
    if (i % 977 == 5) v[i] = std::numeric_limits<float>::quiet_NaN();
    if (i % 1511 == 7) v[i] = std::numeric_limits<float>::infinity();
    if (i % 2003 == 9) v[i] = -std::numeric_limits<float>::infinity();
  }
  return v;
}

TEST(ValueHistogram, FloatCountsAreThoseOfTheWholeVolumeAsTheRangeGrows) {
  test::TempDir dir;
  const std::vector<float> v = growingFloats(kDims);
  const format::ValueHistogram want = countAll(v);
  EXPECT_GT(want.nanVoxels, 0u);
  EXPECT_GT(want.posInfVoxels, 0u);
  EXPECT_GT(want.negInfVoxels, 0u);
  const auto f = build(dir, v, kDims, VoxelType::kFloat32);
  expectCounts(*f, want);
  EXPECT_EQ(f->header().nanVoxels, want.nanVoxels + want.posInfVoxels + want.negInfVoxels);
  EXPECT_EQ(f->histogram()->valueMin, f->header().valueMin);
  for (double p : {0.0, 0.01, 0.25, 0.5, 0.9, 0.99, 1.0}) {
    const double exact = exactPercentile(v, p), got = *f->valuePercentile(p);
    EXPECT_LE(std::abs(got - exact), f->histogram()->binWidth()) << p;
  }
}

TEST(ValueHistogram, IntegerCountsAreThoseOfTheWholeVolumeAsTheRangeGrows) {
  test::TempDir dir;
  std::vector<int16_t> v(voxelCount(kDims));
  for (size_t i = 0; i < v.size(); ++i) {
    const uint32_t z = uint32_t(i / (size_t(kDims.x) * kDims.y));
    const int64_t spread = int64_t(3) << (z / 8);  // 3 in the first slab, 24576 in the last
    v[i] = int16_t(int64_t((i * 2654435761u) % 10007) % (2 * spread + 1) - spread);
  }
  expectCounts(*build(dir, v, kDims, VoxelType::kInt16), countAll(v));
  std::vector<uint16_t> u(voxelCount(kDims));
  for (size_t i = 0; i < u.size(); ++i) u[i] = uint16_t(v[i] + 30000);
  expectCounts(*build(dir, u, kDims, VoxelType::kUInt16), countAll(u));
}

// The same counts whatever the slab (64 slices for 64^3 blocks, 128 for 128^3 bricks)
// and with one thread.
TEST(ValueHistogram, SlabsAndThreadsDoNotChangeTheCounts) {
  test::TempDir dir;
  const std::vector<float> v = growingFloats(kDims);
  const format::ValueHistogram want = countAll(v);
  BuildOptions wideRegions;
  wideRegions.ratios = BlockRatios::parse("64:0.3,32:0.4,16:0.5,8:0.6,4:1");
  expectCounts(*build(dir, v, kDims, VoxelType::kFloat32, wideRegions), want);
  BuildOptions bigBricks;
  bigBricks.brickLog2 = 7;
  expectCounts(*build(dir, v, kDims, VoxelType::kFloat32, bigBricks), want);
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  expectCounts(*build(dir, v, kDims, VoxelType::kFloat32), want);
}

// Every uint8 volume has one bin per value: its percentiles are exact.
TEST(ValueHistogram, Uint8PercentilesAreExact) {
  test::TempDir dir;
  std::vector<uint8_t> v = test::randomBytes(voxelCount(kDims), 3);
  for (size_t i = 0; i < v.size(); i += 3) v[i] = uint8_t(v[i] / 4 + 40);  // not uniform
  const auto f = build(dir, v, kDims, VoxelType::kUInt8);
  ASSERT_TRUE(f->histogram());
  EXPECT_EQ(f->histogram()->binWidth(), 1.0);
  expectCounts(*f, countAll(v));
  for (int i = 0; i <= 1000; ++i) {
    const double p = i / 1000.0;
    EXPECT_EQ(*f->valuePercentile(p), exactPercentile(v, p)) << p;
  }
}

// A ramp over x: the percentile p of a ramp 0 .. n-1 with m voxels per value is the
// smallest v with m (v + 1) >= p n m, i.e. ceil(p n) - 1.
TEST(ValueHistogram, RampPercentilesAreWhereTheRampSaysWithinABin) {
  test::TempDir dir;
  const glm::u32vec3 d(3000, 2, 2);
  std::vector<uint16_t> u(voxelCount(d));
  std::vector<float> f(voxelCount(d));
  for (size_t i = 0; i < u.size(); ++i) {
    u[i] = uint16_t(i % d.x * 20);          // 0 .. 59980 in steps of 20: bins of 32
    f[i] = float(i % d.x) * 0.25f - 100.f;  // -100 .. 649.75
  }
  const auto fu = build(dir, u, d, VoxelType::kUInt16);
  EXPECT_EQ(fu->histogram()->binWidth(), 32.0);
  for (double p : {0.001, 0.01, 0.1, 0.5, 0.77, 0.99, 1.0}) {
    const double exact = 20.0 * (std::ceil(p * d.x) - 1);
    EXPECT_EQ(exactPercentile(u, p), exact);
    EXPECT_LE(std::abs(*fu->valuePercentile(p) - exact), 31.0) << p;
  }
  const auto ff = build(dir, f, d, VoxelType::kFloat32);
  const double width = ff->histogram()->binWidth();
  EXPECT_EQ(width, 0.5);  // 749.75 / 2048 < 0.5: 1500 bins
  for (double p : {0.001, 0.01, 0.1, 0.5, 0.77, 0.99, 1.0}) {
    const double exact = 0.25 * (std::ceil(p * d.x) - 1) - 100.0;
    EXPECT_EQ(exactPercentile(f, p), exact);
    EXPECT_LE(std::abs(*ff->valuePercentile(p) - exact), width) << p;
  }
}

TEST(ValueHistogram, EveryLevelReportsLevelZerosHistogram) {
  test::TempDir dir;
  const std::vector<uint8_t> v = test::randomBytes(voxelCount(kDims), 9);
  BuildOptions opt;
  opt.levels = 3;
  const auto f = build(dir, v, kDims, VoxelType::kUInt8, opt);
  ASSERT_EQ(f->levelCount(), 3);
  for (int k = 1; k < 3; ++k) {
    const OctvFile& l = f->levelOf(k);
    ASSERT_TRUE(l.histogram());
    EXPECT_EQ(l.histogram()->counts.data(), f->histogram()->counts.data());
    EXPECT_EQ(l.histogram()->valueVoxels(), voxelCount(kDims));
    EXPECT_EQ(*l.valuePercentile(0.5), *f->valuePercentile(0.5));
  }
}

TEST(ValueHistogram, ConstantAndAllNaNVolumes) {
  test::TempDir dir;
  const std::vector<uint16_t> zeros(voxelCount(kDims), 0);  // every brick a fill brick
  const auto z = build(dir, zeros, kDims, VoxelType::kUInt16);
  ASSERT_TRUE(z->histogram());
  ASSERT_EQ(z->histogram()->counts.size(), 1u);
  EXPECT_EQ(z->histogram()->counts[0], voxelCount(kDims));
  EXPECT_EQ(*z->valuePercentile(0.3), 0.0);

  const std::vector<float> nans(voxelCount(kDims), std::numeric_limits<float>::quiet_NaN());
  const auto n = build(dir, nans, kDims, VoxelType::kFloat32);
  ASSERT_TRUE(n->histogram());
  EXPECT_TRUE(n->histogram()->counts.empty());
  EXPECT_EQ(n->histogram()->nanVoxels, voxelCount(kDims));
  EXPECT_FALSE(n->valuePercentile(0.5));
}

}  // namespace
}  // namespace octvol
