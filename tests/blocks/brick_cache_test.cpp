// The brick cache holds what it promises: every padded value is the clamped voxel,
// every gradient the operator's at the clamped voxel (quantized), the transparency
// bits exactly the cells outside the support; loads stay within the budget, evict
// the least recently used unpinned brick, never a pinned one, and a brick built from
// decompressed neighbours equals one built from resident ones.
#include "lib/blocks/brick_cache.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

#include "format/error.h"
#include "format/reader.h"
#include "lib/build/builder.h"
#include "lib/shade/gradient.h"
#include "tests/memory_source.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

class BrickCacheTest : public testing::Test {
 protected:
  // Odd dims, so bricks at the far faces are partly outside the volume; values
  // distinct enough that a misplaced voxel shows.
  void build(const glm::u32vec3& d, int brickLog2, VoxelType type = VoxelType::kUInt16) {
    dims_ = glm::ivec3(d);
    values_.assign(size_t(d.x) * d.y * d.z, 0.0f);
    std::mt19937 rng(7);
    std::vector<uint16_t> u16(values_.size());
    std::vector<uint8_t> u8(values_.size());
    for (size_t i = 0; i < values_.size(); ++i) {
      const uint32_t x = uint32_t(i % d.x), y = uint32_t(i / d.x % d.y),
                     z = uint32_t(i / (d.x * d.y));
      // A smooth part (gradients of many directions) plus noise; zero in one corner.
      double v = 900 + 600 * std::sin(0.3 * x) * std::cos(0.2 * y + 0.1 * z) + double(rng() % 50);
      if (x < zeroCorner_ && y < zeroCorner_ && z < zeroCorner_) v = 0;
      u16[i] = uint16_t(v);
      u8[i] = uint8_t(u16[i] >> 4);
      values_[i] = type == VoxelType::kUInt8 ? float(u8[i]) : float(u16[i]);
    }
    BuildOptions opt;
    opt.brickLog2 = brickLog2;
    opt.overwrite = true;
    path_ = dir_.file("cache.octv");
    if (type == VoxelType::kUInt8) {
      test::MemorySource src(u8, d, type);
      buildOctreeVolume(src, path_, opt);
    } else {
      test::MemorySource src(u16, d, type);
      buildOctreeVolume(src, path_, opt);
    }
    file_ = format::OctvFile::open(path_);
  }
  float voxel(glm::ivec3 v) const {
    v = glm::clamp(v, glm::ivec3(0), dims_ - 1);
    return values_[(size_t(v.z) * dims_.y + size_t(v.y)) * dims_.x + size_t(v.x)];
  }
  template <class T>
  float padded(const PaddedBrick& b, const glm::ivec3& p) const {
    const size_t s = size_t(b.valueStride());
    return float(
        static_cast<const T*>(b.values)[(size_t(p.z) * s + size_t(p.y)) * s + size_t(p.x)]);
  }
  std::vector<uint32_t> allBricks() const {
    std::vector<uint32_t> v(file_->bricks().size());
    for (uint32_t i = 0; i < v.size(); ++i) v[i] = i;
    return v;
  }

  uint32_t zeroCorner_ = 5;  // voxels below it on every axis are 0
  test::TempDir dir_;
  std::string path_;
  glm::ivec3 dims_{0};
  std::vector<float> values_;
  std::unique_ptr<format::OctvFile> file_;
};

// Every padded value, apron and past-the-edge voxels included, is the clamped voxel;
// every gradient is the operator's at the clamped voxel, quantized (to within one
// step: the cache sums the operator's terms in another order).
// Bricks of 8^3 (one gradient tile) and 16^3 (8 tiles, some cut by the volume's edge).
TEST_F(BrickCacheTest, PaddedValuesAndGradientsAreThoseOfTheClampedVoxel) {
  for (int log2 : {3, 4})
    for (GradientOperator op :
         {GradientOperator::kZuckerHummel, GradientOperator::kCentralDifference}) {
      file_.reset();
      build({37, 21, 19}, log2);
      const FloatGridView grid{values_.data(), dims_};
      BrickCacheSetup cs;
      cs.gradient = op;
      BrickCache cache(*file_, cs);
      cache.prefetch(allBricks());
      const float unit = cache.gradientUnit();
      for (uint32_t i : allBricks()) {
        const BrickCache::Pin pin = cache.acquire(i);
        const PaddedBrick& b = pin.brick();
        ASSERT_EQ(b.edge, 1 << log2);
        const int P = b.valueStride(), G = b.cellStride();
        for (int z = 0; z < P; ++z)
          for (int y = 0; y < P; ++y)
            for (int x = 0; x < P; ++x)
              ASSERT_EQ(padded<uint16_t>(b, {x, y, z}), voxel(b.origin - 2 + glm::ivec3(x, y, z)))
                  << "brick " << i << " padded voxel " << x << "," << y << "," << z;
        for (int z = 0; z < G; ++z)
          for (int y = 0; y < G; ++y)
            for (int x = 0; x < G; ++x) {
              const glm::ivec3 u =
                  glm::clamp(b.origin - 1 + glm::ivec3(x, y, z), glm::ivec3(0), dims_ - 1);
              const glm::vec3 want = gradientAt(grid, u.x, u.y, u.z, op);
              const glm::vec3 got = pin.gradientAt(x, y, z);
              for (int a = 0; a < 3; ++a)
                ASSERT_NEAR(got[a], want[a], 1.01f * unit) << "brick " << i << " cell voxel " << x
                                                           << "," << y << "," << z << " axis " << a;
            }
      }
    }
}

// A cell is flagged exactly when its 8 corners all lie on one side of the support (beyond
// the rounding margin), and without flagTransparent nothing is.
TEST_F(BrickCacheTest, TransparencyBitsMarkExactlyTheCellsOutsideTheSupport) {
  build({29, 17, 23}, 3, VoxelType::kUInt8);
  BrickCacheSetup cs;
  cs.flagTransparent = true;
  cs.supportLo = 60;
  cs.supportHi = 70;
  BrickCache cache(*file_, cs);
  size_t flagged = 0, cells = 0;
  for (uint32_t i : allBricks()) {
    const BrickCache::Pin pin = cache.acquire(i);
    const PaddedBrick& b = pin.brick();
    ASSERT_NE(b.transparent, nullptr);
    const int G = b.cellStride();
    for (int z = 0; z < G; ++z)
      for (int y = 0; y < G; ++y)
        for (int x = 0; x < G; ++x) {
          const glm::ivec3 lo = b.origin - 1 + glm::ivec3(x, y, z);
          // All below or all above: a cell straddling the support interpolates into it.
          bool below = true, above = true;
          for (int c = 0; c < 8; ++c) {
            const float v = voxel(lo + glm::ivec3(c & 1, c >> 1 & 1, c >> 2 & 1));
            below &= v < 60 - 0.2f;
            above &= v > 70 + 0.2f;
          }
          const bool allOutside = below || above;
          const size_t cell = (size_t(z) * G + size_t(y)) * G + size_t(x);
          const bool bit = b.transparent[cell >> 6] >> (cell & 63) & 1;
          ASSERT_EQ(bit, allOutside) << "brick " << i << " cell " << x << "," << y << "," << z;
          flagged += bit;
          ++cells;
        }
  }
  EXPECT_GT(flagged, 0u);
  EXPECT_LT(flagged, cells);
  BrickCache plain(*file_, BrickCacheSetup{});
  EXPECT_EQ(plain.acquire(0).brick().transparent, nullptr);
}

// A cell whose 8 corners hold one value at or below zeroBelow (a ramp's background)
// is flagged though the value lies in the support; a cell mixing it with others is
// not. A region's bit is set exactly when every cell of it the brick has is flagged.
TEST_F(BrickCacheTest, UniformCellsOfATransparentValueAndTheirRegionsAreFlagged) {
  zeroCorner_ = 12;  // more than one region of cells
  build({29, 17, 23}, 4, VoxelType::kUInt8);
  BrickCacheSetup cs;
  cs.flagTransparent = true;
  cs.supportLo = 0;
  cs.supportHi = 255;
  cs.zeroBelow = 0;
  BrickCache cache(*file_, cs);
  size_t flagged = 0, regionsFlagged = 0;
  for (uint32_t i : allBricks()) {
    const BrickCache::Pin pin = cache.acquire(i);
    const PaddedBrick& b = pin.brick();
    ASSERT_NE(b.transparentRegions, nullptr);
    const int G = b.cellStride(), R = b.regionStride(), K = PaddedBrick::kRegionCells;
    std::vector<bool> regionAll(size_t(R) * R * R, true);
    for (int z = 0; z < G; ++z)
      for (int y = 0; y < G; ++y)
        for (int x = 0; x < G; ++x) {
          const glm::ivec3 lo = b.origin - 1 + glm::ivec3(x, y, z);
          bool allZero = true;
          for (int c = 0; c < 8; ++c)
            allZero &= voxel(lo + glm::ivec3(c & 1, c >> 1 & 1, c >> 2 & 1)) == 0.0f;
          const size_t cell = (size_t(z) * G + size_t(y)) * G + size_t(x);
          const bool bit = b.transparent[cell >> 6] >> (cell & 63) & 1;
          ASSERT_EQ(bit, allZero) << "brick " << i << " cell " << x << "," << y << "," << z;
          flagged += bit;
          const size_t region = (size_t(z / K) * R + size_t(y / K)) * R + size_t(x / K);
          const bool copy = b.cellInTransparentRegion[cell >> 6] >> (cell & 63) & 1;
          const bool own = b.transparentRegions[region >> 6] >> (region & 63) & 1;
          ASSERT_EQ(copy, own) << "brick " << i << " cell " << x << "," << y << "," << z;
          if (!bit) regionAll[(size_t(z / K) * R + size_t(y / K)) * R + size_t(x / K)] = false;
        }
    for (size_t r = 0; r < regionAll.size(); ++r) {
      const bool bit = b.transparentRegions[r >> 6] >> (r & 63) & 1;
      ASSERT_EQ(bit, bool(regionAll[r])) << "brick " << i << " region " << r;
      regionsFlagged += bit;
    }
  }
  EXPECT_GT(flagged, 0u);  // the zero corner of the volume
  EXPECT_GT(regionsFlagged, 0u);
}

// With room for three bricks, a fourth evicts the least recently used one that is not
// pinned; a pinned brick survives any number of loads; the budget holds throughout
// (beside the pinned brick).
TEST_F(BrickCacheTest, EvictsTheLeastRecentlyUsedUnpinnedBrick) {
  build({32, 32, 32}, 3);
  BrickCacheSetup probe;
  const uint64_t bytes = BrickCache(*file_, probe).brickBytes();
  BrickCacheSetup cs;
  cs.budgetBytes = 3 * bytes;
  BrickCache cache(*file_, cs);
  (void)cache.acquire(0);
  (void)cache.acquire(1);
  (void)cache.acquire(2);
  EXPECT_TRUE(cache.resident(0) && cache.resident(1) && cache.resident(2));
  (void)cache.acquire(0);  // 1 is now the least recent
  (void)cache.acquire(3);
  EXPECT_FALSE(cache.resident(1));
  EXPECT_TRUE(cache.resident(0) && cache.resident(2) && cache.resident(3));
  EXPECT_EQ(cache.stats().bricksEvicted, 1u);
  {
    const BrickCache::Pin held = cache.acquire(5);
    for (uint32_t i = 6; i < 40; ++i) {
      (void)cache.acquire(i);
      EXPECT_TRUE(cache.resident(5)) << "pinned brick 5 evicted while loading " << i;
      EXPECT_LE(cache.stats().residentBytes, 3 * bytes + bytes);
    }
  }
  EXPECT_LE(cache.stats().residentBytes, 3 * bytes);
  EXPECT_LE(cache.stats().peakResidentBytes, 4 * bytes);
  // Gradient tiles count in the same budget.
  (void)cache.acquire(7).gradientTile(0);
  EXPECT_LE(cache.stats().residentBytes, 3 * bytes);
  EXPECT_EQ(cache.stats().gradientTiles, 1u);
}

// prefetch() loads what fits in the budget, front of the list first; bricks built one
// at a time from decompressed neighbours equal bricks built together in one batch.
TEST_F(BrickCacheTest, PrefetchFillsTheBudgetAndSingleLoadsAgreeWithBatches) {
  build({40, 24, 24}, 3);
  BrickCache all(*file_, BrickCacheSetup{});
  all.prefetch(allBricks());
  EXPECT_EQ(all.stats().bricksLoaded, allBricks().size());
  const uint64_t bytes = all.brickBytes();
  BrickCacheSetup cs;
  cs.budgetBytes = 4 * bytes;
  BrickCache small(*file_, cs);
  std::vector<uint32_t> want = {9, 3, 20, 11, 30, 2};
  small.prefetch(want);
  EXPECT_EQ(small.stats().bricksLoaded, 4u);
  for (size_t k = 0; k < 4; ++k) EXPECT_TRUE(small.resident(want[k])) << want[k];
  EXPECT_FALSE(small.resident(30));
  for (uint32_t i : allBricks()) {
    const BrickCache::Pin a = all.acquire(i), b = small.acquire(i);
    const size_t n = size_t(a.brick().valueStride());
    ASSERT_EQ(std::memcmp(a.brick().values, b.brick().values, n * n * n * sizeof(uint16_t)), 0)
        << "brick " << i;
    const int g = a.brick().cellStride();
    for (int z = 0; z < g; ++z)
      for (int y = 0; y < g; ++y)
        for (int x = 0; x < g; ++x)
          ASSERT_EQ(a.gradientAt(x, y, z), b.gradientAt(x, y, z))
              << "brick " << i << " voxel " << x << "," << y << "," << z;
  }
  EXPECT_GT(small.stats().bricksEvicted, 0u);
}

// A damaged brick is a FormatError from acquire(), and the cache stays usable.
TEST_F(BrickCacheTest, DamagedBrickIsAFormatErrorAndTheCacheRecovers) {
  build({32, 32, 32}, 3);
  uint64_t victim = 0;
  for (uint64_t i = 0; i < file_->bricks().size(); ++i)
    if (!(file_->bricks()[i].flags & format::kBrickFill) && file_->bricks()[i].bytes > 8)
      victim = i;
  const format::BrickRef ref = file_->bricks()[victim];
  file_.reset();
  std::vector<uint8_t> bytes = test::readFile(path_);
  bytes[ref.offset + ref.bytes / 2] ^= 0x5a;
  test::writeFile(path_, bytes);
  file_ = format::OctvFile::open(path_);
  BrickCache cache(*file_, BrickCacheSetup{});
  EXPECT_THROW((void)cache.acquire(uint32_t(victim)), FormatError);
  EXPECT_THROW((void)cache.acquire(uint32_t(victim)), FormatError);
  // A brick that is not the victim's neighbour (its apron does not read the victim).
  const glm::u32vec3 g = file_->brickGrid();
  const glm::u32vec3 vc(victim % g.x, victim / g.x % g.y, victim / (g.x * g.y));
  const glm::u32vec3 far(vc.x >= 2 ? 0 : g.x - 1, vc.y >= 2 ? 0 : g.y - 1, vc.z >= 2 ? 0 : g.z - 1);
  EXPECT_NO_THROW((void)cache.acquire(uint32_t(file_->brickIndex(far))).gradientAt(1, 1, 1));
  std::vector<uint32_t> list = {uint32_t(victim)};
  EXPECT_THROW(cache.prefetch(list), FormatError);
  EXPECT_FALSE(cache.resident(uint32_t(victim)));
}

}  // namespace
}  // namespace octvol
