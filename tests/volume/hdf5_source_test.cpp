// HDF5 datasets written here with H5Dcreate: every type, contiguous and chunked,
// big-endian file types, rank-4 shapes, spacing attributes, the bad inputs, and how
// openVolume splits "file.h5:/dataset".
#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <filesystem>
#include <tuple>

#include "format/error.h"
#include "format/hdf5_util.h"
#include "format/voxel_type.h"
#include "lib/volume/volume_source.h"
#include "tests/test_util.h"
#include "tests/volume/source_test_util.h"

namespace octvol {
namespace {

using test::contains;
using test::messageOf;
using test::readAll;

struct Storage {
  std::vector<hsize_t> chunk;  // empty: contiguous
  bool deflate = false;
};

// Adds dataset `name` (intermediate groups created) to the file, creating the file
// when `fresh`. Data is given in memType and stored as fileType.
void writeDataset(const std::string& path, const std::string& name,
                  const std::vector<hsize_t>& shape, hid_t fileType, hid_t memType,
                  const void* data, const Storage& storage = {}, bool fresh = true) {
  h5::quietErrors();
  h5::Handle file =
      fresh ? h5::ownFile(H5Fcreate(path.c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), path)
            : h5::ownFile(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), path);
  h5::Handle space =
      h5::ownSpace(H5Screate_simple(int(shape.size()), shape.data(), nullptr), "space");
  h5::Handle lcpl = h5::ownPlist(H5Pcreate(H5P_LINK_CREATE), "lcpl");
  h5::check(H5Pset_create_intermediate_group(lcpl, 1), "lcpl");
  h5::Handle dcpl = h5::ownPlist(H5Pcreate(H5P_DATASET_CREATE), "dcpl");
  if (!storage.chunk.empty()) {
    // A fixed-size dataset's chunks may not be larger than the dataset.
    std::vector<hsize_t> chunk = storage.chunk;
    for (size_t i = 0; i < chunk.size(); ++i)
      chunk[i] = std::max<hsize_t>(1, std::min(chunk[i], shape[i]));
    h5::check(H5Pset_chunk(dcpl, int(chunk.size()), chunk.data()), "chunk");
    if (storage.deflate) h5::check(H5Pset_deflate(dcpl, 4), "deflate");
  }
  h5::Handle ds = h5::ownDataset(
      H5Dcreate2(file, name.c_str(), fileType, space, lcpl, dcpl, H5P_DEFAULT), name);
  if (data) h5::check(H5Dwrite(ds, memType, H5S_ALL, H5S_ALL, H5P_DEFAULT, data), "write");
}

// Attaches attribute `name` of `count` values in memType, stored as fileType.
void writeAttribute(const std::string& path, const std::string& dataset, const char* name,
                    hid_t fileType, hid_t memType, const void* values, hsize_t count) {
  h5::Handle file = h5::ownFile(H5Fopen(path.c_str(), H5F_ACC_RDWR, H5P_DEFAULT), path);
  h5::Handle ds = h5::ownDataset(H5Dopen2(file, dataset.c_str(), H5P_DEFAULT), dataset);
  h5::Handle space = h5::ownSpace(H5Screate_simple(1, &count, nullptr), "space");
  h5::Handle attr =
      h5::ownAttr(H5Acreate2(ds, name, fileType, space, H5P_DEFAULT, H5P_DEFAULT), name);
  h5::check(H5Awrite(attr, memType, values), name);
}

void writeSpacing(const std::string& path, const char* name, std::vector<double> v) {
  writeAttribute(path, "/data", name, H5T_IEEE_F64LE, H5T_NATIVE_DOUBLE, v.data(), v.size());
}

std::vector<hsize_t> zyx(glm::u32vec3 d) { return {d.z, d.y, d.x}; }

struct TypeCase {
  VoxelType type;
  hid_t fileType;
  hid_t memType;
};
std::vector<TypeCase> littleTypes() {
  return {{VoxelType::kUInt8, H5T_STD_U8LE, H5T_NATIVE_UINT8},
          {VoxelType::kUInt16, H5T_STD_U16LE, H5T_NATIVE_UINT16},
          {VoxelType::kInt16, H5T_STD_I16LE, H5T_NATIVE_INT16},
          {VoxelType::kFloat32, H5T_IEEE_F32LE, H5T_NATIVE_FLOAT}};
}

// Random voxels that are valid values of every type (no NaN payloads to compare).
std::vector<uint8_t> voxels(size_t n, VoxelType type, uint64_t seed) {
  std::vector<uint8_t> out = test::randomBytes(n * format::voxelBytes(type), seed);
  if (type == VoxelType::kFloat32)
    for (size_t i = 0; i < n; ++i) {
      const float v = float(out[4 * i]) - 100.5f;
      std::memcpy(out.data() + 4 * i, &v, 4);
    }
  return out;
}

TEST(Hdf5Source, ReadsEveryTypeContiguousAndChunked) {
  test::TempDir dir;
  const std::string path = dir.file("v.h5");
  const glm::u32vec3 shapes[] = {{5, 3, 7}, {1, 9, 9}, {8, 1, 2}};
  const Storage storages[] = {{}, {{2, 2, 3}, false}, {{3, 1, 4}, true}};
  uint64_t seed = 20;
  for (const TypeCase& t : littleTypes()) {
    for (const glm::u32vec3& dims : shapes) {
      for (const Storage& storage : storages) {
        SCOPED_TRACE(std::string(format::voxelTypeName(t.type)) + " " + std::to_string(dims.x) +
                     "x" + std::to_string(dims.y) + "x" + std::to_string(dims.z) +
                     (storage.chunk.empty() ? " contiguous" : " chunked") +
                     (storage.deflate ? " deflate" : ""));
        const std::vector<uint8_t> data = voxels(size_t(dims.x) * dims.y * dims.z, t.type, ++seed);
        writeDataset(path, "/data", zyx(dims), t.fileType, t.memType, data.data(), storage);
        auto src = openHdf5Volume(path, "/data");
        EXPECT_EQ(src->info().dims, dims);
        EXPECT_EQ(src->info().type, t.type);
        EXPECT_EQ(src->info().spacing, glm::dvec3(1.0));
        EXPECT_EQ(src->info().description, "HDF5 v.h5:/data");
        for (uint32_t slab : {1u, 2u, 3u, dims.z}) EXPECT_EQ(readAll(*src, slab), data);
      }
    }
  }
}

TEST(Hdf5Source, BigEndianFileTypesComeOutInHostOrder) {
  test::TempDir dir;
  const std::string path = dir.file("be.h5");
  const glm::u32vec3 dims{4, 3, 5};
  const TypeCase cases[] = {{VoxelType::kUInt16, H5T_STD_U16BE, H5T_NATIVE_UINT16},
                            {VoxelType::kInt16, H5T_STD_I16BE, H5T_NATIVE_INT16},
                            {VoxelType::kFloat32, H5T_IEEE_F32BE, H5T_NATIVE_FLOAT}};
  for (const TypeCase& t : cases) {
    SCOPED_TRACE(format::voxelTypeName(t.type));
    const std::vector<uint8_t> data = voxels(60, t.type, 5);
    writeDataset(path, "/data", zyx(dims), t.fileType, t.memType, data.data(), {{2, 3, 4}});
    auto src = openHdf5Volume(path, "/data");
    EXPECT_EQ(src->info().type, t.type);
    EXPECT_EQ(readAll(*src, 2), data);
  }
  // The file really holds big-endian bytes: a contiguous U16BE dataset of one value.
  const uint16_t v = 0x1234;
  writeDataset(path, "/data", {1, 1, 1}, H5T_STD_U16BE, H5T_NATIVE_UINT16, &v);
  const std::vector<uint8_t> bytes = test::readFile(path);
  const uint8_t be[] = {0x12, 0x34};
  EXPECT_NE(std::search(bytes.begin(), bytes.end(), be, be + 2), bytes.end());
  uint16_t got = 0;
  openHdf5Volume(path, "/data")->readSlab(0, 1, &got);
  EXPECT_EQ(got, 0x1234);
}

TEST(Hdf5Source, SpacingComesFromAttributes) {
  test::TempDir dir;
  const std::string path = dir.file("s.h5");
  const uint8_t data[8] = {};
  auto fresh = [&] {
    writeDataset(path, "/data", {2, 2, 2}, H5T_STD_U8LE, H5T_NATIVE_UINT8, data);
  };

  fresh();
  writeSpacing(path, "spacing", {0.5, 1.0, 2.0});  // x, y, z
  EXPECT_EQ(openHdf5Volume(path, "/data")->info().spacing, glm::dvec3(0.5, 1.0, 2.0));

  fresh();
  writeSpacing(path, "element_size_um", {3.0, 2.0, 1.0});  // z, y, x
  EXPECT_EQ(openHdf5Volume(path, "/data")->info().spacing, glm::dvec3(1.0, 2.0, 3.0));

  fresh();  // both: "spacing" wins
  writeSpacing(path, "element_size_um", {3.0, 2.0, 1.0});
  writeSpacing(path, "spacing", {4.0, 5.0, 6.0});
  EXPECT_EQ(openHdf5Volume(path, "/data")->info().spacing, glm::dvec3(4.0, 5.0, 6.0));

  fresh();  // stored as float32; a negative axis is flipped, its size counts
  const float f[3] = {0.25f, 1.0f, -2.0f};
  writeAttribute(path, "/data", "spacing", H5T_IEEE_F32BE, H5T_NATIVE_FLOAT, f, 3);
  EXPECT_EQ(openHdf5Volume(path, "/data")->info().spacing, glm::dvec3(0.25, 1.0, 2.0));

  fresh();  // two numbers are not a spacing
  writeSpacing(path, "spacing", {1.0, 2.0});
  std::string msg = messageOf<InputError>([&] { openHdf5Volume(path, "/data"); });
  EXPECT_TRUE(contains(msg, "spacing")) << msg;

  fresh();  // nor is a string
  h5::Handle str = h5::ownType(H5Tcopy(H5T_C_S1), "string");
  H5Tset_size(str, 4);
  writeAttribute(path, "/data", "element_size_um", str, str, "abcdefghijkl", 3);
  msg = messageOf<InputError>([&] { openHdf5Volume(path, "/data"); });
  EXPECT_TRUE(contains(msg, "element_size_um")) << msg;
}

TEST(Hdf5Source, Rank4WithOneSizeOneAxisIsAVolume) {
  test::TempDir dir;
  const std::string path = dir.file("r4.h5");
  const std::vector<uint8_t> data = voxels(60, VoxelType::kUInt16, 8);
  for (const std::vector<hsize_t>& shape :
       {std::vector<hsize_t>{1, 5, 3, 4}, std::vector<hsize_t>{5, 3, 4, 1}}) {
    SCOPED_TRACE(shape[0]);
    writeDataset(path, "/data", shape, H5T_STD_U16LE, H5T_NATIVE_UINT16, data.data(),
                 {{1, 2, 2, 1}});
    auto src = openHdf5Volume(path, "/data");
    EXPECT_EQ(src->info().dims, glm::u32vec3(4, 3, 5));
    EXPECT_EQ(readAll(*src, 2), data);
  }
  writeDataset(path, "/data", {2, 5, 3, 2}, H5T_STD_U16LE, H5T_NATIVE_UINT16, data.data());
  const std::string msg = messageOf<InputError>([&] { openHdf5Volume(path, "/data"); });
  EXPECT_TRUE(contains(msg, "rank 4")) << msg;
  EXPECT_TRUE(contains(msg, "(2, 5, 3, 2)")) << msg;
}

TEST(Hdf5Source, Rank2IsRefused) {
  test::TempDir dir;
  const std::string path = dir.file("r2.h5");
  const uint8_t data[12] = {};
  writeDataset(path, "/image", {3, 4}, H5T_STD_U8LE, H5T_NATIVE_UINT8, data);
  const std::string msg = messageOf<InputError>([&] { openHdf5Volume(path, "/image"); });
  EXPECT_TRUE(contains(msg, "rank 2")) << msg;
  EXPECT_TRUE(contains(msg, "r2.h5:/image")) << msg;
}

TEST(Hdf5Source, ZeroSizedDatasetIsRefused) {
  test::TempDir dir;
  const std::string path = dir.file("z.h5");
  writeDataset(path, "/data", {0, 4, 4}, H5T_STD_U8LE, H5T_NATIVE_UINT8, nullptr);
  EXPECT_THROW(openHdf5Volume(path, "/data"), InputError);
}

TEST(Hdf5Source, MissingDatasetNamesIt) {
  test::TempDir dir;
  const std::string path = dir.file("m.h5");
  const uint8_t data[8] = {};
  writeDataset(path, "/grp/data", {2, 2, 2}, H5T_STD_U8LE, H5T_NATIVE_UINT8, data);
  for (const char* name : {"/nothing", "/grp/nothing", "/grp"}) {
    const std::string msg = messageOf<InputError>([&] { openHdf5Volume(path, name); });
    EXPECT_TRUE(contains(msg, name)) << msg;
    EXPECT_TRUE(contains(msg, "h5ls")) << msg;
  }
  EXPECT_NO_THROW(openHdf5Volume(path, "/grp/data"));
}

TEST(Hdf5Source, MissingFileIsIoError) {
  test::TempDir dir;
  const std::string path = dir.file("absent.h5");
  const std::string msg = messageOf<IoError>([&] { openHdf5Volume(path, "/data"); });
  EXPECT_TRUE(contains(msg, "absent.h5")) << msg;
  EXPECT_TRUE(contains(msg, std::strerror(ENOENT))) << msg;
  EXPECT_THROW(openVolume(path + ":/data", nullptr), IoError);
}

TEST(Hdf5Source, NotAnHdf5FileIsInputError) {
  test::TempDir dir;
  const std::string path = dir.file("fake.h5");
  test::writeFile(path, test::randomBytes(4096, 2));
  const std::string msg = messageOf<InputError>([&] { openHdf5Volume(path, "/data"); });
  EXPECT_TRUE(contains(msg, "not an HDF5 file")) << msg;
}

TEST(Hdf5Source, UnsupportedTypesAreNamed) {
  test::TempDir dir;
  const std::string path = dir.file("t.h5");
  const double data[8] = {};
  const std::pair<hid_t, const char*> cases[] = {
      {H5T_STD_I8LE, "int8"}, {H5T_STD_I64LE, "int64"}, {H5T_STD_U64BE, "uint64"}};
  for (const auto& [type, name] : cases) {
    writeDataset(path, "/data", {2, 2, 2}, type, H5T_NATIVE_DOUBLE, data);
    const std::string msg = messageOf<InputError>([&] { openHdf5Volume(path, "/data"); });
    EXPECT_TRUE(contains(msg, "uint8, uint16, int16 and float32")) << msg;
  }
}

// int32, uint32 and float64 come through as wide values (openVolume() then stores them
// in a narrower type or refuses them naming --convert), in either byte order.
TEST(Hdf5Source, WideTypesAreDeliveredAsTheyAre) {
  test::TempDir dir;
  const std::string path = dir.file("t.h5");
  const double data[8] = {-3, 0, 1, 2, 3, 4, 5, 70000};
  const std::tuple<hid_t, WideType> cases[] = {{H5T_STD_I32LE, WideType::kInt32},
                                               {H5T_STD_I32BE, WideType::kInt32},
                                               {H5T_IEEE_F64BE, WideType::kFloat64}};
  for (const auto& [type, wide] : cases) {
    writeDataset(path, "/data", {2, 2, 2}, type, H5T_NATIVE_DOUBLE, data);
    auto source = openHdf5Volume(path, "/data");
    ASSERT_EQ(source->info().wide, wide);
    std::vector<uint8_t> out(8 * source->info().sampleBytes());
    source->readSlab(0, 2, out.data());
    for (int i = 0; i < 8; ++i) {
      double v;
      if (wide == WideType::kFloat64) {
        std::memcpy(&v, out.data() + 8 * i, 8);
      } else {
        int32_t w;
        std::memcpy(&w, out.data() + 4 * i, 4);
        v = w;
      }
      EXPECT_EQ(v, data[i]) << i;
    }
  }
}

TEST(Hdf5Source, OpenVolumeSplitsTheSpecAtTheLastDatasetColon) {
  test::TempDir dir;
  const std::vector<uint8_t> data = voxels(24, VoxelType::kUInt8, 3);
  // Plain, nested, a file name without an HDF5 suffix, and a folder with ":/" in it.
  std::filesystem::create_directories(dir.path() / "a:" / "b");
  const std::pair<std::string, std::string> cases[] = {{dir.file("v.h5"), "/data"},
                                                       {dir.file("v.hdf5"), "/grp/sub/vol"},
                                                       {dir.file("volume.bin"), "/data"},
                                                       {dir.file("a:/b/v.h5"), "/data"}};
  for (const auto& [file, dataset] : cases) {
    SCOPED_TRACE(file + ":" + dataset);
    writeDataset(file, dataset, {2, 3, 4}, H5T_STD_U8LE, H5T_NATIVE_UINT8, data.data());
    auto src = openVolume(file + ":" + dataset, nullptr);
    EXPECT_EQ(src->info().description,
              "HDF5 " + std::filesystem::path(file).filename().string() + ":" + dataset);
    EXPECT_EQ(src->info().dims, glm::u32vec3(4, 3, 2));
    EXPECT_EQ(readAll(*src, 1), data);
  }
  // A path whose ":/" part is no HDF5 file is a raw volume.
  const std::string raw = dir.file("x:/y.raw");
  std::filesystem::create_directories(dir.path() / "x:");
  test::writeFile(raw, data);
  RawParams params;
  params.dims = {4, 3, 2};
  EXPECT_EQ(openVolume(raw, &params)->info().description, "raw y.raw");

  // The user's spacing overrides the file's.
  writeSpacing(dir.file("v.h5"), "spacing", {0.5, 0.5, 0.5});
  EXPECT_EQ(openVolume(dir.file("v.h5") + ":/data", nullptr)->info().spacing, glm::dvec3(0.5));
  VolumeOverrides spacing;
  spacing.spacing = glm::dvec3(1.0, 2.0, 3.0);
  auto src = openVolume(dir.file("v.h5") + ":/data", spacing);
  EXPECT_EQ(src->info().spacing, glm::dvec3(1.0, 2.0, 3.0));
  EXPECT_EQ(readAll(*src, 2), data);
}

}  // namespace
}  // namespace octvol
