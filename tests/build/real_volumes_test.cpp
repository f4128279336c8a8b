// Two real volumes end to end through the library: the MNI ch2 template (NIfTI-1,
// gzip) and VolPack's brainsmall (raw with a 62-byte header). Each is converted with a
// few ranges, exported back and compared with the original voxels, and every
// selection is checked against the non-empty rule computed here by brute force:
// blocks do not overlap, cover every non-empty voxel, and each holds few enough
// empty voxels for its size. Skipped where the Debian packages are not installed.
#include <gtest/gtest.h>
#include <zlib.h>

#include <cstring>
#include <filesystem>
#include <string>
#include <vector>

#include "format/reader.h"
#include "lib/build/builder.h"
#include "lib/build/export.h"
#include "lib/volume/volume_source.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

namespace fs = std::filesystem;

constexpr const char* kCh2 = "/usr/share/mricron/templates/ch2.nii.gz";
constexpr const char* kBrainsmall = "/usr/share/doc/libvolpack1-dev/examples/brainsmall.den";

// The whole decompressed stream of a .gz file, read with zlib directly.
std::vector<uint8_t> gunzip(const std::string& path) {
  gzFile f = gzopen(path.c_str(), "rb");
  if (!f) return {};
  std::vector<uint8_t> out;
  std::vector<uint8_t> buf(1 << 20);
  int n;
  while ((n = gzread(f, buf.data(), unsigned(buf.size()))) > 0)
    out.insert(out.end(), buf.begin(), buf.begin() + n);
  gzclose(f);
  return out;
}

// ---- The non-empty rule, by brute force ----

// Per voxel, whether it is non-empty for [lo, hi]: its 3x3x3 neighbourhood (indices
// clamped to the volume) holds a value in the range, or values below and above it.
std::vector<uint8_t> nonEmptyMask(const std::vector<uint8_t>& v, const glm::u32vec3& d, double lo,
                                  double hi) {
  std::vector<uint8_t> cls(v.size());  // 1 below, 2 inside, 4 above
  for (size_t i = 0; i < v.size(); ++i) cls[i] = v[i] < lo ? 1 : v[i] > hi ? 4 : 2;
  std::vector<uint8_t> out(v.size());
  const int nx = int(d.x), ny = int(d.y), nz = int(d.z);
  for (int z = 0; z < nz; ++z)
    for (int y = 0; y < ny; ++y)
      for (int x = 0; x < nx; ++x) {
        uint8_t seen = 0;
        for (int dz = -1; dz <= 1; ++dz)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              const int cx = std::clamp(x + dx, 0, nx - 1);
              const int cy = std::clamp(y + dy, 0, ny - 1);
              const int cz = std::clamp(z + dz, 0, nz - 1);
              seen |= cls[size_t(cx) + size_t(nx) * (size_t(cy) + size_t(ny) * size_t(cz))];
            }
        out[size_t(x) + size_t(nx) * (size_t(y) + size_t(ny) * size_t(z))] =
            (seen & 2) || (seen & 5) == 5;
      }
  return out;
}

// The selection invariants on one range of a built file, against the brute-force rule.
void checkSelection(const format::OctvFile& f, const format::SelectionRecord& s,
                    const std::vector<uint8_t>& voxels) {
  const glm::u32vec3 d = f.dims();
  const std::vector<uint8_t> nonEmpty = nonEmptyMask(voxels, d, s.lo, s.hi);
  std::vector<uint8_t> covered(voxels.size(), 0);
  int minLog2 = format::kRatioSlots;
  for (int k = 0; k < format::kRatioSlots; ++k)
    if (s.ratio[k] > 0) minLog2 = std::min(minLog2, k);

  std::array<uint64_t, format::kRatioSlots> perLog2{};
  uint64_t coveredVoxels = 0, overlaps = 0, tooEmpty = 0;
  for (const format::BlockRecord& b : f.blocks(s)) {
    ASSERT_LT(b.log2Size, format::kRatioSlots);
    ASSERT_GT(s.ratio[b.log2Size], 0.0f) << "a block of size " << (1 << b.log2Size);
    const uint32_t size = 1u << b.log2Size;
    ASSERT_TRUE(b.x % size == 0 && b.y % size == 0 && b.z % size == 0) << "unaligned block";
    ASSERT_TRUE(b.x < d.x && b.y < d.y && b.z < d.z) << "block outside the volume";
    ++perLog2[b.log2Size];
    uint64_t inVolume = 0, full = 0;
    for (uint32_t z = b.z; z < std::min(b.z + size, d.z); ++z)
      for (uint32_t y = b.y; y < std::min(b.y + size, d.y); ++y)
        for (uint32_t x = b.x; x < std::min(b.x + size, d.x); ++x) {
          const size_t i = x + size_t(d.x) * (y + size_t(d.y) * z);
          overlaps += covered[i];
          covered[i] = 1;
          ++inVolume;
          full += nonEmpty[i];
        }
    coveredVoxels += inVolume;
    // The smallest size takes any octant with one non-empty voxel; larger sizes only
    // when the empty fraction is below their r.
    const bool ok = b.log2Size == minLog2
                        ? full > 0
                        : double(inVolume - full) / double(inVolume) < double(s.ratio[b.log2Size]);
    if (!ok && ++tooEmpty <= 5)
      ADD_FAILURE() << "block (" << b.x << ", " << b.y << ", " << b.z << ") size " << size << ": "
                    << inVolume - full << " of " << inVolume
                    << " voxels empty, r = " << s.ratio[b.log2Size];
  }
  EXPECT_EQ(overlaps, 0u) << "voxels in more than one block";
  EXPECT_EQ(tooEmpty, 0u);

  uint64_t nonEmptyVoxels = 0, uncovered = 0;
  for (size_t i = 0; i < voxels.size(); ++i) {
    nonEmptyVoxels += nonEmpty[i];
    uncovered += nonEmpty[i] && !covered[i];
  }
  EXPECT_EQ(uncovered, 0u) << "non-empty voxels outside every block";
  EXPECT_GT(nonEmptyVoxels, 0u) << "a range that selects nothing tests nothing";
  EXPECT_EQ(s.nonEmptyVoxels, nonEmptyVoxels);
  EXPECT_EQ(s.coveredVoxels, coveredVoxels);
  for (int k = 0; k < format::kRatioSlots; ++k)
    EXPECT_EQ(s.blocksPerLog2[k], perLog2[size_t(k)]) << k;
}

// Converts `source`, exports it, compares with `voxels`, and checks every selection.
void buildExportAndCheck(VolumeSource& source, const std::vector<uint8_t>& voxels,
                         const BuildOptions& options) {
  test::TempDir dir;
  const std::string octv = dir.file("v.octv");
  const BuildReport report = buildOctreeVolume(source, octv, options);
  EXPECT_EQ(report.inputBytes, voxels.size());
  EXPECT_LT(report.fileBytes, voxels.size()) << "a real brain volume should compress";

  auto f = format::OctvFile::open(octv);
  EXPECT_EQ(f->dims(), source.info().dims);
  EXPECT_EQ(f->voxelType(), VoxelType::kUInt8);
  const std::string raw = dir.file("v.raw");
  exportRaw(*f, raw, ExportOptions{});
  const std::vector<uint8_t> back = test::readFile(raw);
  ASSERT_EQ(back.size(), voxels.size());
  EXPECT_TRUE(back == voxels) << "exported voxels differ from the original";

  ASSERT_EQ(f->selections().size(), options.ranges.size());
  for (size_t i = 0; i < options.ranges.size(); ++i) {
    const format::SelectionRecord& s = f->selections()[i];
    SCOPED_TRACE(options.ranges[i].name);
    EXPECT_EQ(std::string(s.name), options.ranges[i].name);
    EXPECT_EQ(report.selections[i].blocks, s.blockCount);
    checkSelection(*f, s, voxels);
  }
}

TEST(RealVolumes, Ch2NiftiRoundTripsAndSelectionsHold) {
  if (!fs::exists(kCh2)) GTEST_SKIP() << kCh2 << " is not installed (package mricron-data)";
  const std::vector<uint8_t> file = gunzip(kCh2);
  ASSERT_GE(file.size(), 352u);
  float voxOffset;
  std::memcpy(&voxOffset, &file[108], 4);
  ASSERT_GE(voxOffset, 352.0f);
  const std::vector<uint8_t> voxels(file.begin() + std::ptrdiff_t(voxOffset), file.end());

  auto source = openVolume(kCh2, nullptr);
  const glm::u32vec3 dims = source->info().dims;
  EXPECT_EQ(dims, glm::u32vec3(181, 217, 181));
  ASSERT_EQ(voxels.size(), size_t(dims.x) * dims.y * dims.z);

  BuildOptions opt;
  opt.ranges = {{"tissue", 40, 120}, {"bright", 150, 255}, {"band", 100, 101}};
  buildExportAndCheck(*source, voxels, opt);
}

TEST(RealVolumes, BrainsmallRawRoundTripsAndSelectionsHold) {
  if (!fs::exists(kBrainsmall))
    GTEST_SKIP() << kBrainsmall << " is not installed (package libvolpack1-dev)";
  const std::vector<uint8_t> file = test::readFile(kBrainsmall);
  const glm::u32vec3 dims{128, 128, 84};
  ASSERT_EQ(file.size(), 62 + size_t(dims.x) * dims.y * dims.z);
  const std::vector<uint8_t> voxels(file.begin() + 62, file.end());

  RawParams raw;
  raw.dims = dims;
  raw.type = VoxelType::kUInt8;
  raw.headerBytes = 62;
  for (const char* ratios : {"32:0.4,16:0.5,8:0.6,4:1", "16:0.3,8:0.5,4:0.7,2:1"}) {
    SCOPED_TRACE(ratios);
    auto source = openVolume(kBrainsmall, &raw);
    BuildOptions opt;
    opt.ratios = BlockRatios::parse(ratios);
    opt.ranges = {{"brain", 60, 202}, {"mid", 90, 110}};
    buildExportAndCheck(*source, voxels, opt);
  }
}

}  // namespace
}  // namespace octvol
