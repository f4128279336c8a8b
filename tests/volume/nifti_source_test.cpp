// NIfTI-1: headers written here in both byte orders, as .nii and .nii.gz; spacing and
// scaling; every way a header can be wrong; the real ch2 template when installed.
#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>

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

// The header fields the reader looks at; the rest stay zero.
struct Header {
  int32_t sizeofHdr = 348;
  int16_t dim[8] = {3, 1, 1, 1, 1, 1, 1, 1};
  int16_t datatype = 2;
  int16_t bitpix = 8;
  float pixdim[8] = {1, 1, 1, 1, 1, 1, 1, 1};
  float voxOffset = 352;
  float sclSlope = 1;
  float sclInter = 0;
  char magic[4] = {'n', '+', '1', '\0'};
};

template <class T>
void put(std::vector<uint8_t>& out, size_t offset, T v, bool big) {
  uint8_t b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  if (big) std::reverse(b, b + sizeof(T));
  std::memcpy(out.data() + offset, b, sizeof(T));
}

// The 348-byte header, then zeros up to vox_offset (the extension flag says "none").
std::vector<uint8_t> headerBytes(const Header& h, bool big) {
  const bool sane = std::isfinite(h.voxOffset) && h.voxOffset >= 348 && h.voxOffset < 1e6;
  std::vector<uint8_t> out(sane ? size_t(h.voxOffset) : 352, 0);
  put(out, 0, h.sizeofHdr, big);
  for (int i = 0; i < 8; ++i) put(out, 40 + 2 * size_t(i), h.dim[i], big);
  put(out, 70, h.datatype, big);
  put(out, 72, h.bitpix, big);
  for (int i = 0; i < 8; ++i) put(out, 76 + 4 * size_t(i), h.pixdim[i], big);
  put(out, 108, h.voxOffset, big);
  put(out, 112, h.sclSlope, big);
  put(out, 116, h.sclInter, big);
  std::memcpy(out.data() + 344, h.magic, 4);
  return out;
}

void writeGz(const std::string& path, const std::vector<uint8_t>& bytes) {
  gzFile gz = gzopen(path.c_str(), "wb6");
  ASSERT_NE(gz, nullptr);
  ASSERT_EQ(gzwrite(gz, bytes.data(), unsigned(bytes.size())), int(bytes.size()));
  ASSERT_EQ(gzclose(gz), Z_OK);
}

// Writes header + data as .nii or (when the name ends .gz) .nii.gz.
void writeNifti(const std::string& path, const std::vector<uint8_t>& file) {
  if (path.ends_with(".gz")) {
    writeGz(path, file);
  } else {
    test::writeFile(path, file);
  }
}

struct TypeCase {
  VoxelType type;
  int16_t code;
};
constexpr TypeCase kTypes[] = {{VoxelType::kUInt8, 2},
                               {VoxelType::kInt16, 4},
                               {VoxelType::kFloat32, 16},
                               {VoxelType::kUInt16, 512}};

// Voxels in host order, and the same stored in the file's order.
void makeVoxels(size_t n, size_t width, bool big, uint64_t seed, std::vector<uint8_t>& host,
                std::vector<uint8_t>& stored) {
  host = test::randomBytes(n * width, seed);
  stored = host;
  if (big)
    for (size_t i = 0; i < n; ++i)
      std::reverse(stored.begin() + std::ptrdiff_t(i * width),
                   stored.begin() + std::ptrdiff_t((i + 1) * width));
}

// A small volume file with the given header tweaks; returns the host-order voxels.
std::vector<uint8_t> writeVolume(const std::string& path, Header h, bool big,
                                 size_t keepVoxelBytes = SIZE_MAX) {
  size_t width = 1;
  for (const TypeCase& t : kTypes)
    if (t.code == h.datatype) width = format::voxelBytes(t.type);
  size_t n = size_t(std::max<int16_t>(h.dim[1], 1)) * std::max<int16_t>(h.dim[2], 1) *
             std::max<int16_t>(h.dim[3], 1);
  if (keepVoxelBytes != SIZE_MAX) n = std::min(n, keepVoxelBytes / width + 1);  // dims may be huge
  std::vector<uint8_t> host, stored;
  makeVoxels(n, width, big, 99, host, stored);
  std::vector<uint8_t> file = headerBytes(h, big);
  file.insert(file.end(), stored.begin(),
              stored.begin() + std::ptrdiff_t(std::min(keepVoxelBytes, stored.size())));
  writeNifti(path, file);
  return host;
}

Header headerFor(glm::u32vec3 dims, int16_t code = 2) {
  Header h;
  h.dim[1] = int16_t(dims.x);
  h.dim[2] = int16_t(dims.y);
  h.dim[3] = int16_t(dims.z);
  h.datatype = code;
  return h;
}

TEST(NiftiSource, ReadsEveryTypeInBothByteOrdersPlainAndGzipped) {
  test::TempDir dir;
  const glm::u32vec3 shapes[] = {{5, 3, 7}, {1, 9, 9}, {4, 1, 2}};
  uint64_t seed = 10;
  for (const TypeCase& t : kTypes) {
    for (const glm::u32vec3& dims : shapes) {
      for (bool big : {false, true}) {
        for (const char* name : {"v.nii", "v.nii.gz"}) {
          for (float voxOffset : {352.0f, 400.0f}) {
            SCOPED_TRACE(std::string(format::voxelTypeName(t.type)) + " " + name +
                         (big ? " big" : " little") + " offset " + std::to_string(voxOffset) +
                         " dims " + std::to_string(dims.x) + "x" + std::to_string(dims.y) + "x" +
                         std::to_string(dims.z));
            Header h = headerFor(dims, t.code);
            h.voxOffset = voxOffset;
            const size_t width = format::voxelBytes(t.type);
            std::vector<uint8_t> host, stored;
            makeVoxels(size_t(dims.x) * dims.y * dims.z, width, big, ++seed, host, stored);
            std::vector<uint8_t> file = headerBytes(h, big);
            file.insert(file.end(), stored.begin(), stored.end());
            const std::string path = dir.file(name);
            writeNifti(path, file);

            auto src = openNiftiVolume(path);
            EXPECT_EQ(src->info().dims, dims);
            EXPECT_EQ(src->info().type, t.type);
            EXPECT_EQ(src->info().description, std::string("NIfTI-1 ") + name);
            for (uint32_t slab : {1u, 2u, 3u, dims.z}) EXPECT_EQ(readAll(*src, slab), host);
          }
        }
      }
    }
  }
}

TEST(NiftiSource, GzipReadsSlabsInAnyOrder) {
  test::TempDir dir;
  const glm::u32vec3 dims{6, 5, 8};
  const std::string path = dir.file("o.nii.gz");
  const std::vector<uint8_t> host = writeVolume(path, headerFor(dims, 512), true);
  auto src = openNiftiVolume(path);
  const uint64_t slice = src->info().sliceBytes();
  std::vector<uint8_t> buf(3 * slice);
  // Forward with a gap (skips), then back (rewinds), then the same slab again.
  for (uint32_t z0 : {4u, 5u, 1u, 0u, 0u, 5u, 2u}) {
    SCOPED_TRACE(z0);
    src->readSlab(z0, 3, buf.data());
    EXPECT_TRUE(std::equal(buf.begin(), buf.end(), host.begin() + std::ptrdiff_t(z0 * slice)));
  }
}

TEST(NiftiSource, HeaderGivesSpacingAndScaling) {
  test::TempDir dir;
  for (bool big : {false, true}) {
    Header h = headerFor({2, 2, 2}, 4);
    h.pixdim[1] = 0.5f;
    h.pixdim[2] = -2.0f;  // negative spacing means a flipped axis; the size is what counts
    h.pixdim[3] = 3.0f;
    h.sclSlope = 2.0f;
    h.sclInter = -5.0f;
    const std::string path = dir.file("s.nii");
    writeVolume(path, h, big);
    auto src = openNiftiVolume(path);
    EXPECT_EQ(src->info().spacing, glm::dvec3(0.5, 2.0, 3.0));
    EXPECT_EQ(src->info().sclSlope, 2.0);
    EXPECT_EQ(src->info().sclInter, -5.0);
  }
}

TEST(NiftiSource, MissingScalingMeansOne) {
  test::TempDir dir;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  for (float slope : {0.0f, nan, inf}) {
    Header h = headerFor({2, 3, 4});
    h.sclSlope = slope;
    h.sclInter = 7.0f;  // ignored without a slope (nifti1.h)
    const std::string path = dir.file("d.nii");
    writeVolume(path, h, false);
    auto src = openNiftiVolume(path);
    EXPECT_EQ(src->info().sclSlope, 1.0);
    EXPECT_EQ(src->info().sclInter, 0.0);
  }
  Header h = headerFor({2, 3, 4});
  h.sclSlope = 1.5f;
  h.sclInter = nan;
  const std::string path = dir.file("i.nii");
  writeVolume(path, h, false);
  EXPECT_EQ(openNiftiVolume(path)->info().sclInter, 0.0);
}

TEST(NiftiSource, ExtraDimensionsOfSizeOneAreAccepted) {
  test::TempDir dir;
  const std::string path = dir.file("t.nii");
  Header h = headerFor({3, 4, 5});
  h.dim[0] = 4;
  std::vector<uint8_t> host = writeVolume(path, h, false);
  EXPECT_EQ(readAll(*openNiftiVolume(path), 2), host);
  h.dim[0] = 5;
  host = writeVolume(path, h, true);
  EXPECT_EQ(openNiftiVolume(path)->info().dims, glm::u32vec3(3, 4, 5));

  h.dim[4] = 2;  // a time series
  writeVolume(path, h, false);
  const std::string msg = messageOf<InputError>([&] { openNiftiVolume(path); });
  EXPECT_TRUE(contains(msg, "dim[4]")) << msg;
}

TEST(NiftiSource, UnknownDatatypeNamesTheCodeAndTheSupportedOnes) {
  test::TempDir dir;
  const std::string path = dir.file("u.nii");
  const std::pair<int16_t, const char*> cases[] = {
      {8, "int32"}, {64, "float64"}, {256, "int8"}, {1234, "unknown"}};
  for (const auto& [code, name] : cases) {
    writeVolume(path, headerFor({2, 2, 2}, code), false);
    const std::string msg = messageOf<InputError>([&] { openNiftiVolume(path); });
    EXPECT_TRUE(contains(msg, std::to_string(code))) << msg;
    EXPECT_TRUE(contains(msg, name)) << msg;
    EXPECT_TRUE(contains(msg, "u.nii")) << msg;
    for (const char* ok : {"uint8", "int16", "float32", "uint16"})
      EXPECT_TRUE(contains(msg, ok)) << msg;
  }
}

TEST(NiftiSource, PairHeaderNamedNiiIsRefused) {
  test::TempDir dir;
  const std::string path = dir.file("p.nii");
  Header h = headerFor({2, 2, 2});
  std::memcpy(h.magic, "ni1", 4);
  writeVolume(path, h, false);
  const std::string msg = messageOf<InputError>([&] { openNiftiVolume(path); });
  EXPECT_TRUE(contains(msg, ".hdr/.img")) << msg;
}

TEST(NiftiSource, TruncatedNiiNamesBothSizes) {
  test::TempDir dir;
  const std::string path = dir.file("t.nii");
  writeVolume(path, headerFor({4, 4, 4}, 16), false, 100);  // 256 bytes of voxels expected
  const std::string msg = messageOf<InputError>([&] { openNiftiVolume(path); });
  EXPECT_TRUE(contains(msg, "expected at least 608 bytes, found 452")) << msg;
}

TEST(NiftiSource, TruncatedNiiGzIsReported) {
  test::TempDir dir;
  // The stream is whole but holds too few voxels.
  const std::string shortPath = dir.file("short.nii.gz");
  writeVolume(shortPath, headerFor({4, 4, 4}, 16), false, 100);
  auto src = openNiftiVolume(shortPath);
  std::string msg = messageOf<InputError>([&] { readAll(*src, 2); });
  EXPECT_TRUE(contains(msg, "truncated")) << msg;
  EXPECT_TRUE(contains(msg, "short.nii.gz")) << msg;

  // The compressed bytes are cut off.
  const std::string cutPath = dir.file("cut.nii.gz");
  writeVolume(cutPath, headerFor({32, 32, 32}, 4), false);
  std::vector<uint8_t> gz = test::readFile(cutPath);
  gz.resize(gz.size() / 2);
  test::writeFile(cutPath, gz);
  msg = messageOf<InputError>([&] { readAll(*openNiftiVolume(cutPath), 5); });
  EXPECT_TRUE(contains(msg, "truncated") || contains(msg, "gzip")) << msg;

  // Cut inside the header.
  gz.resize(20);
  test::writeFile(cutPath, gz);
  msg = messageOf<InputError>([&] { openNiftiVolume(cutPath); });
  EXPECT_TRUE(contains(msg, "truncated")) << msg;
}

TEST(NiftiSource, HostileHeadersThrowInputError) {
  test::TempDir dir;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  std::vector<std::pair<std::string, Header>> cases;
  auto add = [&](const std::string& what, auto tweak) {
    Header h = headerFor({3, 3, 3});
    tweak(h);
    cases.emplace_back(what, h);
  };
  add("negative dim", [](Header& h) { h.dim[2] = -5; });
  add("zero dim", [](Header& h) { h.dim[3] = 0; });
  add("huge dims", [](Header& h) { h.dim[1] = h.dim[3] = 32767; });
  add("dim[0] 0", [](Header& h) { h.dim[0] = 0; });
  add("dim[0] 2", [](Header& h) { h.dim[0] = 2; });
  add("dim[0] 8", [](Header& h) { h.dim[0] = 8; });
  add("dim[0] -1", [](Header& h) { h.dim[0] = -1; });
  add("NaN vox_offset", [nan](Header& h) { h.voxOffset = nan; });
  add("negative vox_offset", [](Header& h) { h.voxOffset = -352; });
  add("small vox_offset", [](Header& h) { h.voxOffset = 100; });
  add("fractional vox_offset", [](Header& h) { h.voxOffset = 352.5f; });
  add("enormous vox_offset", [](Header& h) { h.voxOffset = 1e30f; });
  add("far vox_offset", [](Header& h) { h.voxOffset = 1e14f; });
  add("sizeof_hdr 0", [](Header& h) { h.sizeofHdr = 0; });
  add("NIfTI-2", [](Header& h) { h.sizeofHdr = 540; });
  add("datatype 0", [](Header& h) { h.datatype = 0; });
  add("no magic", [](Header& h) { std::memset(h.magic, 0, 4); });
  add("junk magic", [](Header& h) { std::memcpy(h.magic, "\x01\xff\x7f", 4); });
  for (bool big : {false, true}) {
    for (const char* name : {"h.nii", "h.nii.gz"}) {
      for (const auto& [what, h] : cases) {
        SCOPED_TRACE(what + " " + name + (big ? " big" : " little"));
        const std::string path = dir.file(name);
        writeVolume(path, h, big, 27);
        // Opening refuses, or (a gzip stream too short for its header) the first slab does.
        messageOf<InputError>([&] {
          auto src = openNiftiVolume(path);
          std::vector<uint8_t> slice(src->info().sliceBytes());
          for (uint32_t z = 0; z < src->info().dims.z; ++z) src->readSlab(z, 1, slice.data());
        });
      }
    }
  }
  // Too short to hold a header at all.
  for (const char* name : {"tiny.nii", "tiny.nii.gz"}) {
    const std::string path = dir.file(name);
    writeNifti(path, test::randomBytes(100, 4));
    const std::string msg = messageOf<InputError>([&] { openNiftiVolume(path); });
    EXPECT_TRUE(contains(msg, "348")) << msg;
  }
}

TEST(NiftiSource, MissingFileIsIoError) {
  test::TempDir dir;
  for (const char* name : {"absent.nii", "absent.nii.gz"}) {
    const std::string path = dir.file(name);
    const std::string msg = messageOf<IoError>([&] { openNiftiVolume(path); });
    EXPECT_TRUE(contains(msg, name)) << msg;
    EXPECT_TRUE(contains(msg, std::strerror(ENOENT))) << msg;
    EXPECT_THROW(openVolume(path, nullptr), IoError);
  }
}

TEST(NiftiSource, OpenVolumePicksNiftiByNameAndSpacingOverrides) {
  test::TempDir dir;
  Header h = headerFor({3, 2, 4});
  h.pixdim[1] = h.pixdim[2] = h.pixdim[3] = 0.25f;
  for (const char* name : {"a.nii", "b.NII.GZ"}) {
    const std::string path = dir.file(name);
    const std::vector<uint8_t> host = writeVolume(path, h, false);
    auto src = openVolume(path, nullptr);
    EXPECT_EQ(src->info().spacing, glm::dvec3(0.25));
    // A --spacing equal to the default is still given: it replaces the file's.
    VolumeOverrides same;
    same.spacing = glm::dvec3(1.0);
    EXPECT_EQ(openVolume(path, same)->info().spacing, glm::dvec3(1.0));
    VolumeOverrides override;
    override.spacing = glm::dvec3(2, 3, 4);
    src = openVolume(path, override);
    EXPECT_EQ(src->info().spacing, glm::dvec3(2, 3, 4));
    EXPECT_EQ(src->info().dims, glm::u32vec3(3, 2, 4));
    EXPECT_EQ(readAll(*src, 3), host);
  }
}

TEST(NiftiSource, ReadsCh2Template) {
  const std::string path = "/usr/share/mricron/templates/ch2.nii.gz";
  if (!std::filesystem::exists(path)) GTEST_SKIP() << path << " is not installed";
  auto src = openVolume(path, nullptr);
  const VolumeInfo& info = src->info();
  EXPECT_EQ(info.dims, glm::u32vec3(181, 217, 181));
  EXPECT_EQ(info.type, VoxelType::kUInt8);
  EXPECT_EQ(info.description, "NIfTI-1 ch2.nii.gz");
  EXPECT_EQ(info.spacing, glm::dvec3(1.0));

  // Decompress it whole here and compare with what the slabs gave.
  gzFile gz = gzopen(path.c_str(), "rb");
  ASSERT_NE(gz, nullptr);
  std::vector<uint8_t> whole;
  uint8_t chunk[1 << 16];
  for (int n; (n = gzread(gz, chunk, sizeof chunk)) > 0;)
    whole.insert(whole.end(), chunk, chunk + n);
  gzclose(gz);
  float voxOffset;
  std::memcpy(&voxOffset, whole.data() + 108, 4);
  const size_t bytes = size_t(181) * 217 * 181;
  ASSERT_GE(whole.size(), size_t(voxOffset) + bytes);
  const std::vector<uint8_t> got = readAll(*src, 16);
  EXPECT_TRUE(std::equal(got.begin(), got.end(), whole.begin() + std::ptrdiff_t(voxOffset)));
  EXPECT_GT(*std::max_element(got.begin(), got.end()), 100);
}

}  // namespace
}  // namespace octvol
