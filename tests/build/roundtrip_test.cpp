// Lossless: export gives back the input voxels byte for byte, for every type,
// odd dims, several brick sizes, and every input reader.
#include <gtest/gtest.h>

#include <cmath>
#include <cstring>

#include "format/error.h"
#include "format/reader.h"
#include "lib/build/builder.h"
#include "lib/build/export.h"
#include "tests/memory_source.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

// Random bytes with large zero runs, so that fill, constant and data bricks all occur.
std::vector<uint8_t> mixedBytes(const glm::u32vec3& d, size_t voxelBytes, uint64_t seed) {
  const size_t n = size_t(d.x) * d.y * d.z;
  std::vector<uint8_t> b = test::randomBytes(n * voxelBytes, seed);
  for (size_t i = 0; i < n; ++i) {
    const size_t x = i % d.x, z = i / (size_t(d.x) * d.y);
    if (z < d.z / 3)
      std::memset(&b[i * voxelBytes], 0, voxelBytes);  // background
    else if (x < d.x / 4)
      std::memset(&b[i * voxelBytes], 0x11, voxelBytes);  // a constant
  }
  return b;
}

void roundTrip(const std::vector<uint8_t>& bytes, const glm::u32vec3& d, VoxelType type,
               BuildOptions opt = {}) {
  test::TempDir dir;
  test::MemorySource src(bytes, d, type);
  const std::string path = dir.file("v.octv");
  BuildReport r = buildOctreeVolume(src, path, opt);
  EXPECT_EQ(r.inputBytes, bytes.size());
  auto f = format::OctvFile::open(path);
  EXPECT_EQ(f->dims(), d);
  EXPECT_EQ(f->voxelType(), type);
  exportRaw(*f, dir.file("back.raw"), {});
  EXPECT_TRUE(test::readFile(dir.file("back.raw")) == bytes) << "export differs from the input";
}

TEST(RoundTrip, EveryTypeAndOddDims) {
  const glm::u32vec3 shapes[] = {{1, 1, 1},  {5, 3, 7},    {1, 33, 31},
                                 {33, 1, 2}, {67, 35, 40}, {31, 32, 33}};
  const VoxelType types[] = {VoxelType::kUInt8, VoxelType::kUInt16, VoxelType::kInt16,
                             VoxelType::kFloat32};
  uint64_t seed = 1;
  for (VoxelType t : types)
    for (const glm::u32vec3& d : shapes) {
      SCOPED_TRACE(testing::Message()
                   << "type " << int(t) << " dims " << d.x << "x" << d.y << "x" << d.z);
      std::vector<uint8_t> b = mixedBytes(d, format::voxelBytes(t), seed++);
      if (t == VoxelType::kFloat32) {  // random bits hold NaNs; keep them, as empty
        BuildOptions opt;
        opt.nan = NanPolicy::kEmpty;
        roundTrip(b, d, t, opt);
      } else {
        roundTrip(b, d, t);
      }
    }
}

TEST(RoundTrip, BrickSizesAndLevels) {
  const glm::u32vec3 d(50, 41, 77);
  std::vector<uint8_t> b = mixedBytes(d, 2, 99);
  for (int log2 : {3, 4, 5, 6, 7})
    for (int level : {1, 3, 19}) {
      BuildOptions opt;
      opt.brickLog2 = log2;
      opt.zstdLevel = level;
      roundTrip(b, d, VoxelType::kUInt16, opt);
    }
}

TEST(RoundTrip, NonZeroBackgroundAndNegativeZero) {
  const glm::u32vec3 d(20, 20, 40);
  std::vector<float> v(size_t(d.x) * d.y * d.z, -1.5f);
  v[7] = -0.0f;  // differs bitwise from 0.0 and must come back as -0.0
  v[8] = 0.0f;
  std::vector<uint8_t> b(v.size() * 4);
  std::memcpy(b.data(), v.data(), b.size());
  BuildOptions opt;
  opt.background = -1.5;
  roundTrip(b, d, VoxelType::kFloat32, opt);
  test::TempDir dir;
  test::MemorySource src(b, d, VoxelType::kFloat32);
  BuildReport r = buildOctreeVolume(src, dir.file("bg.octv"), opt);
  EXPECT_EQ(r.storedBricks, 1u) << "only the brick holding the zeros is stored";
}

TEST(RoundTrip, NaNIsRejectedUnlessAskedToKeep) {
  const glm::u32vec3 d(9, 9, 9);
  std::vector<float> v(729, 1.0f);
  v[100] = std::nanf("");
  test::TempDir dir;
  test::MemorySource src(v, d, VoxelType::kFloat32);
  try {
    buildOctreeVolume(src, dir.file("nan.octv"), {});
    FAIL() << "a NaN volume was accepted";
  } catch (const InputError& e) {
    EXPECT_NE(std::string(e.what()).find("NaN"), std::string::npos);
    EXPECT_NE(std::string(e.what()).find("--nan"), std::string::npos);
  }
  EXPECT_FALSE(std::filesystem::exists(dir.file("nan.octv")));
  EXPECT_TRUE(std::filesystem::is_empty(dir.path())) << "a temporary was left behind";
  BuildOptions keep;
  keep.nan = NanPolicy::kEmpty;
  BuildReport r = buildOctreeVolume(src, dir.file("nan.octv"), keep);
  EXPECT_EQ(r.nanVoxels, 1u);
  auto f = format::OctvFile::open(dir.file("nan.octv"));
  EXPECT_EQ(f->header().nanVoxels, 1u);
  EXPECT_EQ(f->header().valueMin, 1.0);
  EXPECT_EQ(f->header().valueMax, 1.0);
}

TEST(RoundTrip, BigEndianExport) {
  const glm::u32vec3 d(6, 5, 4);
  std::vector<uint16_t> v(120);
  for (size_t i = 0; i < v.size(); ++i) v[i] = uint16_t(i * 517);
  test::TempDir dir;
  test::MemorySource src(v, d, VoxelType::kUInt16);
  buildOctreeVolume(src, dir.file("be.octv"), {});
  auto f = format::OctvFile::open(dir.file("be.octv"));
  ExportOptions opt;
  opt.byteOrder = ByteOrder::kBig;
  exportRaw(*f, dir.file("be.raw"), opt);
  std::vector<uint8_t> got = test::readFile(dir.file("be.raw"));
  ASSERT_EQ(got.size(), 240u);
  for (size_t i = 0; i < v.size(); ++i) EXPECT_EQ(got[2 * i] << 8 | got[2 * i + 1], v[i]);
}

TEST(RoundTrip, ThroughTheRawReaderWithHeader) {
  const glm::u32vec3 d(17, 13, 11);
  std::vector<uint8_t> voxels = mixedBytes(d, 2, 5);
  std::vector<uint8_t> file(62, 0xAB);
  for (size_t i = 0; i < voxels.size(); i += 2) {  // stored big-endian
    file.push_back(voxels[i + 1]);
    file.push_back(voxels[i]);
  }
  test::TempDir dir;
  test::writeFile(dir.file("in.raw"), file);
  RawParams p;
  p.dims = d;
  p.type = VoxelType::kInt16;
  p.byteOrder = ByteOrder::kBig;
  p.headerBytes = 62;
  auto src = openVolume(dir.file("in.raw"), &p);
  buildOctreeVolume(*src, dir.file("r.octv"), {});
  auto f = format::OctvFile::open(dir.file("r.octv"));
  exportRaw(*f, dir.file("back.raw"), {});
  EXPECT_TRUE(test::readFile(dir.file("back.raw")) == voxels);
}

}  // namespace
}  // namespace octvol

namespace octvol {
namespace {

TEST(DefaultRange, AboveTheBackgroundOrBelowItAtTheTypesTop) {
  BuildOptions opt;
  auto r = effectiveRanges(opt, VoxelType::kUInt8);
  ASSERT_EQ(r.size(), 1u);
  EXPECT_EQ(r[0].lo, 1);
  EXPECT_EQ(r[0].hi, 255);
  opt.background = 255;
  r = effectiveRanges(opt, VoxelType::kUInt8);
  EXPECT_EQ(r[0].lo, 0);
  EXPECT_EQ(r[0].hi, 254);
  opt.background = -1024;
  r = effectiveRanges(opt, VoxelType::kInt16);
  EXPECT_EQ(r[0].lo, -1023);
  EXPECT_EQ(r[0].hi, 32767);
  opt.background = 0.5;
  r = effectiveRanges(opt, VoxelType::kFloat32);
  EXPECT_GT(r[0].lo, 0.5);
  EXPECT_TRUE(std::isinf(r[0].hi));
}

}  // namespace
}  // namespace octvol

#include <hdf5.h>

namespace octvol {
namespace {

TEST(RoundTrip, ThroughTheHdf5Reader) {
  const glm::u32vec3 d(23, 17, 40);
  std::vector<uint8_t> bytes = mixedBytes(d, 2, 21);
  test::TempDir dir;
  const std::string h5 = dir.file("in.h5");
  {
    hid_t f = H5Fcreate(h5.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT);
    hid_t g = H5Gcreate2(f, "scan", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    hsize_t dims[3] = {d.z, d.y, d.x};
    hid_t space = H5Screate_simple(3, dims, nullptr);
    hid_t ds = H5Dcreate2(g, "t1", H5T_STD_I16BE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT);
    ASSERT_GE(H5Dwrite(ds, H5T_NATIVE_INT16, H5S_ALL, H5S_ALL, H5P_DEFAULT, bytes.data()), 0);
    H5Dclose(ds);
    H5Sclose(space);
    H5Gclose(g);
    H5Fclose(f);
  }
  auto src = openVolume(h5 + ":/scan/t1", nullptr);
  EXPECT_EQ(src->info().type, VoxelType::kInt16);
  buildOctreeVolume(*src, dir.file("h.octv"), {});
  auto f = format::OctvFile::open(dir.file("h.octv"));
  exportRaw(*f, dir.file("back.raw"), {});
  EXPECT_TRUE(test::readFile(dir.file("back.raw")) == bytes);
}

}  // namespace
}  // namespace octvol
