// Format 1.3's world: the index-to-world affine and unit round-trip through the
// header, coarser levels derive theirs, damage is refused, and the HDF5 attributes
// h5py and h5dump users look for are there.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <cstring>
#include <fstream>
#include <glm/gtc/matrix_transform.hpp>
#include <string>
#include <vector>

#include "format/error.h"
#include "format/layout.h"
#include "format/reader.h"
#include "format/version.h"
#include "lib/build/builder.h"
#include "tests/memory_source.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

// A 20 x 12 x 9 volume whose voxels name their position, with `affine` and `unit`.
std::string buildWithWorld(test::TempDir& dir, const std::optional<glm::dmat4>& affine,
                           SpaceUnit unit, int levels = 1) {
  const glm::u32vec3 dims(20, 12, 9);
  std::vector<uint8_t> v(size_t(dims.x) * dims.y * dims.z);
  for (size_t i = 0; i < v.size(); ++i) v[i] = uint8_t(1 + i % 200);
  test::MemorySource source(v, dims, VoxelType::kUInt8);
  VolumeInfo& info = source.mutableInfo();
  info.spacing = {0.5, 0.75, 2.0};
  info.affine = affine;
  info.affineSource = "test";
  info.spaceUnit = unit;
  BuildOptions opt;
  opt.brickLog2 = 3;
  opt.levels = levels;
  const std::string path = dir.file("w.octv");
  buildOctreeVolume(source, path, opt);
  return path;
}

glm::dmat4 obliqueAffine() {
  glm::dmat4 a = glm::rotate(glm::dmat4(1.0), 0.4, glm::normalize(glm::dvec3(1, 2, 3)));
  a = glm::scale(a, glm::dvec3(-0.5, 0.75, 2.0));  // an LAS-like flip of x
  a[3] = glm::dvec4(-90.0, 126.0, -72.0, 1.0);
  return a;
}

void expectNear(const glm::dmat4& a, const glm::dmat4& b) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r)
      EXPECT_NEAR(a[c][r], b[c][r], 1e-12) << "column " << c << " row " << r;
}

TEST(World, AnAffineAndUnitRoundTripThroughTheHeader) {
  test::TempDir dir;
  const glm::dmat4 a = obliqueAffine();
  const auto file = format::OctvFile::open(buildWithWorld(dir, a, SpaceUnit::kMillimetre));
  EXPECT_GE(file->header().minor, format::kMinorWorld);
  const format::World w = file->world();
  EXPECT_TRUE(w.oriented);
  EXPECT_EQ(w.unit, SpaceUnit::kMillimetre);
  expectNear(w.affine, a);
}

TEST(World, WithoutAnAffineTheWorldIsTheSpacingAndNotOriented) {
  test::TempDir dir;
  const auto file = format::OctvFile::open(buildWithWorld(dir, std::nullopt, SpaceUnit::kUnknown));
  const format::World w = file->world();
  EXPECT_FALSE(w.oriented);
  EXPECT_EQ(w.unit, SpaceUnit::kUnknown);
  glm::dmat4 expected(1.0);
  expected[0][0] = 0.5, expected[1][1] = 0.75, expected[2][2] = 2.0;
  expectNear(w.affine, expected);
}

// Voxel v of level k covers level-0 voxels [2^k v, 2^k (v + 1)): its centre is at
// 2^k v + (2^k - 1) / 2 in level 0, and its world position follows from level 0's.
TEST(World, ACoarserLevelsVoxelCentresLieWhereItsLevelZeroVoxelsCentreIs) {
  test::TempDir dir;
  const glm::dmat4 a = obliqueAffine();
  const auto file = format::OctvFile::open(buildWithWorld(dir, a, SpaceUnit::kMicrometre, 3));
  ASSERT_EQ(file->levelCount(), 3);
  for (int k = 1; k < 3; ++k) {
    const format::World w = file->levelOf(k).world();
    const double s = double(1 << k);
    for (const glm::dvec3 v : {glm::dvec3(0), glm::dvec3(1, 2, 3), glm::dvec3(4, 0, 1)}) {
      const glm::dvec4 got = w.affine * glm::dvec4(v, 1.0);
      const glm::dvec4 want = a * glm::dvec4(s * v + (s - 1) / 2, 1.0);
      for (int i = 0; i < 3; ++i) EXPECT_NEAR(got[i], want[i], 1e-9) << "level " << k;
    }
    EXPECT_EQ(w.unit, SpaceUnit::kMicrometre);
  }
}

TEST(World, ADamagedWorldExtensionIsRefused) {
  test::TempDir dir;
  const std::string path = buildWithWorld(dir, obliqueAffine(), SpaceUnit::kMillimetre);
  std::vector<uint8_t> bytes = test::readFile(path);
  bytes[format::kWorldExtensionOffset + 9] ^= 0x40;  // inside the affine
  test::writeFile(path, bytes);
  try {
    format::OctvFile::open(path);
    FAIL() << "a flipped affine byte was accepted";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("world extension"), std::string::npos) << e.what();
  }
}

TEST(World, ASingularOrNonFiniteAffineIsNotWritten) {
  test::TempDir dir;
  glm::dmat4 singular(1.0);
  singular[2] = glm::dvec4(0.0);
  EXPECT_THROW(buildWithWorld(dir, singular, SpaceUnit::kMillimetre), FormatError);
  glm::dmat4 nan(1.0);
  nan[1][0] = std::nan("");
  EXPECT_THROW(buildWithWorld(dir, nan, SpaceUnit::kMillimetre), FormatError);
  EXPECT_FALSE(std::filesystem::exists(dir.file("w.octv")));
}

// What h5py users see: the affine (4 x 4, row-major) and provenance at the root, and
// on /voxels the axis order and the voxel size in micrometres (z, y, x).
TEST(World, HdfAttributesSayTheAffineAxisOrderSizeAndProvenance) {
  test::TempDir dir;
  const glm::dmat4 a = obliqueAffine();
  const std::string path = buildWithWorld(dir, a, SpaceUnit::kMillimetre);
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  double m[16];
  const hid_t affine = H5Aopen(f, "affine", H5P_DEFAULT);
  ASSERT_GE(affine, 0);
  ASSERT_GE(H5Aread(affine, H5T_NATIVE_DOUBLE, m), 0);
  H5Aclose(affine);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c) EXPECT_NEAR(m[4 * r + c], a[c][r], 1e-12);

  auto readString = [](hid_t holder, const char* name) {
    const hid_t attr = H5Aopen(holder, name, H5P_DEFAULT);
    EXPECT_GE(attr, 0) << name;
    const hid_t type = H5Aget_type(attr);
    std::string text(H5Tget_size(type), '\0');
    EXPECT_GE(H5Aread(attr, type, text.data()), 0);
    H5Tclose(type);
    H5Aclose(attr);
    text.resize(std::strlen(text.c_str()));
    return text;
  };
  const std::string provenance = readString(f, "provenance");
  EXPECT_EQ(provenance.front(), '{');
  EXPECT_NE(provenance.find("\"affine_source\":\"test\""), std::string::npos) << provenance;
  EXPECT_EQ(readString(f, "space_unit"), "mm");
  const hid_t voxels = H5Dopen2(f, "/voxels", H5P_DEFAULT);
  ASSERT_GE(voxels, 0);
  EXPECT_EQ(readString(voxels, "axis_order"), "zyx");
  double size[3];
  const hid_t um = H5Aopen(voxels, "element_size_um", H5P_DEFAULT);
  ASSERT_GE(um, 0);
  ASSERT_GE(H5Aread(um, H5T_NATIVE_DOUBLE, size), 0);
  H5Aclose(um);
  EXPECT_DOUBLE_EQ(size[0], 2000.0);  // z
  EXPECT_DOUBLE_EQ(size[1], 750.0);   // y
  EXPECT_DOUBLE_EQ(size[2], 500.0);   // x
  H5Dclose(voxels);
  H5Fclose(f);
}

}  // namespace
}  // namespace octvol
