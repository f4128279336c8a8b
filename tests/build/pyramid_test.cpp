// The resolution pyramid (format 1.2): every level is the reduction of the one
// below it, computed here independently of lib/build/pyramid.cpp; a level is the
// volume its voxels make (the same tables a one-level build of them gives); and the
// reader refuses damaged level tables.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <map>

#include "format/brick_codec.h"
#include "format/error.h"
#include "format/reader.h"
#include "format/voxel_type.h"
#include "lib/build/builder.h"
#include "lib/build/export.h"
#include "tests/memory_source.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

using format::OctvFile;
using format::Reduction;

template <class T>
struct Volume {
  glm::u32vec3 dims{0};
  std::vector<T> v;
  T& at(uint32_t x, uint32_t y, uint32_t z) {
    return v[x + size_t(dims.x) * (y + size_t(dims.y) * z)];
  }
};

template <class T>
bool nan(T value) {
  if constexpr (std::is_floating_point_v<T>)
    return std::isnan(value);
  else
    return false;
}

// The rule SPEC.md states, voxel by voxel.
template <class T>
Volume<T> reduceNaively(Volume<T>& fine, Reduction r) {
  Volume<T> c;
  c.dims = (fine.dims + glm::u32vec3(1)) / 2u;
  c.v.resize(size_t(c.dims.x) * c.dims.y * c.dims.z);
  for (uint32_t z = 0; z < c.dims.z; ++z)
    for (uint32_t y = 0; y < c.dims.y; ++y)
      for (uint32_t x = 0; x < c.dims.x; ++x) {
        std::vector<T> g;
        for (uint32_t dz = 0; dz < 2; ++dz)
          for (uint32_t dy = 0; dy < 2; ++dy)
            for (uint32_t dx = 0; dx < 2; ++dx) {
              const glm::u32vec3 p(2 * x + dx, 2 * y + dy, 2 * z + dz);
              if (p.x < fine.dims.x && p.y < fine.dims.y && p.z < fine.dims.z &&
                  !nan(fine.at(p.x, p.y, p.z)))
                g.push_back(fine.at(p.x, p.y, p.z));
            }
        T out = std::numeric_limits<T>::quiet_NaN();
        if (!g.empty()) {
          if (r == Reduction::kMean) {
            double sum = 0;
            for (T t : g) sum += double(t);
            out = std::is_floating_point_v<T> ? T(sum / double(g.size()))
                                              : T(std::floor(sum / double(g.size()) + 0.5));
          } else if (r == Reduction::kMax) {
            out = *std::max_element(g.begin(), g.end());
          } else {
            std::map<T, int> count;
            for (T t : g) ++count[t];
            int best = 0;
            for (const auto& [value, n] : count)
              if (n > best) out = value, best = n;
          }
        }
        c.at(x, y, z) = out;
      }
  return c;
}

template <class T>
Volume<T> readLevel(const OctvFile& f) {
  Volume<T> vol;
  vol.dims = f.dims();
  vol.v.resize(size_t(vol.dims.x) * vol.dims.y * vol.dims.z);
  const uint32_t b = f.brickSize();
  std::vector<T> brick(size_t(b) * b * b);
  const glm::u32vec3 grid = f.brickGrid();
  for (uint32_t bz = 0; bz < grid.z; ++bz)
    for (uint32_t by = 0; by < grid.y; ++by)
      for (uint32_t bx = 0; bx < grid.x; ++bx) {
        const glm::u32vec3 id(bx, by, bz);
        f.readBrick(f.brickIndex(id), brick.data());
        const glm::u32vec3 e = format::brickExtent(f, id);
        for (uint32_t z = 0; z < e.z; ++z)
          for (uint32_t y = 0; y < e.y; ++y)
            for (uint32_t x = 0; x < e.x; ++x)
              vol.at(bx * b + x, by * b + y, bz * b + z) =
                  brick[x + size_t(b) * (y + size_t(b) * z)];
      }
  return vol;
}

template <class T>
bool sameBits(const std::vector<T>& a, const std::vector<T>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(T)) == 0;
}

// Smooth structure with empty space, a few odd values, and (for float) NaN voxels.
template <class T>
Volume<T> sceneOf(const glm::u32vec3& d, VoxelType type) {
  Volume<T> vol;
  vol.dims = d;
  vol.v.resize(size_t(d.x) * d.y * d.z);
  const std::vector<uint8_t> noise = test::randomBytes(vol.v.size(), 7);
  for (uint32_t z = 0; z < d.z; ++z)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t x = 0; x < d.x; ++x) {
        const size_t i = x + size_t(d.x) * (y + size_t(d.y) * z);
        double v = z < d.z / 4 ? 0 : 120 + 100 * std::sin(0.3 * x + 0.2 * y + 0.1 * z);
        if (noise[i] < 20) v += noise[i];  // ties and off-by-one values for mode and max
        if (type == VoxelType::kInt16) v = v * 3 - 400;
        vol.v[i] = T(std::floor(v));
        if constexpr (std::is_floating_point_v<T>)
          if (noise[i] == 255 || (x < 4 && y < 4 && z > d.z / 2)) vol.v[i] = T(NAN);
      }
  return vol;
}

template <class T>
void expectPyramid(VoxelType type, Reduction reduction) {
  SCOPED_TRACE(testing::Message() << "type " << format::voxelTypeName(type) << ", reduction "
                                  << int(reduction));
  // Odd sizes on every axis at every level, and level 2 one slice past a slab (33).
  const glm::u32vec3 d(37, 23, 131);
  Volume<T> vol = sceneOf<T>(d, type);
  test::TempDir dir;
  test::MemorySource src(vol.v, d, type);
  BuildOptions opt;
  opt.reduction = reduction;
  opt.nan = NanPolicy::kEmpty;
  opt.ranges = {parseRangeSpec("a=100:200"), parseRangeSpec("b=0:60")};
  const BuildReport report = buildOctreeVolume(src, dir.file("p.octv"), opt);
  auto f = OctvFile::open(dir.file("p.octv"));
  ASSERT_EQ(f->levelCount(), 4) << "131 -> 66 -> 33 -> 17: the last fits one 32^3 brick";
  ASSERT_EQ(report.levels.size(), 4u);
  EXPECT_TRUE(sameBits(readLevel<T>(*f).v, vol.v)) << "level 0 is the volume, losslessly";
  Volume<T> expected = vol;
  for (int k = 1; k < f->levelCount(); ++k) {
    SCOPED_TRACE(testing::Message() << "level " << k);
    expected = reduceNaively(expected, reduction);
    const OctvFile& level = f->levelOf(k);
    EXPECT_EQ(level.level(), k);
    EXPECT_EQ(f->reduction(k), reduction);
    ASSERT_EQ(level.dims(), expected.dims);
    EXPECT_EQ(level.header().spacing[0], double(1 << k));
    EXPECT_TRUE(sameBits(readLevel<T>(level).v, expected.v));
    EXPECT_EQ(report.levels[size_t(k)].dims, expected.dims);
  }
}

TEST(Pyramid, EachLevelIsTheReductionOfTheOneBelow) {
  for (Reduction r : {Reduction::kMean, Reduction::kMax, Reduction::kMode}) {
    expectPyramid<uint8_t>(VoxelType::kUInt8, r);
    expectPyramid<int16_t>(VoxelType::kInt16, r);
    expectPyramid<float>(VoxelType::kFloat32, r);
  }
  expectPyramid<uint16_t>(VoxelType::kUInt16, Reduction::kMean);
}

template <class T>
std::vector<uint8_t> bytesOf(std::span<const T> s) {
  const auto* p = reinterpret_cast<const uint8_t*>(s.data());
  return {p, p + s.size_bytes()};
}

// A level's octree, bricks and selections are those of a one-level build of its voxels.
TEST(Pyramid, ALevelIsTheVolumeItsVoxelsMake) {
  const glm::u32vec3 d(70, 41, 99);
  Volume<uint8_t> vol = sceneOf<uint8_t>(d, VoxelType::kUInt8);
  test::TempDir dir;
  test::MemorySource src(vol.v, d, VoxelType::kUInt8);
  BuildOptions opt;
  opt.ranges = {parseRangeSpec("a=100:200"), parseRangeSpec("b=0:60")};
  buildOctreeVolume(src, dir.file("p.octv"), opt);
  auto f = OctvFile::open(dir.file("p.octv"));
  ASSERT_EQ(f->levelCount(), 3);
  for (int k = 1; k < f->levelCount(); ++k) {
    SCOPED_TRACE(testing::Message() << "level " << k);
    const OctvFile& level = f->levelOf(k);
    const std::string raw = dir.file("level" + std::to_string(k) + ".raw");
    exportRaw(level, raw, {});
    const std::vector<uint8_t> bytes = test::readFile(raw);
    test::MemorySource levelSrc(bytes, level.dims(), VoxelType::kUInt8);
    BuildOptions one = opt;
    one.levels = 1;
    const std::string path = dir.file("one" + std::to_string(k) + ".octv");
    buildOctreeVolume(levelSrc, path, one);
    auto g = OctvFile::open(path);
    EXPECT_EQ(g->levelCount(), 1);
    EXPECT_EQ(g->header().rootLog2, level.header().rootLog2);
    EXPECT_TRUE(bytesOf(g->nodes()) == bytesOf(level.nodes()));
    EXPECT_TRUE(bytesOf(g->selections()) == bytesOf(level.selections()));
    ASSERT_EQ(g->selections().size(), 2u);
    for (size_t s = 0; s < 2; ++s)
      EXPECT_TRUE(bytesOf(g->blocks(g->selections()[s])) ==
                  bytesOf(level.blocks(level.selections()[s])));
    ASSERT_EQ(g->bricks().size(), level.bricks().size());
    for (size_t i = 0; i < g->bricks().size(); ++i) {
      EXPECT_EQ(g->bricks()[i].flags, level.bricks()[i].flags);
      EXPECT_EQ(g->bricks()[i].checksum, level.bricks()[i].checksum) << "brick " << i;
    }
  }
}

TEST(Pyramid, LevelCountsAndRefusals) {
  test::TempDir dir;
  const glm::u32vec3 d(40, 9, 70);
  Volume<uint8_t> vol = sceneOf<uint8_t>(d, VoxelType::kUInt8);
  const auto levelsOf = [&](int levels, int brickLog2 = 5) {
    test::MemorySource src(vol.v, d, VoxelType::kUInt8);
    BuildOptions opt;
    opt.levels = levels;
    opt.brickLog2 = brickLog2;
    opt.overwrite = true;
    buildOctreeVolume(src, dir.file("c.octv"), opt);
    return OctvFile::open(dir.file("c.octv"))->levelCount();
  };
  EXPECT_EQ(levelsOf(0), 3) << "auto: 70 -> 35 -> 18 fits a 32^3 brick";
  EXPECT_EQ(levelsOf(0, 3), 5) << "auto with 8^3 bricks: 70, 35, 18, 9, 5";
  EXPECT_EQ(levelsOf(1), 1);
  EXPECT_EQ(levelsOf(2), 2);
  EXPECT_EQ(levelsOf(8), 8) << "down to one voxel: 70 35 18 9 5 3 2 1";
  EXPECT_THROW(levelsOf(9), UsageError);
  EXPECT_THROW(levelsOf(-1), UsageError);
  // A volume that fits one brick has no pyramid by default.
  std::vector<uint8_t> small(10 * 10 * 10, 5);
  test::MemorySource src(small, {10, 10, 10}, VoxelType::kUInt8);
  buildOctreeVolume(src, dir.file("s.octv"), {});
  EXPECT_EQ(OctvFile::open(dir.file("s.octv"))->levelCount(), 1);
}

// ---- The reader's checks of the level table ----

class PyramidDamage : public testing::Test {
 protected:
  void SetUp() override {
    const glm::u32vec3 d(40, 30, 70);
    Volume<uint8_t> vol = sceneOf<uint8_t>(d, VoxelType::kUInt8);
    test::MemorySource src(vol.v, d, VoxelType::kUInt8);
    buildOctreeVolume(src, dir_.file("p.octv"), {});
    bytes_ = test::readFile(dir_.file("p.octv"));
    std::memcpy(&ext_, bytes_.data() + format::kHeaderExtensionOffset, sizeof(ext_));
    ASSERT_EQ(ext_.levels.count, 2u);
    std::memcpy(&record_, bytes_.data() + ext_.levels.offset, sizeof(record_));
  }
  // Opening `b` fails with a FormatError naming `what`.
  void expectRefused(const std::vector<uint8_t>& b, const std::string& what) {
    const std::string path = dir_.file("damaged.octv");
    test::writeFile(path, b);
    try {
      OctvFile::open(path);
      ADD_FAILURE() << "opened a file damaged at " << what;
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find(what), std::string::npos) << e.what();
    }
  }
  // Rewrites level 1's record as `r`, with every checksum over it made right again.
  std::vector<uint8_t> withRecord(const format::LevelRecord& r) const {
    std::vector<uint8_t> b = bytes_;
    std::memcpy(b.data() + ext_.levels.offset, &r, sizeof(r));
    format::HeaderExtension e = ext_;
    e.levelsChecksum = format::checksum64(b.data() + e.levels.offset, e.levels.bytes);
    e.checksum = format::checksum64(&e, offsetof(format::HeaderExtension, checksum));
    std::memcpy(b.data() + format::kHeaderExtensionOffset, &e, sizeof(e));
    return b;
  }
  test::TempDir dir_;
  std::vector<uint8_t> bytes_;
  format::HeaderExtension ext_{};
  format::LevelRecord record_{};
};

TEST_F(PyramidDamage, EveryByteOfTheExtensionAndLevelTableIsChecked) {
  for (size_t i = 0; i < sizeof(format::HeaderExtension); ++i) {
    std::vector<uint8_t> b = bytes_;
    b[format::kHeaderExtensionOffset + i] ^= 0x20;
    expectRefused(b, "header extension");
  }
  for (size_t i = 0; i < ext_.levels.bytes; i += 7) {
    std::vector<uint8_t> b = bytes_;
    b[ext_.levels.offset + i] ^= 0x04;
    expectRefused(b, "/levels/table");
  }
}

TEST_F(PyramidDamage, ALevelsTablesAreCheckedAsLevelZerosAre) {
  std::vector<uint8_t> b = bytes_;
  b[record_.nodes.offset + 3] ^= 0x01;
  expectRefused(b, "/levels/1/nodes: checksum mismatch");
  b = bytes_;
  b[record_.blocks.offset + 1] ^= 0x01;
  expectRefused(b, "/levels/1/blocks: checksum mismatch");
}

TEST_F(PyramidDamage, RecordsThatContradictTheVolumeAreRefused) {
  format::LevelRecord r = record_;
  r.dims[0] += 1;
  r.brickGrid[0] = (r.dims[0] + 31) / 32;
  expectRefused(withRecord(r), "dims are not half");
  r = record_;
  r.level = 2;
  expectRefused(withRecord(r), "is level 2, not 1");
  r = record_;
  r.reduction = 9;
  expectRefused(withRecord(r), "unknown reduction");
  r = record_;
  r.rootLog2 = 40;
  expectRefused(withRecord(r), "invalid root size");
  r = record_;
  r.nodes.offset = bytes_.size();  // outside the file
  expectRefused(withRecord(r), "/levels/1/nodes lies outside the file");
  r = record_;
  std::swap(r.nodes, r.blocks);  // the checksums no longer match what the refs point to
  expectRefused(withRecord(r), "checksum mismatch");
  // Unchanged, the record opens.
  EXPECT_NO_THROW(OctvFile::open(dir_.file("p.octv")));
}

}  // namespace
}  // namespace octvol
