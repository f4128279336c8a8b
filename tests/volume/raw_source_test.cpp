// Raw volumes: every type and odd shapes read back slab by slab, big-endian input,
// the exact size check, the dimension checks, and a real file with a header.
#include <fcntl.h>
#include <gtest/gtest.h>
#include <unistd.h>

#include <algorithm>
#include <cstring>
#include <filesystem>

#include "format/error.h"
#include "format/voxel_type.h"
#include "lib/volume/volume_source.h"
#include "tests/test_util.h"
#include "tests/volume/source_test_util.h"

namespace octvol {
namespace {

using test::contains;
using test::messageOf;
using test::readAll;

constexpr VoxelType kAllTypes[] = {VoxelType::kUInt8, VoxelType::kUInt16, VoxelType::kInt16,
                                   VoxelType::kFloat32};

TEST(RawSource, ReadsEveryTypeAndShapeInAnySlabSize) {
  test::TempDir dir;
  const glm::u32vec3 shapes[] = {{5, 3, 7}, {1, 9, 9}, {9, 1, 1}, {2, 2, 13}};
  uint64_t seed = 1;
  for (VoxelType type : kAllTypes) {
    for (const glm::u32vec3& dims : shapes) {
      for (uint64_t header : {uint64_t(0), uint64_t(13)}) {
        SCOPED_TRACE(std::string(format::voxelTypeName(type)) + " " + std::to_string(dims.x) + "x" +
                     std::to_string(dims.y) + "x" + std::to_string(dims.z) + " header " +
                     std::to_string(header));
        const size_t bytes = size_t(dims.x) * dims.y * dims.z * format::voxelBytes(type);
        std::vector<uint8_t> file = test::randomBytes(header + bytes, ++seed);
        const std::string path = dir.file("v.raw");
        test::writeFile(path, file);
        RawParams params;
        params.dims = dims;
        params.type = type;
        params.headerBytes = header;
        auto src = openRawVolume(path, params);
        EXPECT_EQ(src->info().dims, dims);
        EXPECT_EQ(src->info().type, type);
        const std::vector<uint8_t> want(file.begin() + std::ptrdiff_t(header), file.end());
        for (uint32_t slab : {1u, 2u, 3u, dims.z}) EXPECT_EQ(readAll(*src, slab), want);
      }
    }
  }
}

TEST(RawSource, BigEndianIsSwappedToHostOrder) {
  test::TempDir dir;
  const glm::u32vec3 dims{3, 5, 4};
  const size_t n = size_t(dims.x) * dims.y * dims.z;
  for (VoxelType type : {VoxelType::kUInt16, VoxelType::kInt16, VoxelType::kFloat32}) {
    SCOPED_TRACE(format::voxelTypeName(type));
    const size_t width = format::voxelBytes(type);
    const std::vector<uint8_t> host = test::randomBytes(n * width, 77);
    std::vector<uint8_t> big(host.size());
    for (size_t i = 0; i < n; ++i)
      std::reverse_copy(host.begin() + std::ptrdiff_t(i * width),
                        host.begin() + std::ptrdiff_t((i + 1) * width),
                        big.begin() + std::ptrdiff_t(i * width));
    const std::string path = dir.file("be.raw");
    test::writeFile(path, big);
    RawParams params;
    params.dims = dims;
    params.type = type;
    params.byteOrder = ByteOrder::kBig;
    auto src = openRawVolume(path, params);
    EXPECT_EQ(readAll(*src, 1), host);
    EXPECT_EQ(readAll(*src, 4), host);
  }
  // A value whose order is easy to see.
  const uint8_t be[] = {0x12, 0x34};
  const std::string path = dir.file("one.raw");
  test::writeFile(path, be, 2);
  RawParams params;
  params.dims = {1, 1, 1};
  params.type = VoxelType::kUInt16;
  params.byteOrder = ByteOrder::kBig;
  uint16_t v = 0;
  openRawVolume(path, params)->readSlab(0, 1, &v);
  EXPECT_EQ(v, 0x1234);
}

TEST(RawSource, SizeMismatchNamesBothNumbers) {
  test::TempDir dir;
  const std::string path = dir.file("short.raw");
  test::writeFile(path, test::randomBytes(100, 3));
  RawParams params;
  params.dims = {5, 3, 7};
  const std::string msg = messageOf<InputError>([&] { openRawVolume(path, params); });
  EXPECT_NE(msg.find("105"), std::string::npos) << msg;
  EXPECT_NE(msg.find("100"), std::string::npos) << msg;
  EXPECT_NE(msg.find("--dims"), std::string::npos) << msg;
  EXPECT_NE(msg.find("short.raw"), std::string::npos) << msg;

  // Too long is as wrong as too short: the dims or type are probably off.
  params.dims = {5, 3, 6};
  EXPECT_THROW(openRawVolume(path, params), InputError);
  params.type = VoxelType::kUInt16;
  params.dims = {5, 5, 2};
  EXPECT_NO_THROW(openRawVolume(path, params));
}

TEST(RawSource, HeaderBytesCountTowardTheSize) {
  test::TempDir dir;
  const std::string path = dir.file("h.raw");
  test::writeFile(path, test::randomBytes(62 + 4 * 4 * 4, 5));
  RawParams params;
  params.dims = {4, 4, 4};
  const std::string msg = messageOf<InputError>([&] { openRawVolume(path, params); });
  EXPECT_NE(msg.find("126"), std::string::npos) << msg;
  EXPECT_NE(msg.find("--header"), std::string::npos) << msg;
  params.headerBytes = 62;
  EXPECT_NO_THROW(openRawVolume(path, params));
  params.headerBytes = ~uint64_t(0);  // header + data overflows: still a clean error
  EXPECT_THROW(openRawVolume(path, params), InputError);
}

TEST(RawSource, ZeroDimsAreRejected) {
  test::TempDir dir;
  const std::string path = dir.file("z.raw");
  test::writeFile(path, test::randomBytes(10, 1));
  RawParams params;
  params.dims = {5, 0, 2};
  const std::string msg = messageOf<InputError>([&] { openRawVolume(path, params); });
  EXPECT_NE(msg.find("5x0x2"), std::string::npos) << msg;
  EXPECT_THROW(validateDims({0, 1, 1}, VoxelType::kUInt8, "x"), InputError);
  EXPECT_THROW(validateDims({1, 1, 0}, VoxelType::kUInt8, "x"), InputError);
}

TEST(RawSource, OverflowingDimsAreRejected) {
  const uint32_t big = 1u << 31;
  // The voxel count overflows.
  EXPECT_THROW(validateDims({big, big, big}, VoxelType::kUInt8, "x"), InputError);
  EXPECT_THROW(validateDims({big, big, 4}, VoxelType::kUInt8, "x"), InputError);
  // The count fits, the bytes do not.
  EXPECT_NO_THROW(validateDims({big, big, 2}, VoxelType::kUInt8, "x"));
  EXPECT_THROW(validateDims({big, big, 2}, VoxelType::kUInt16, "x"), InputError);
  EXPECT_THROW(validateDims({big, big, 1}, VoxelType::kFloat32, "x"), InputError);
  // And through the reader, naming the file.
  test::TempDir dir;
  const std::string path = dir.file("o.raw");
  test::writeFile(path, test::randomBytes(10, 1));
  RawParams params;
  params.dims = {big, big, big};
  const std::string msg = messageOf<InputError>([&] { openRawVolume(path, params); });
  EXPECT_NE(msg.find("o.raw"), std::string::npos) << msg;
}

TEST(RawSource, AxisBeyondTheFormatLimitIsRejected) {
  const std::string msg = messageOf<InputError>([&] {
    validateDims({(1u << 31) + 1, 1, 1}, VoxelType::kUInt8, "vol.raw");
  });
  EXPECT_NE(msg.find("beyond the format's limit"), std::string::npos) << msg;
  EXPECT_NE(msg.find("vol.raw"), std::string::npos) << msg;
  EXPECT_THROW(validateDims({1, 1, 0xFFFFFFFFu}, VoxelType::kUInt8, "x"), InputError);
  EXPECT_NO_THROW(validateDims({1u << 31, 1, 1}, VoxelType::kFloat32, "x"));
}

TEST(RawSource, MissingFileIsIoError) {
  test::TempDir dir;
  RawParams params;
  params.dims = {2, 2, 2};
  const std::string path = dir.file("absent.raw");
  const std::string msg = messageOf<IoError>([&] { openRawVolume(path, params); });
  EXPECT_NE(msg.find("absent.raw"), std::string::npos) << msg;
  EXPECT_NE(msg.find(std::strerror(ENOENT)), std::string::npos) << msg;
  EXPECT_THROW(openVolume(path, nullptr), IoError);
}

// Offsets past 4 GiB go through pread's 64-bit offset: a sparse 5 GiB file costs no disk.
TEST(RawSource, ReadsPastFourGibibytes) {
  test::TempDir dir;
  const std::string path = dir.file("big.raw");
  const glm::u32vec3 dims{4096, 4096, 320};  // 5 GiB of uint8
  const uint64_t header = 7;
  const uint64_t bytes = header + uint64_t(dims.x) * dims.y * dims.z;
  const int fd = ::open(path.c_str(), O_CREAT | O_WRONLY | O_TRUNC, 0644);
  ASSERT_GE(fd, 0);
  if (::ftruncate(fd, off_t(bytes)) != 0) {
    ::close(fd);
    GTEST_SKIP() << "the temp file system cannot hold a sparse 5 GiB file";
  }
  const uint64_t slice = uint64_t(dims.x) * dims.y;
  const uint8_t marks[] = {0xAB, 0xCD};
  // First voxel of the last slice, and the very last voxel.
  ASSERT_EQ(::pwrite(fd, &marks[0], 1, off_t(header + 319 * slice)), 1);
  ASSERT_EQ(::pwrite(fd, &marks[1], 1, off_t(bytes - 1)), 1);
  ::close(fd);

  RawParams params;
  params.dims = dims;
  params.headerBytes = header;
  auto src = openRawVolume(path, params);
  std::vector<uint8_t> buf(slice);
  src->readSlab(319, 1, buf.data());
  EXPECT_EQ(buf.front(), 0xAB);
  EXPECT_EQ(buf.back(), 0xCD);
  EXPECT_EQ(std::count(buf.begin(), buf.end(), 0), std::ptrdiff_t(slice - 2));
}

TEST(RawSource, OpenVolumeNeedsDimsAndTypeForRaw) {
  test::TempDir dir;
  const std::string path = dir.file("v.dat");
  test::writeFile(path, test::randomBytes(8, 1));
  std::string msg = messageOf<InputError>([&] { openVolume(path, nullptr); });
  EXPECT_NE(msg.find("--dims"), std::string::npos) << msg;
  EXPECT_NE(msg.find("--type"), std::string::npos) << msg;
  RawParams params;  // dims left at zero
  msg = messageOf<InputError>([&] { openVolume(path, &params); });
  EXPECT_NE(msg.find("--dims"), std::string::npos) << msg;

  params.dims = {2, 2, 2};
  params.spacing = {0.5, 1.0, 2.0};
  auto src = openVolume(path, &params);
  EXPECT_EQ(src->info().description, "raw v.dat");
  EXPECT_EQ(src->info().spacing, glm::dvec3(0.5, 1.0, 2.0));
  EXPECT_EQ(readAll(*src, 2), test::randomBytes(8, 1));
}

TEST(RawSource, OpenVolumeAsksForTheDatasetOfAnHdf5File) {
  RawParams params;
  params.dims = {2, 2, 2};
  const std::string msg = messageOf<InputError>([&] { openVolume("vol.h5", &params); });
  EXPECT_NE(msg.find("vol.h5:/"), std::string::npos) << msg;
}

TEST(RawSource, ReadsBrainsmall) {
  const std::string path = "/usr/share/doc/libvolpack1-dev/examples/brainsmall.den";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " is not installed";
  RawParams params;
  params.dims = {128, 128, 84};
  params.headerBytes = 62;
  auto src = openVolume(path, &params);
  EXPECT_EQ(src->info().description, "raw brainsmall.den");
  EXPECT_EQ(src->info().dims, glm::u32vec3(128, 128, 84));
  const std::vector<uint8_t> file = test::readFile(path);
  ASSERT_EQ(file.size(), 1376318u);
  const std::vector<uint8_t> want(file.begin() + 62, file.end());
  const std::vector<uint8_t> got = readAll(*src, 10);
  EXPECT_EQ(got, want);
  EXPECT_GT(*std::max_element(got.begin(), got.end()), 100);  // a brain, not zeros

  params.headerBytes = 0;
  const std::string msg = messageOf<InputError>([&] { openVolume(path, &params); });
  EXPECT_NE(msg.find("1376256"), std::string::npos) << msg;
  EXPECT_NE(msg.find("1376318"), std::string::npos) << msg;
}

}  // namespace
}  // namespace octvol
