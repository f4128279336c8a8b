// octbuild's bounded-memory rewrite (issue 18) changes how the tables are made, never
// what the file holds: for each configuration below, every table of every level (nodes,
// brick index with the bricks' offsets and checksums, selections, blocks) has the
// XXH3-64 recorded from the builder as it was before the rewrite (commit d629daf); the
// brick index holds every brick's offset and frame checksum, so the voxels' bytes and
// where they lie are covered too. (The file's size is not compared: the provenance,
// which holds the time and the revision, moves what follows it by its length.)
// The configurations cross slab, region and brick sizes, partial slabs and leaves,
// pyramids, several ranges, NaN, a background other than zero, dense and sparse data.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "format/layout.h"
#include "lib/build/builder.h"
#include "lib/select/range_spec.h"
#include "tests/memory_source.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

struct Fingerprint {
  std::vector<uint64_t> tables;  // level 0's four tables, then each coarser level's four
};

Fingerprint fingerprint(const std::string& path) {
  const std::vector<uint8_t> file = test::readFile(path);
  format::FileHeader h;
  format::HeaderExtension ext;
  std::memcpy(&h, file.data(), sizeof(h));
  std::memcpy(&ext, file.data() + format::kHeaderExtensionOffset, sizeof(ext));
  Fingerprint f;
  for (int t = 0; t < format::kTableProvenance; ++t) f.tables.push_back(h.tableChecksums[t]);
  for (uint64_t k = 0; k < ext.levels.count; ++k) {
    format::LevelRecord r;
    std::memcpy(&r, file.data() + ext.levels.offset + k * sizeof(r), sizeof(r));
    for (int t = 0; t < format::kTableProvenance; ++t) f.tables.push_back(r.tableChecksums[t]);
  }
  return f;
}

// Vessel-like: a few thick tubes of rising intensity in background, some constant slabs.
std::vector<uint8_t> sparseBytes(const glm::u32vec3& d) {
  std::vector<uint8_t> v(size_t(d.x) * d.y * d.z, 0);
  for (uint32_t z = 0; z < d.z; ++z)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t x = 0; x < d.x; ++x) {
        const double cx = d.x * (0.5 + 0.3 * std::sin(z * 0.05)), cy = d.y * 0.4;
        const double r = std::hypot(x - cx, y - cy);
        uint8_t value = 0;
        if (r < 9) value = uint8_t(120 + (x * 7 + y * 3 + z) % 130);
        if (z >= 40 && z < 48 && x < d.x / 3) value = 200;  // a constant plate
        v[x + size_t(d.x) * (y + size_t(d.y) * z)] = value;
      }
  return v;
}

// Every voxel different from its neighbours: no homogeneous node, every brick stored.
template <class T>
std::vector<T> denseValues(const glm::u32vec3& d, double scale, double offset) {
  std::vector<T> v(size_t(d.x) * d.y * d.z);
  for (size_t i = 0; i < v.size(); ++i)
    v[i] = T(offset + scale * double((i * 2654435761u >> 7) % 1000) / 1000.0);
  return v;
}

void expectSame(const std::string& path, const Fingerprint& expected) {
  const Fingerprint got = fingerprint(path);
  std::string printed = "{{";  // what to paste above when a change is meant
  for (uint64_t t : got.tables) printed += std::to_string(t) + "u, ";
  printed += "}}";
  EXPECT_EQ(got.tables, expected.tables) << printed;
}

const Fingerprint kSparse = {
    {11036892532445257501u, 12073763066827684807u, 5504258848707146587u, 9685609605364329826u,
     9446486371674960768u, 1828103463903717479u, 778140230953379710u, 14248324254708754389u,
     12866197118874312237u, 8352892672975366284u, 9769311808337487766u, 7760547008928546273u,
     6190444741438926285u, 4949659938856654249u, 5510864379932105275u, 3512180794239018252u}};

BuildOptions sparseOptions() {
  BuildOptions opt;
  opt.ranges = {parseRangeSpec("vessels=120:255"), parseRangeSpec("bright=200:255")};
  opt.reduction = format::Reduction::kMax;
  return opt;
}

TEST(FileIdentity, SparseUint8PyramidTwoRanges) {
  test::TempDir dir;
  const glm::u32vec3 d(150, 133, 203);
  test::MemorySource src(sparseBytes(d), d, VoxelType::kUInt8);
  buildOctreeVolume(src, dir.file("v.octv"), sparseOptions());
  expectSame(dir.file("v.octv"), kSparse);
}

// The same volume from a raw file, which octbuild reads with one buffer and the
// kernel's read-ahead instead of a reader thread.
TEST(FileIdentity, SparseUint8FromRawFile) {
  test::TempDir dir;
  const glm::u32vec3 d(150, 133, 203);
  test::writeFile(dir.file("v.raw"), sparseBytes(d));
  RawParams raw;
  raw.dims = d;
  auto src = openRawVolume(dir.file("v.raw"), raw);
  ASSERT_TRUE(src->canPrefetch());
  buildOctreeVolume(*src, dir.file("v.octv"), sparseOptions());
  expectSame(dir.file("v.octv"), kSparse);
}

TEST(FileIdentity, DenseUint8SmallBricksRegions64) {
  test::TempDir dir;
  const glm::u32vec3 d(97, 64, 161);
  test::MemorySource src(denseValues<uint8_t>(d, 255, 0), d, VoxelType::kUInt8);
  BuildOptions opt;
  opt.brickLog2 = 3;
  opt.ratios = BlockRatios::parse("64:0.3,32:0.4,16:0.5,8:0.6,4:1");
  opt.ranges = {parseRangeSpec("mid=80:180")};
  buildOctreeVolume(src, dir.file("v.octv"), opt);
  expectSame(dir.file("v.octv"),
             {{16149869774131710994u, 1081695293258836053u,  18316361517975274004u,
               12281364214672852043u, 16822777732221106866u, 10922110187073612700u,
               4157976569610234294u,  11430101002574367585u, 5369425963375365905u,
               13976451958076940221u, 14321026182830284708u, 8577728193057087697u,
               17235436665793991111u, 17196930816172905631u, 4336302294666063227u,
               8577728193057087697u,  1234672655887359841u,  9418298718509854097u,
               14122686834264491164u, 8577728193057087697u,  5806763641310821291u,
               15379922911364189932u, 10029491119108042786u, 8577728193057087697u}});
}

TEST(FileIdentity, FloatWithNaNBricks16) {
  test::TempDir dir;
  const glm::u32vec3 d(70, 90, 100);
  std::vector<float> v = denseValues<float>(d, 2.0, -1.0);
  for (size_t i = 0; i < v.size(); i += 977) v[i] = std::numeric_limits<float>::quiet_NaN();
  for (size_t i = 0; i < size_t(d.x) * d.y * 20; ++i) v[i] = 0.0f;  // background slabs
  for (size_t i = 0; i < size_t(d.x) * d.y * 8; ++i)                // an all-NaN corner of slices
    if (i % d.x < 16) v[i] = std::numeric_limits<float>::quiet_NaN();
  test::MemorySource src(v, d, VoxelType::kFloat32);
  BuildOptions opt;
  opt.brickLog2 = 4;
  opt.nan = NanPolicy::kEmpty;
  opt.ranges = {parseRangeSpec("pos=0.25:1"), parseRangeSpec("neg=-1:-0.5")};
  buildOctreeVolume(src, dir.file("v.octv"), opt);
  expectSame(
      dir.file("v.octv"),
      {{2854879641750897198u, 3434274519993146392u, 18298609061889783691u, 4386661253124444276u,
        12887337901405611034u, 11875801651682274094u, 7370224885193563357u, 11049350374706725975u,
        517105966255307021u, 2531010730384352678u, 2961535916241988535u, 3244421341483603138u,
        12730757889893748759u, 15432626741446196131u, 2961535916241988535u, 3244421341483603138u}});
}

TEST(FileIdentity, Int16BackgroundBricks64OneLevel) {
  test::TempDir dir;
  const glm::u32vec3 d(131, 70, 150);
  std::vector<int16_t> v(size_t(d.x) * d.y * d.z, int16_t(-1024));
  const std::vector<int16_t> bone = denseValues<int16_t>(d, 3000, -200);
  for (size_t i = 0; i < v.size(); ++i) {
    const size_t x = i % d.x, z = i / (size_t(d.x) * d.y);
    if (x > 40 && x < 100 && z > 30) v[i] = bone[i];
  }
  test::MemorySource src(v, d, VoxelType::kInt16);
  BuildOptions opt;
  opt.brickLog2 = 6;
  opt.levels = 1;
  opt.background = -1024;
  opt.ranges = {parseRangeSpec("bone=300:3000")};
  buildOctreeVolume(src, dir.file("v.octv"), opt);
  expectSame(dir.file("v.octv"), {{14563379303864892015u, 12270771731888939529u,
                                   8690082134613043821u, 2962739987251566722u}});
}

TEST(FileIdentity, WideFlatUint16) {
  // A root many slabs wide and one slab deep: the octree's top spans every slab.
  test::TempDir dir;
  const glm::u32vec3 d(260, 300, 37);
  std::vector<uint16_t> v = denseValues<uint16_t>(d, 4000, 0);
  for (size_t i = 0; i < v.size(); ++i)
    if ((i % d.x) / 64 % 2 == 0) v[i] = uint16_t((i / (size_t(d.x) * d.y)) < 20 ? 0 : 9);
  test::MemorySource src(v, d, VoxelType::kUInt16);
  BuildOptions opt;
  opt.reduction = format::Reduction::kMode;
  buildOctreeVolume(src, dir.file("v.octv"), opt);
  expectSame(dir.file("v.octv"),
             {{9386090863471364742u,  2834974236499630859u,  17775348251265300896u,
               14716750830380579352u, 3789680314068126175u,  12408996832903038821u,
               16132203581806213615u, 7190183424369683439u,  12586795660335759343u,
               14569200770632613685u, 5711946733992516225u,  4933986002596762568u,
               10214468081386034045u, 3632040826527698549u,  9153289520726251072u,
               14820663339552355273u, 16379878210610889727u, 17646563914739912256u,
               445857514486166673u,   1358809944889714643u}});
}

}  // namespace
}  // namespace octvol
