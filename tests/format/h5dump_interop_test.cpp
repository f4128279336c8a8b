// A .octv file is an ordinary HDF5 file: h5dump, given our zstd plugin, lists its
// datasets and reads /voxels back as exactly the voxels octbuild was given, fill
// bricks (chunks never written) included, through the HDF5 fill value; and each level
// of the pyramid, /levels/<k>/voxels, as the voxels the reader gives for that level.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <string>
#include <vector>

#include "format/reader.h"
#include "lib/build/builder.h"
#include "lib/build/export.h"
#include "lib/volume/volume_source.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

// A volume held in memory, x fastest.
class MemoryVolume final : public VolumeSource {
 public:
  MemoryVolume(const glm::u32vec3& dims, std::vector<uint16_t> voxels)
      : voxels_(std::move(voxels)) {
    info_.dims = dims;
    info_.type = VoxelType::kUInt16;
    info_.description = "memory volume";
  }
  const VolumeInfo& info() const override { return info_; }
  void readSlab(uint32_t z0, uint32_t nz, void* dst) override {
    const size_t slice = size_t(info_.dims.x) * info_.dims.y;
    std::memcpy(dst, voxels_.data() + z0 * slice, nz * slice * sizeof(uint16_t));
  }
  const std::vector<uint16_t>& voxels() const { return voxels_; }

 private:
  VolumeInfo info_;
  std::vector<uint16_t> voxels_;
};

// 45x33x70: random values in a slab x < 30, z < 30, a smooth ball near the far
// corner, a ramp along one edge; `background` everywhere else, so several bricks
// hold only the background and are never written.
std::vector<uint16_t> structuredVolume(const glm::u32vec3& d, uint16_t background) {
  const std::vector<uint8_t> noise = test::randomBytes(size_t(d.x) * d.y * d.z * 2, 91);
  std::vector<uint16_t> v(size_t(d.x) * d.y * d.z, background);
  for (uint32_t z = 0; z < d.z; ++z)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t x = 0; x < d.x; ++x) {
        const size_t i = x + size_t(d.x) * (y + size_t(d.y) * z);
        const double r = std::sqrt(
            double((x - 38.0) * (x - 38.0) + (y - 26.0) * (y - 26.0) + (z - 62.0) * (z - 62.0)));
        if (x < 30 && z < 30)
          v[i] = uint16_t(noise[2 * i] | noise[2 * i + 1] << 8);
        else if (r < 6)
          v[i] = uint16_t(60000 - 9000 * r);
        else if (x == 0 && y == 0)
          v[i] = uint16_t(1000 + z);
      }
  return v;
}

bool haveH5dump() { return test::run("command -v h5dump").exitCode == 0; }

std::string h5dump(const std::string& args) {
  return std::string("HDF5_PLUGIN_PATH='") + OCTVOL_PLUGIN_DIR + "' h5dump " + args;
}

struct Variant {
  int brickLog2;
  uint16_t background;
};

TEST(H5dumpInterop, ListsTheDatasetsAndReadsTheVoxelsBack) {
  if (!haveH5dump()) GTEST_SKIP() << "h5dump is not on PATH";
  const glm::u32vec3 dims{45, 33, 70};
  for (const Variant& var : {Variant{5, 0}, Variant{3, 7}}) {
    SCOPED_TRACE("brick " + std::to_string(1 << var.brickLog2) + ", background " +
                 std::to_string(var.background));
    test::TempDir dir;
    MemoryVolume volume(dims, structuredVolume(dims, var.background));
    BuildOptions opt;
    opt.brickLog2 = var.brickLog2;
    opt.background = var.background;
    opt.ranges = {{"ball", 30000, 65535}, {"ramp", 1000, 1100}};
    const std::string path = dir.file("v.octv");
    buildOctreeVolume(volume, path, opt);

    // The premise: some bricks are fill (no chunk written), some are stored.
    {
      auto file = format::OctvFile::open(path);
      size_t fill = 0;
      for (const format::BrickRef& b : file->bricks()) fill += (b.flags & format::kBrickFill) != 0;
      ASSERT_GT(fill, 0u);
      ASSERT_LT(fill, file->bricks().size());
    }

    test::RunResult r = test::run(h5dump("-H '" + path + "'"));
    ASSERT_EQ(r.exitCode, 0) << r.out;
    for (const char* name : {"\"voxels\"", "\"nodes\"", "\"bricks\"", "\"selections\""})
      EXPECT_NE(r.out.find(name), std::string::npos) << name << " in:\n" << r.out;
    EXPECT_NE(r.out.find("( 70, 33, 45 )"), std::string::npos) << r.out;  // z, y, x

    const std::string bin = dir.file("voxels.bin");
    r = test::run(h5dump("-d /voxels -b LE -o '" + bin + "' '" + path + "'"));
    ASSERT_EQ(r.exitCode, 0) << r.out;
    const std::vector<uint8_t> got = test::readFile(bin);
    const std::vector<uint16_t>& want = volume.voxels();
    ASSERT_EQ(got.size(), want.size() * 2);
    // Host order is little-endian (layout.h asserts it), so the bytes compare directly.
    EXPECT_EQ(std::memcmp(got.data(), want.data(), got.size()), 0);
    size_t firstDiff = 0;
    while (firstDiff < want.size() &&
           uint16_t(got[2 * firstDiff] | got[2 * firstDiff + 1] << 8) == want[firstDiff])
      ++firstDiff;
    EXPECT_EQ(firstDiff, want.size()) << "first differing voxel";

    // Each coarser level is read the same way, as the voxels the reader gives.
    auto file = format::OctvFile::open(path);
    ASSERT_GE(file->levelCount(), 3);
    for (int k = 1; k < file->levelCount(); ++k) {
      SCOPED_TRACE("level " + std::to_string(k));
      const std::string levelBin = dir.file("level.bin"), levelRaw = dir.file("level.raw");
      r = test::run(h5dump("-d /levels/" + std::to_string(k) + "/voxels -b LE -o '" + levelBin +
                           "' '" + path + "'"));
      ASSERT_EQ(r.exitCode, 0) << r.out;
      exportRaw(file->levelOf(k), levelRaw, {.overwrite = true, .progress = nullptr});
      const std::vector<uint8_t> dumped = test::readFile(levelBin);
      const glm::u32vec3 d = file->levelOf(k).dims();
      EXPECT_EQ(dumped.size(), size_t(d.x) * d.y * d.z * 2);
      EXPECT_TRUE(dumped == test::readFile(levelRaw));
    }
  }
}

}  // namespace
}  // namespace octvol
