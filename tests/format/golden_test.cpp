// Files written by format 1.0, 1.1, 1.3 and 1.4 stay readable: the golden files in tests/golden/
// were made once (tests/golden/README.md) and are never regenerated. Every header field, every
// voxel (against the formula the file was made from), the octree's min/max, the brick flags and
// the selection tables as recorded when the files were made. 1.0 and 1.1 files are one level
// each; the 1.3 file has a coarser level and the world extension; the 1.4 file is a label map
// with the value histogram.
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstdlib>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>
#include <type_traits>
#include <vector>

#include "format/error.h"
#include "format/reader.h"
#include "format/version.h"

namespace octvol {
namespace {

using format::OctvFile;

std::string goldenPath(const char* name) {
  return std::string(OCTVOL_SOURCE_DIR) + "/tests/golden/" + name;
}

// ---- The formulas of tests/golden/make_v1_0.py ----

const glm::u32vec3 kUint8Dims{13, 11, 9};
const glm::u32vec3 kFloatDims{9, 8, 10};

uint8_t uint8Value(uint32_t x, uint32_t y, uint32_t z) {
  if (x < 8 && y < 8 && z < 8) return 0;
  if (x >= 8 && y >= 8 && z >= 8) return 77;
  return uint8_t((x * 7 + y * 3 + z * 5) % 200);
}

bool isFloatNaN(uint32_t x, uint32_t y, uint32_t z) {
  return (x == 1 && y == 2 && z == 3) || (x == 8 && y == 7 && z == 9);
}

uint32_t float32Bits(uint32_t x, uint32_t y, uint32_t z) {
  if (isFloatNaN(x, y, z)) return 0x7FC00000u;
  const float v = float(int(x) * 4 - int(y) * 3 + int(z) * 2) * 0.125f;
  uint32_t bits;
  std::memcpy(&bits, &v, 4);
  return bits;
}

float float32Value(uint32_t x, uint32_t y, uint32_t z) {
  const uint32_t bits = float32Bits(x, y, z);
  float v;
  std::memcpy(&v, &bits, 4);
  return v;
}

// ---- Checks shared by both files ----

template <class Value>
void expectVoxelsMatch(const OctvFile& f, Value value) {
  const glm::u32vec3 grid = f.brickGrid();
  const uint32_t b = f.brickSize();
  const size_t vb = format::voxelBytes(f.voxelType());
  std::vector<uint8_t> brick(f.brickBytes());
  size_t mismatches = 0;
  for (uint32_t bz = 0; bz < grid.z; ++bz)
    for (uint32_t by = 0; by < grid.y; ++by)
      for (uint32_t bx = 0; bx < grid.x; ++bx) {
        const glm::u32vec3 id{bx, by, bz};
        f.readBrick(f.brickIndex(id), brick.data());
        const glm::u32vec3 ext = format::brickExtent(f, id);
        for (uint32_t z = 0; z < ext.z; ++z)
          for (uint32_t y = 0; y < ext.y; ++y)
            for (uint32_t x = 0; x < ext.x; ++x) {
              const auto want = value(bx * b + x, by * b + y, bz * b + z);
              std::remove_cv_t<decltype(want)> got;
              std::memcpy(&got, &brick[((size_t(z) * b + y) * b + x) * vb], sizeof(got));
              if (got != want && ++mismatches <= 5)
                ADD_FAILURE() << "voxel (" << bx * b + x << ", " << by * b + y << ", " << bz * b + z
                              << "): " << +got << " != " << +want;
            }
      }
  EXPECT_EQ(mismatches, 0u);
}

// Walks the octree from the root and checks each node's min/max and flags against
// the voxels it covers (NaN ignored); counts nodes reached.
template <class Value>
void checkNode(const OctvFile& f, uint32_t i, const glm::u32vec3& origin, uint32_t size,
               Value value, size_t& reached) {
  ++reached;
  const format::Node& n = f.nodes()[i];
  const glm::u32vec3 d = f.dims();
  float mn = std::numeric_limits<float>::infinity(), mx = -mn;
  bool any = false, anyNaN = false, allNaN = true;
  for (uint32_t z = origin.z; z < std::min(origin.z + size, d.z); ++z)
    for (uint32_t y = origin.y; y < std::min(origin.y + size, d.y); ++y)
      for (uint32_t x = origin.x; x < std::min(origin.x + size, d.x); ++x) {
        const float v = float(value(x, y, z));
        any = true;
        if (std::isnan(v)) {
          anyNaN = true;
          continue;
        }
        allNaN = false;
        mn = std::min(mn, v);
        mx = std::max(mx, v);
      }
  const std::string where = "node " + std::to_string(i) + " at (" + std::to_string(origin.x) + "," +
                            std::to_string(origin.y) + "," + std::to_string(origin.z) + ") size " +
                            std::to_string(size);
  if (!any) {
    EXPECT_TRUE(n.flags & format::kNodeOutside) << where;
    EXPECT_EQ(n.firstChild, format::kNoChildren) << where;
    EXPECT_EQ(n.min, std::numeric_limits<float>::infinity()) << where;
    EXPECT_EQ(n.max, -std::numeric_limits<float>::infinity()) << where;
    return;
  }
  EXPECT_FALSE(n.flags & format::kNodeOutside) << where;
  EXPECT_EQ(bool(n.flags & format::kNodeHasNaN), anyNaN) << where;
  EXPECT_EQ(bool(n.flags & format::kNodeAllNaN), allNaN) << where;
  if (allNaN) {
    EXPECT_TRUE(std::isnan(n.min) && std::isnan(n.max)) << where;
  } else {
    EXPECT_EQ(n.min, mn) << where;
    EXPECT_EQ(n.max, mx) << where;
  }
  if (n.firstChild == format::kNoChildren) {
    const bool leaf = size == (1u << f.header().leafLog2);
    EXPECT_TRUE(leaf || (n.flags & format::kNodeHomogeneous)) << where << " stops early";
    return;
  }
  EXPECT_GT(size, 1u << f.header().leafLog2) << where;
  const uint32_t h = size / 2;
  for (int c = 0; c < 8; ++c) {
    const glm::u32vec3 o = origin + glm::u32vec3(c & 1, c >> 1 & 1, c >> 2 & 1) * h;
    checkNode(f, f.child(i, c), o, h, value, reached);
  }
}

// The non-empty rule of format 1.0 (lib/select/region_selector.h), by brute force: the
// 3x3x3 neighbourhood, clamped to the volume, holds a value in [lo, hi] or values on
// both sides of it; NaN never counts.
template <class Value>
bool nonEmpty(const glm::u32vec3& d, Value value, int x, int y, int z, double lo, double hi) {
  bool below = false, above = false;
  for (int dz = -1; dz <= 1; ++dz)
    for (int dy = -1; dy <= 1; ++dy)
      for (int dx = -1; dx <= 1; ++dx) {
        const double v = double(value(uint32_t(std::clamp(x + dx, 0, int(d.x) - 1)),
                                      uint32_t(std::clamp(y + dy, 0, int(d.y) - 1)),
                                      uint32_t(std::clamp(z + dz, 0, int(d.z) - 1))));
        if (std::isnan(v)) continue;
        if (v >= lo && v <= hi) return true;
        below |= v < lo;
        above |= v > hi;
      }
  return below && above;
}

uint64_t mortonKey(const format::BlockRecord& b) {
  uint64_t key = 0;
  for (int i = 0; i < 21; ++i)
    key |= uint64_t(b.x >> i & 1) << (3 * i) | uint64_t(b.y >> i & 1) << (3 * i + 1) |
           uint64_t(b.z >> i & 1) << (3 * i + 2);
  return key;
}

// Blocks lie in the volume, aligned, in depth-first order, without overlap, cover
// every non-empty voxel, and their stored statistics add up.
template <class Value>
void checkSelection(const OctvFile& f, const format::SelectionRecord& s, Value value) {
  const glm::u32vec3 d = f.dims();
  std::vector<uint8_t> covered(size_t(d.x) * d.y * d.z, 0);
  std::array<uint64_t, format::kRatioSlots> perLog2{};
  uint64_t coveredVoxels = 0, lastKey = 0;
  bool first = true;
  for (const format::BlockRecord& b : f.blocks(s)) {
    ASSERT_GE(b.log2Size, format::kMinBlockLog2);
    ASSERT_LE(b.log2Size, format::kMaxBlockLog2);
    const uint32_t size = 1u << b.log2Size;
    EXPECT_GT(s.ratio[b.log2Size], 0.0f) << "a block of a size the ratios forbid";
    EXPECT_TRUE(b.x % size == 0 && b.y % size == 0 && b.z % size == 0) << "unaligned block";
    ASSERT_TRUE(b.x < d.x && b.y < d.y && b.z < d.z) << "block outside the volume";
    EXPECT_TRUE(b.pad[0] == 0 && b.pad[1] == 0 && b.pad[2] == 0);
    const uint64_t key = mortonKey(b);
    EXPECT_TRUE(first || key > lastKey) << "blocks out of depth-first order";
    first = false;
    lastKey = key;
    ++perLog2[b.log2Size];
    for (uint32_t z = b.z; z < std::min(b.z + size, d.z); ++z)
      for (uint32_t y = b.y; y < std::min(b.y + size, d.y); ++y)
        for (uint32_t x = b.x; x < std::min(b.x + size, d.x); ++x) {
          uint8_t& c = covered[x + size_t(d.x) * (y + size_t(d.y) * z)];
          EXPECT_EQ(c, 0) << "blocks overlap at (" << x << ", " << y << ", " << z << ")";
          c = 1;
          ++coveredVoxels;
        }
  }
  uint64_t nonEmptyVoxels = 0, uncovered = 0;
  for (uint32_t z = 0; z < d.z; ++z)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t x = 0; x < d.x; ++x)
        if (nonEmpty(d, value, int(x), int(y), int(z), s.lo, s.hi)) {
          ++nonEmptyVoxels;
          uncovered += !covered[x + size_t(d.x) * (y + size_t(d.y) * z)];
        }
  EXPECT_EQ(uncovered, 0u) << "non-empty voxels outside every block";
  EXPECT_EQ(s.nonEmptyVoxels, nonEmptyVoxels);
  EXPECT_EQ(s.coveredVoxels, coveredVoxels);
  for (int k = 0; k < format::kRatioSlots; ++k)
    EXPECT_EQ(s.blocksPerLog2[k], perLog2[size_t(k)]) << k;
}

std::string nameOf(const format::SelectionRecord& s) {
  return std::string(s.name, strnlen(s.name, sizeof(s.name)));
}

// The paper's default ratios, as every golden file was made with.
void expectDefaultRatios(const format::SelectionRecord& s) {
  const float want[format::kRatioSlots] = {0, 0, 1.0f, 0.6f, 0.5f, 0.4f, 0, 0};
  for (int k = 0; k < format::kRatioSlots; ++k)
    EXPECT_EQ(s.ratio[k], want[k]) << "size " << (1 << k);
}

void expectCommonHeader(const OctvFile& f, const std::string& path, uint16_t minor = 0) {
  const format::FileHeader& h = f.header();
  EXPECT_EQ(std::memcmp(h.magic, "OCTVOL\r\n", 8), 0);
  EXPECT_EQ(h.major, 1);
  EXPECT_EQ(h.minor, minor);
  // The header and the extensions of each version: 1.2's levels, 1.3's world, 1.4's values.
  const uint32_t headerBytes = minor >= format::kMinorValues   ? 536u
                               : minor >= format::kMinorWorld  ? 456u
                               : minor >= format::kMinorLevels ? 344u
                                                               : 304u;
  EXPECT_EQ(h.headerBytes, headerBytes);
  EXPECT_EQ(h.fileBytes, std::filesystem::file_size(path));
  // Before 1.2 a file is its one level; the 1.3 and 1.4 files have one coarser level
  // (--levels auto).
  EXPECT_EQ(f.levelCount(), minor >= format::kMinorLevels ? 2 : 1);
  EXPECT_EQ(&f.levelOf(0), &f);
  EXPECT_EQ(f.levelZeroDims(), f.dims());
  EXPECT_EQ(h.brickLog2, 3);
  EXPECT_EQ(h.leafLog2, 3);
  EXPECT_EQ(h.rootLog2, 5);
  EXPECT_EQ(h.sclSlope, 1.0);
  EXPECT_EQ(h.sclInter, 0.0);
  EXPECT_EQ(h.background, 0.0);
  EXPECT_EQ(h.zstdLevel, 3u);
  // Reserved in 1.0; the table checksums from 1.1 on (verified by open()).
  for (uint64_t r : h.tableChecksums) EXPECT_EQ(r != 0, minor >= format::kMinorTableChecksums);
  EXPECT_EQ(h.reserved, 0u);
  auto prov = nlohmann::json::parse(f.provenance(), nullptr, false);
  ASSERT_TRUE(prov.is_object()) << f.provenance();
  EXPECT_EQ(prov["tool"], "octbuild");
  EXPECT_NE(prov["command_line"].get<std::string>().find("--brick 8"), std::string::npos);
}

// ---- The files ----

// v1_0_uint8.octv, v1_1_uint8.octv, v1_3_uint8.octv and v1_4_uint8.octv hold the same volume,
// made with the same flags (1.4 also --labels): level 0 is the same in each.
void expectUint8GoldenFile(const std::string& path, uint16_t minor) {
  ASSERT_TRUE(std::filesystem::exists(path)) << path;
  auto f = OctvFile::open(path);
  expectCommonHeader(*f, path, minor);
  const format::FileHeader& h = f->header();
  EXPECT_EQ(f->dims(), kUint8Dims);
  EXPECT_EQ(f->voxelType(), format::VoxelType::kUInt8);
  EXPECT_EQ(h.spacing[0], 0.5);
  EXPECT_EQ(h.spacing[1], 0.75);
  EXPECT_EQ(h.spacing[2], 2.0);
  EXPECT_EQ(h.valueMin, 0.0);
  EXPECT_EQ(h.valueMax, 149.0);
  EXPECT_EQ(h.nanVoxels, 0u);
  EXPECT_EQ(f->brickGrid(), glm::u32vec3(2, 2, 2));

  // Brick (0,0,0) is all background, (1,1,1) all 77; the rest hold data.
  ASSERT_EQ(f->bricks().size(), 8u);
  for (size_t i = 0; i < 8; ++i) {
    const format::BrickRef& b = f->bricks()[i];
    EXPECT_EQ(bool(b.flags & format::kBrickFill), i == 0) << "brick " << i;
    EXPECT_EQ(bool(b.flags & format::kBrickConstant), i == 7) << "brick " << i;
    EXPECT_EQ(b.bytes == 0, i == 0) << "brick " << i;
  }
  expectVoxelsMatch(*f, uint8Value);

  ASSERT_EQ(f->nodes().size(), 17u);
  size_t reached = 0;
  checkNode(*f, 0, glm::u32vec3(0), 1u << h.rootLog2, uint8Value, reached);
  EXPECT_EQ(reached, f->nodes().size());

  // As recorded when the file was made (README.md).
  struct Want {
    const char* name;
    double lo, hi;
    uint64_t blocks, blocks32, blocks8, blocks4, nonEmpty, covered;
  };
  const Want want[] = {{"mid", 40, 100, 1, 1, 0, 0, 829, 1287},
                       {"120-160", 120, 160, 11, 0, 3, 8, 238, 475},
                       {"c", 77, 77, 17, 0, 5, 12, 458, 1143}};
  ASSERT_EQ(f->selections().size(), 3u);
  uint64_t nextBlock = 0;
  for (size_t i = 0; i < 3; ++i) {
    const format::SelectionRecord& s = f->selections()[i];
    SCOPED_TRACE(want[i].name);
    EXPECT_EQ(nameOf(s), want[i].name);
    EXPECT_EQ(f->findSelection(want[i].name), &s);
    EXPECT_EQ(s.lo, want[i].lo);
    EXPECT_EQ(s.hi, want[i].hi);
    expectDefaultRatios(s);
    EXPECT_EQ(s.blockBegin, nextBlock);
    EXPECT_EQ(s.blockCount, want[i].blocks);
    nextBlock += s.blockCount;
    EXPECT_EQ(s.blocksPerLog2[5], want[i].blocks32);
    EXPECT_EQ(s.blocksPerLog2[3], want[i].blocks8);
    EXPECT_EQ(s.blocksPerLog2[2], want[i].blocks4);
    EXPECT_EQ(s.nonEmptyVoxels, want[i].nonEmpty);
    EXPECT_EQ(s.coveredVoxels, want[i].covered);
    checkSelection(*f, s, uint8Value);
  }
  EXPECT_EQ(nextBlock, 29u);
  EXPECT_EQ(f->findSelection("all"), nullptr);
}

TEST(GoldenFile, Uint8Version1_0ReadsAsWritten) {
  expectUint8GoldenFile(goldenPath("v1_0_uint8.octv"), 0);
}

TEST(GoldenFile, Uint8Version1_1ReadsAsWritten) {
  expectUint8GoldenFile(goldenPath("v1_1_uint8.octv"), format::kMinorTableChecksums);
}

// Level 0 as in 1.0 and 1.1; level 1 (7 x 6 x 5, the mean of each 2x2x2) and the
// default world (diag(spacing), not oriented) as recorded when the file was made.
TEST(GoldenFile, Uint8Version1_3ReadsAsWritten) {
  const std::string path = goldenPath("v1_3_uint8.octv");
  expectUint8GoldenFile(path, format::kMinorWorld);
  auto f = OctvFile::open(path);
  EXPECT_EQ(f->reduction(1), format::Reduction::kMean);
  const OctvFile& l1 = f->levelOf(1);
  EXPECT_EQ(l1.dims(), glm::u32vec3(7, 6, 5));
  EXPECT_EQ(l1.levelZeroDims(), kUint8Dims);
  EXPECT_EQ(l1.nodes().size(), 17u);
  ASSERT_EQ(l1.selections().size(), 3u);
  const uint64_t blocks[] = {1, 6, 1};
  for (size_t i = 0; i < 3; ++i) EXPECT_EQ(l1.selections()[i].blockCount, blocks[i]) << i;
  const format::World w = f->world();
  EXPECT_FALSE(w.oriented);
  EXPECT_EQ(w.unit, format::SpaceUnit::kUnknown);
  EXPECT_EQ(w.affine[0][0], 0.5);
  EXPECT_EQ(w.affine[1][1], 0.75);
  EXPECT_EQ(w.affine[2][2], 2.0);
  EXPECT_EQ(w.affine[3], glm::dvec4(0, 0, 0, 1));
}

// Level 0 as in 1.0; a label map (format 1.4): level 1 made by mode, and level 0's histogram,
// one bin per value, against the formula's voxels, with exact percentiles. As recorded when
// the file was made: 150 bins, percentiles 1 %: 0, 50 %: 68, 99 %: 138.
TEST(GoldenFile, Uint8Version1_4ReadsAsWritten) {
  const std::string path = goldenPath("v1_4_uint8.octv");
  expectUint8GoldenFile(path, format::kMinorValues);
  auto f = OctvFile::open(path);
  EXPECT_TRUE(f->labels());
  EXPECT_EQ(f->reduction(1), format::Reduction::kMode);
  const OctvFile& l1 = f->levelOf(1);
  EXPECT_TRUE(l1.labels());
  ASSERT_EQ(l1.selections().size(), 3u);
  const uint64_t blocks[] = {1, 4, 1};
  for (size_t i = 0; i < 3; ++i) EXPECT_EQ(l1.selections()[i].blockCount, blocks[i]) << i;

  ASSERT_TRUE(f->histogram());
  const format::Histogram& h = *f->histogram();
  EXPECT_EQ(h.log2Width, 0);
  EXPECT_EQ(h.firstBin, 0);
  EXPECT_TRUE(h.integral);
  std::vector<uint64_t> want(150, 0);
  std::vector<int> values;
  for (uint32_t z = 0; z < kUint8Dims.z; ++z)
    for (uint32_t y = 0; y < kUint8Dims.y; ++y)
      for (uint32_t x = 0; x < kUint8Dims.x; ++x) {
        ++want[uint8Value(x, y, z)];
        values.push_back(uint8Value(x, y, z));
      }
  EXPECT_EQ(std::vector<uint64_t>(h.counts.begin(), h.counts.end()), want);
  EXPECT_EQ(h.nanVoxels + h.posInfVoxels + h.negInfVoxels, 0u);
  std::sort(values.begin(), values.end());
  for (double p : {0.01, 0.5, 0.99})
    EXPECT_EQ(*f->valuePercentile(p), values[size_t(std::ceil(p * double(values.size()))) - 1]);
  EXPECT_EQ(*f->valuePercentile(0.01), 0.0);
  EXPECT_EQ(*f->valuePercentile(0.5), 68.0);
  EXPECT_EQ(*f->valuePercentile(0.99), 138.0);
  EXPECT_EQ(l1.histogram()->counts.data(), h.counts.data());
}

// The one reading change of 1.1: a flipped byte inside a table is refused at open in
// a 1.1 file, while a 1.0 file (no table checksums) still opens as it always did.
TEST(GoldenFile, TableChecksumsAreVerifiedFromVersion1_1Only) {
  const char* dir = std::getenv("TMPDIR");
  const std::string copy = std::string(dir ? dir : "/tmp") + "/octvol-golden-flip-" +
                           std::to_string(::getpid()) + ".octv";
  for (const char* name :
       {"v1_0_uint8.octv", "v1_1_uint8.octv", "v1_3_uint8.octv", "v1_4_uint8.octv"}) {
    SCOPED_TRACE(name);
    std::ifstream in(goldenPath(name), std::ios::binary);
    std::vector<char> bytes{std::istreambuf_iterator<char>(in), {}};
    ASSERT_GT(bytes.size(), 304u);
    format::FileHeader h;
    std::memcpy(&h, bytes.data(), sizeof(h));
    // The last block's padding: no reader looks at it, so only a checksum can notice.
    bytes[h.blocks.offset + h.blocks.bytes - 1] ^= 0x01;
    std::ofstream(copy, std::ios::binary).write(bytes.data(), std::streamsize(bytes.size()));
    if (h.minor >= format::kMinorTableChecksums) {
      try {
        OctvFile::open(copy);
        ADD_FAILURE() << "a damaged blocks table was not noticed";
      } catch (const FormatError& e) {
        EXPECT_NE(std::string(e.what()).find("/selections/blocks"), std::string::npos) << e.what();
      }
    } else {
      EXPECT_NO_THROW(OctvFile::open(copy));
    }
  }
  std::remove(copy.c_str());
}

TEST(GoldenFile, Float32WithNaNVersion1_0ReadsAsWritten) {
  const std::string path = goldenPath("v1_0_float32.octv");
  ASSERT_TRUE(std::filesystem::exists(path)) << path;
  auto f = OctvFile::open(path);
  expectCommonHeader(*f, path);
  const format::FileHeader& h = f->header();
  EXPECT_EQ(f->dims(), kFloatDims);
  EXPECT_EQ(f->voxelType(), format::VoxelType::kFloat32);
  for (double s : h.spacing) EXPECT_EQ(s, 1.0);
  EXPECT_EQ(h.valueMin, -2.625);
  EXPECT_EQ(h.valueMax, 6.25);
  EXPECT_EQ(h.nanVoxels, 2u);
  EXPECT_EQ(f->brickGrid(), glm::u32vec3(2, 1, 2));
  ASSERT_EQ(f->bricks().size(), 4u);
  for (const format::BrickRef& b : f->bricks()) EXPECT_EQ(b.flags, 0u);

  // Bit for bit, NaN included.
  expectVoxelsMatch(*f, float32Bits);

  ASSERT_EQ(f->nodes().size(), 17u);
  size_t reached = 0;
  checkNode(*f, 0, glm::u32vec3(0), 1u << h.rootLog2, float32Value, reached);
  EXPECT_EQ(reached, f->nodes().size());
  EXPECT_TRUE(f->nodes()[0].flags & format::kNodeHasNaN);

  ASSERT_EQ(f->selections().size(), 1u);
  const format::SelectionRecord& s = f->selections()[0];
  EXPECT_EQ(nameOf(s), "pos");
  EXPECT_EQ(s.lo, 0.5);
  EXPECT_EQ(s.hi, 100.0);
  expectDefaultRatios(s);
  EXPECT_EQ(s.blockBegin, 0u);
  EXPECT_EQ(s.blockCount, 1u);
  EXPECT_EQ(s.blocksPerLog2[5], 1u);
  EXPECT_EQ(s.nonEmptyVoxels, 665u);
  EXPECT_EQ(s.coveredVoxels, 720u);
  checkSelection(*f, s, float32Value);
}

}  // namespace
}  // namespace octvol
