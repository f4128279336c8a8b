// NIfTI-1: headers written here in both byte orders, as .nii and .nii.gz; spacing and
// scaling; every way a header can be wrong; the real ch2 template when installed.
#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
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
  uint8_t xyztUnits = 0;
  int16_t qformCode = 0;
  int16_t sformCode = 0;
  float quatern[3] = {0, 0, 0};  // b, c, d
  float qoffset[3] = {0, 0, 0};
  float srow[3][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}};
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
  out[123] = h.xyztUnits;
  put(out, 252, h.qformCode, big);
  put(out, 254, h.sformCode, big);
  for (int i = 0; i < 3; ++i) put(out, 256 + 4 * size_t(i), h.quatern[i], big);
  for (int i = 0; i < 3; ++i) put(out, 268 + 4 * size_t(i), h.qoffset[i], big);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) put(out, 280 + 16 * size_t(r) + 4 * size_t(c), h.srow[r][c], big);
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

// Bytes of a voxel of NIfTI datatype `code` (1 for codes the tests use as unsupported).
size_t codeWidth(int code) {
  switch (code) {
    case 4:
    case 512:
      return 2;
    case 8:
    case 16:
    case 768:
      return 4;
    case 64:
      return 8;
  }
  return 1;
}

// A small volume file with the given header tweaks; returns the host-order voxels.
std::vector<uint8_t> writeVolume(const std::string& path, Header h, bool big,
                                 size_t keepVoxelBytes = SIZE_MAX) {
  const size_t width = codeWidth(h.datatype);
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

TEST(NiftiSource, UnsupportedDatatypeNamesTheCodeAndTheSupportedOnes) {
  test::TempDir dir;
  const std::string path = dir.file("u.nii");
  const std::pair<int16_t, const char*> cases[] = {{256, "int8"},        {32, "complex64"},
                                                   {128, "rgb24"},       {1024, "int64"},
                                                   {1792, "complex128"}, {1234, "unknown"}};
  for (const auto& [code, name] : cases) {
    writeVolume(path, headerFor({2, 2, 2}, code), false);
    const std::string msg = messageOf<InputError>([&] { openNiftiVolume(path); });
    EXPECT_TRUE(contains(msg, std::to_string(code))) << msg;
    EXPECT_TRUE(contains(msg, name)) << msg;
    EXPECT_TRUE(contains(msg, "u.nii")) << msg;
    for (const char* ok : {"uint8", "int16", "int32", "float32", "float64", "uint16", "uint32"})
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

// ---- NIfTI-2 ----

// The NIfTI-2 header fields the reader looks at; the rest stay zero.
struct Header2 {
  int32_t sizeofHdr = 540;
  char magic[8] = {'n', '+', '2', '\0', '\r', '\n', '\032', '\n'};
  int16_t datatype = 2;
  int64_t dim[8] = {3, 1, 1, 1, 1, 1, 1, 1};
  double pixdim[8] = {1, 1, 1, 1, 1, 1, 1, 1};
  int64_t voxOffset = 544;
  double sclSlope = 1;
  double sclInter = 0;
  int32_t qformCode = 0;
  int32_t sformCode = 0;
  double quatern[3] = {0, 0, 0};
  double qoffset[3] = {0, 0, 0};
  double srow[3][4] = {{1, 0, 0, 0}, {0, 1, 0, 0}, {0, 0, 1, 0}};
  int32_t xyztUnits = 0;
};

// The 540-byte header, then (a single file) zeros up to vox_offset.
std::vector<uint8_t> headerBytes2(const Header2& h, bool big) {
  const bool sane = h.voxOffset >= 540 && h.voxOffset < 1000000;
  std::vector<uint8_t> out(sane ? size_t(h.voxOffset) : 540, 0);
  put(out, 0, h.sizeofHdr, big);
  std::memcpy(out.data() + 4, h.magic, 8);
  put(out, 12, h.datatype, big);
  put(out, 14, int16_t(8 * codeWidth(h.datatype)), big);
  for (int i = 0; i < 8; ++i) put(out, 16 + 8 * size_t(i), h.dim[i], big);
  for (int i = 0; i < 8; ++i) put(out, 104 + 8 * size_t(i), h.pixdim[i], big);
  put(out, 168, h.voxOffset, big);
  put(out, 176, h.sclSlope, big);
  put(out, 184, h.sclInter, big);
  put(out, 344, h.qformCode, big);
  put(out, 348, h.sformCode, big);
  for (int i = 0; i < 3; ++i) put(out, 352 + 8 * size_t(i), h.quatern[i], big);
  for (int i = 0; i < 3; ++i) put(out, 376 + 8 * size_t(i), h.qoffset[i], big);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) put(out, 400 + 32 * size_t(r) + 8 * size_t(c), h.srow[r][c], big);
  put(out, 500, h.xyztUnits, big);
  return out;
}

Header2 header2For(glm::u32vec3 dims, int16_t code = 2) {
  Header2 h;
  h.dim[1] = dims.x;
  h.dim[2] = dims.y;
  h.dim[3] = dims.z;
  h.datatype = code;
  return h;
}

// A NIfTI-2 single file (`name` .nii or .nii.gz) or, when `imageName` is given, a
// .hdr/.img pair; returns the host-order voxels.
std::vector<uint8_t> writeVolume2(const std::string& path, const Header2& h, bool big,
                                  const std::string& imagePath = {},
                                  size_t keepVoxelBytes = SIZE_MAX) {
  const size_t width = codeWidth(h.datatype);
  size_t n = 1;
  for (int i = 1; i <= 3; ++i) n *= size_t(std::clamp<int64_t>(h.dim[i], 1, 64));
  std::vector<uint8_t> host, stored;
  makeVoxels(n, width, big, 7, host, stored);
  stored.resize(std::min(keepVoxelBytes, stored.size()));
  std::vector<uint8_t> header = headerBytes2(h, big);
  if (imagePath.empty()) {
    header.insert(header.end(), stored.begin(), stored.end());
    writeNifti(path, header);
  } else {
    writeNifti(path, header);
    writeNifti(imagePath, stored);
  }
  return host;
}

constexpr TypeCase kTypes2[] = {{VoxelType::kUInt8, 2},
                                {VoxelType::kInt16, 4},
                                {VoxelType::kFloat32, 16},
                                {VoxelType::kUInt16, 512}};

TEST(NiftiSource, Nifti2SingleAndPairInBothByteOrdersPlainAndGzipped) {
  test::TempDir dir;
  const glm::u32vec3 dims{5, 3, 4};
  struct Layout {
    const char* header;
    const char* image;  // "" for a single file
    const char* format;
  };
  const Layout layouts[] = {{"v.nii", "", "NIfTI-2"},
                            {"v.nii.gz", "", "NIfTI-2"},
                            {"p.hdr", "p.img", "NIfTI-2 pair"},
                            {"q.hdr.gz", "q.img", "NIfTI-2 pair"},
                            {"r.hdr", "r.img.gz", "NIfTI-2 pair"}};
  for (const TypeCase& t : kTypes2) {
    for (bool big : {false, true}) {
      for (const Layout& l : layouts) {
        SCOPED_TRACE(std::string(format::voxelTypeName(t.type)) + " " + l.header +
                     (big ? " big" : " little"));
        Header2 h = header2For(dims, t.code);
        const bool pair = *l.image != '\0';
        if (pair) {
          std::memcpy(h.magic, "ni2", 4);
          h.voxOffset = 0;
        }
        h.pixdim[1] = 0.5;
        h.pixdim[2] = -2;
        h.pixdim[3] = 3;
        h.sclSlope = 2;
        h.sclInter = -1;
        const std::vector<uint8_t> host =
            writeVolume2(dir.file(l.header), h, big, pair ? dir.file(l.image) : "");
        // Either half of a pair opens it.
        for (const std::string& open :
             {std::string(l.header), pair ? std::string(l.image) : std::string(l.header)}) {
          auto src = openNiftiVolume(dir.file(open));
          EXPECT_EQ(src->info().format, l.format);
          EXPECT_EQ(src->info().description, std::string(l.format) + " " + l.header);
          EXPECT_EQ(src->info().dims, dims);
          EXPECT_EQ(src->info().type, t.type);
          EXPECT_EQ(src->info().wide, WideType::kNone);
          EXPECT_EQ(src->info().spacing, glm::dvec3(0.5, 2, 3));
          EXPECT_EQ(src->info().sclSlope, 2.0);
          EXPECT_EQ(src->info().sclInter, -1.0);
          EXPECT_FALSE(src->info().affine.has_value());
          for (uint32_t slab : {1u, 3u, dims.z}) EXPECT_EQ(readAll(*src, slab), host);
        }
      }
    }
  }
}

TEST(NiftiSource, Nifti2UnderAnotherNameIsSniffed) {
  test::TempDir dir;
  for (const char* name : {"volume.bin", "volume.bin.gz"}) {
    const std::string path = dir.file(name);
    const std::vector<uint8_t> host = writeVolume2(path, header2For({3, 4, 5}, 512), true);
    auto src = openVolume(path, nullptr);
    EXPECT_EQ(src->info().format, "NIfTI-2");
    EXPECT_EQ(readAll(*src, 2), host);
  }
}

TEST(NiftiSource, Nifti2EolBytesMayBeZeroButNotMangled) {
  test::TempDir dir;
  const std::string path = dir.file("e.nii");
  Header2 h = header2For({2, 2, 2});
  std::memset(h.magic + 4, 0, 4);
  writeVolume2(path, h, false);
  EXPECT_EQ(openNiftiVolume(path)->info().format, "NIfTI-2");
  std::memcpy(h.magic + 4, "\n\032\n\0", 4);  // \r\n became \n
  writeVolume2(path, h, false);
  const std::string msg = messageOf<InputError>([&] { openNiftiVolume(path); });
  EXPECT_TRUE(contains(msg, "text-mode")) << msg;
}

TEST(NiftiSource, Nifti2HostileHeadersThrowInputError) {
  test::TempDir dir;
  const double nan = std::numeric_limits<double>::quiet_NaN();
  std::vector<std::pair<std::string, Header2>> cases;
  auto add = [&](const std::string& what, auto tweak) {
    Header2 h = header2For({3, 3, 3});
    tweak(h);
    cases.emplace_back(what, h);
  };
  add("negative dim", [](Header2& h) { h.dim[2] = -5; });
  add("zero dim", [](Header2& h) { h.dim[3] = 0; });
  add("dim beyond 32 bits", [](Header2& h) { h.dim[1] = int64_t(1) << 40; });
  add("dim beyond 2^31", [](Header2& h) { h.dim[1] = (int64_t(1) << 31) + 1; });
  add("huge dims", [](Header2& h) { h.dim[1] = h.dim[2] = h.dim[3] = int64_t(1) << 31; });
  add("dim[0] 2", [](Header2& h) { h.dim[0] = 2; });
  add("dim[0] huge", [](Header2& h) { h.dim[0] = int64_t(1) << 40; });
  add("time series", [](Header2& h) {
    h.dim[0] = 4;
    h.dim[4] = 3;
  });
  add("negative vox_offset", [](Header2& h) { h.voxOffset = -544; });
  add("vox_offset inside the header", [](Header2& h) { h.voxOffset = 352; });
  add("vox_offset 2^62", [](Header2& h) { h.voxOffset = int64_t(1) << 62; });
  add("vox_offset min int64", [](Header2& h) { h.voxOffset = INT64_MIN; });
  add("NaN pixdim", [nan](Header2& h) { h.pixdim[2] = nan; });
  add("zero pixdim", [](Header2& h) { h.pixdim[1] = 0; });
  add("datatype int64", [](Header2& h) { h.datatype = 1024; });
  add("datatype 0", [](Header2& h) { h.datatype = 0; });
  add("NIfTI-1 magic", [](Header2& h) { std::memcpy(h.magic, "n+1", 4); });
  add("no magic", [](Header2& h) { std::memset(h.magic, 0, 8); });
  add("pair magic", [](Header2& h) { std::memcpy(h.magic, "ni2", 4); });
  add("NaN sform", [nan](Header2& h) {
    h.sformCode = 1;
    h.srow[1][3] = nan;
  });
  add("singular sform", [](Header2& h) {
    h.sformCode = 2;
    h.srow[2][2] = 0;
  });
  add("NaN quaternion", [nan](Header2& h) {
    h.qformCode = 1;
    h.quatern[1] = nan;
  });
  add("infinite qoffset", [](Header2& h) {
    h.qformCode = 1;
    h.qoffset[0] = std::numeric_limits<double>::infinity();
  });
  for (bool big : {false, true}) {
    for (const char* name : {"h.nii", "h.nii.gz"}) {
      for (const auto& [what, h] : cases) {
        SCOPED_TRACE(what + " " + name + (big ? " big" : " little"));
        const std::string path = dir.file(name);
        writeVolume2(path, h, big, {}, 27);
        messageOf<InputError>([&] {
          auto src = openNiftiVolume(path);
          std::vector<uint8_t> slice(src->info().sliceBytes());
          for (uint32_t z = 0; z < src->info().dims.z; ++z) src->readSlab(z, 1, slice.data());
        });
      }
    }
  }
  // Truncated: inside the header, and voxels missing.
  for (bool big : {false, true}) {
    for (const char* name : {"t.nii", "t.nii.gz"}) {
      SCOPED_TRACE(std::string(name) + (big ? " big" : " little"));
      const std::string path = dir.file(name);
      std::vector<uint8_t> bytes = headerBytes2(header2For({4, 4, 4}), big);
      bytes.resize(400);
      writeNifti(path, bytes);
      std::string msg = messageOf<InputError>([&] { openNiftiVolume(path); });
      EXPECT_TRUE(contains(msg, "540")) << msg;
      EXPECT_TRUE(contains(msg, "400")) << msg;
      writeVolume2(path, header2For({4, 4, 4}, 16), big, {}, 100);
      msg = messageOf<InputError>([&] { readAll(*openNiftiVolume(path), 4); });
      EXPECT_TRUE(contains(msg, "truncated")) << msg;
    }
  }
  // A NIfTI-2 header named .hdr without the "ni2" magic is not Analyze 7.5.
  Header2 h = header2For({2, 2, 2});
  std::memset(h.magic, 0, 8);
  h.voxOffset = 0;
  writeVolume2(dir.file("a.hdr"), h, false, dir.file("a.img"));
  const std::string msg = messageOf<InputError>([&] { openNiftiVolume(dir.file("a.hdr")); });
  EXPECT_TRUE(contains(msg, "ni2")) << msg;
}

// ---- Wide types ----

TEST(NiftiSource, Int32Uint32AndFloat64ComeThroughWide) {
  test::TempDir dir;
  const glm::u32vec3 dims{3, 2, 2};
  const std::vector<int32_t> i32 = {-2147483647 - 1, -1, 0,  1,  65536, 2147483647,
                                    -70000,          12, 13, 14, 15,    16};
  const std::vector<uint32_t> u32 = {0, 1, 65535, 65536, 4294967295u, 3000000000u,
                                     7, 8, 9,     10,    11,          12};
  const std::vector<double> f64 = {0.1, -1e300, 1e-300, 3.5, -0.0, 2.0, 1e10, -7, 8, 9, 10, 11};
  struct Case {
    int16_t code;
    WideType wide;
    std::vector<uint8_t> host;
  };
  auto bytesOf = [](const auto& v) {
    const auto* p = reinterpret_cast<const uint8_t*>(v.data());
    return std::vector<uint8_t>(p, p + v.size() * sizeof(v[0]));
  };
  const Case cases[] = {{8, WideType::kInt32, bytesOf(i32)},
                        {768, WideType::kUInt32, bytesOf(u32)},
                        {64, WideType::kFloat64, bytesOf(f64)}};
  for (const Case& c : cases) {
    const size_t width = wideBytes(c.wide);
    std::vector<uint8_t> stored[2] = {c.host, c.host};  // little, big
    for (size_t i = 0; i < c.host.size(); i += width)
      std::reverse(stored[1].begin() + std::ptrdiff_t(i),
                   stored[1].begin() + std::ptrdiff_t(i + width));
    for (int version : {1, 2}) {
      for (bool big : {false, true}) {
        for (const char* name : {"w.nii", "w.nii.gz"}) {
          SCOPED_TRACE(std::string(wideTypeName(c.wide)) + " NIfTI-" + std::to_string(version) +
                       " " + name + (big ? " big" : " little"));
          std::vector<uint8_t> file = version == 1 ? headerBytes(headerFor(dims, c.code), big)
                                                   : headerBytes2(header2For(dims, c.code), big);
          file.insert(file.end(), stored[big].begin(), stored[big].end());
          const std::string path = dir.file(name);
          writeNifti(path, file);
          auto src = openNiftiVolume(path);
          EXPECT_EQ(src->info().wide, c.wide);
          EXPECT_EQ(src->info().sliceBytes(), uint64_t(dims.x) * dims.y * width);
          for (uint32_t slab : {1u, 2u}) EXPECT_EQ(readAll(*src, slab), c.host);
        }
      }
    }
  }
  // A wide file one slice short is truncated, by the wide size.
  const std::string path = dir.file("short.nii");
  std::vector<uint8_t> file = headerBytes(headerFor(dims, 64), false);
  file.insert(file.end(), cases[2].host.begin(), cases[2].host.end() - 48);
  test::writeFile(path, file);
  const std::string msg = messageOf<InputError>([&] { openNiftiVolume(path); });
  EXPECT_TRUE(contains(msg, "float64")) << msg;
  EXPECT_TRUE(contains(msg, "96 bytes of voxels")) << msg;
}

// ---- World transform ----

void expectNear(const glm::dmat4& got, const glm::dmat4& want, double tolerance) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r)
      EXPECT_NEAR(got[c][r], want[c][r], tolerance) << "row " << r << " column " << c;
}

// The affine from rows (as NIfTI's srow_x/y/z and a last row 0 0 0 1).
glm::dmat4 fromRows(const double rows[3][4]) {
  glm::dmat4 m(1.0);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) m[c][r] = rows[r][c];
  return m;
}

// nifti1.h's qform, written out from its formula (not through glm's quaternions).
glm::dmat4 qformByHand(double b, double c, double d, const glm::dvec3& pixdim, double qfac,
                       const glm::dvec3& offset) {
  const double a = std::sqrt(1 - b * b - c * c - d * d);
  const double R[3][3] = {
      {a * a + b * b - c * c - d * d, 2 * b * c - 2 * a * d, 2 * b * d + 2 * a * c},
      {2 * b * c + 2 * a * d, a * a + c * c - b * b - d * d, 2 * c * d - 2 * a * b},
      {2 * b * d - 2 * a * c, 2 * c * d + 2 * a * b, a * a + d * d - c * c - b * b}};
  const double scale[3] = {pixdim.x, pixdim.y, pixdim.z * qfac};
  double rows[3][4];
  for (int r = 0; r < 3; ++r) {
    for (int k = 0; k < 3; ++k) rows[r][k] = R[r][k] * scale[k];
    rows[r][3] = offset[r];
  }
  return fromRows(rows);
}

TEST(NiftiSource, SformGivesTheAffineAndWinsOverTheQform) {
  test::TempDir dir;
  const double rows[3][4] = {{-0.9, 0.1, 0.2, 90.5}, {0.05, 1.1, -0.3, -126}, {0, 0.25, 2.5, -72}};
  for (int version : {1, 2}) {
    for (bool big : {false, true}) {
      SCOPED_TRACE("NIfTI-" + std::to_string(version) + (big ? " big" : " little"));
      const std::string path = dir.file("s.nii.gz");
      if (version == 1) {
        Header h = headerFor({4, 3, 2});
        h.sformCode = 4;
        h.qformCode = 1;  // ignored: the sform comes first
        h.quatern[2] = 0.5f;
        h.xyztUnits = 2 | 8;  // mm and seconds
        for (int r = 0; r < 3; ++r)
          for (int c = 0; c < 4; ++c) h.srow[r][c] = float(rows[r][c]);
        writeVolume(path, h, big);
      } else {
        Header2 h = header2For({4, 3, 2});
        h.sformCode = 4;
        h.qformCode = 1;
        h.quatern[2] = 0.5;
        h.xyztUnits = 2 | 8;
        std::memcpy(h.srow, rows, sizeof rows);
        writeVolume2(path, h, big);
      }
      auto src = openNiftiVolume(path);
      ASSERT_TRUE(src->info().affine.has_value());
      EXPECT_EQ(src->info().affineSource, "sform");
      EXPECT_EQ(src->info().spaceUnit, SpaceUnit::kMillimetre);
      // NIfTI-1 holds floats, NIfTI-2 doubles.
      expectNear(*src->info().affine, fromRows(rows), version == 1 ? 1e-5 : 0);
    }
  }
}

TEST(NiftiSource, QformGivesTheAffineFromQuaternionQfacAndPixdim) {
  test::TempDir dir;
  struct Case {
    const char* what;
    double b, c, d, qfac;
  };
  const double s15 = std::sin(M_PI / 12), c15 = std::cos(M_PI / 12);
  const Case cases[] = {
      {"identity", 0, 0, 0, 1},
      {"identity, qfac -1", 0, 0, 0, -1},
      {"qfac 0 means 1", 0, 0, 0, 0},
      {"30 degrees about z", 0, 0, s15, 1},
      {"oblique", 0.1, -0.2, 0.3, 1},
      {"oblique, qfac -1", -0.35, 0.25, 0.05, -1},
      {"180 degrees about x (a = 0)", 1, 0, 0, 1},
  };
  const glm::dvec3 pixdim(0.8, 1.25, 2.0), offset(-90, 126.5, -72.25);
  for (const Case& k : cases) {
    for (int version : {1, 2}) {
      for (bool big : {false, true}) {
        SCOPED_TRACE(std::string(k.what) + " NIfTI-" + std::to_string(version) +
                     (big ? " big" : " little"));
        const std::string path = dir.file("q.nii");
        if (version == 1) {
          Header h = headerFor({3, 3, 3});
          h.qformCode = 1;
          h.quatern[0] = float(k.b), h.quatern[1] = float(k.c), h.quatern[2] = float(k.d);
          for (int i = 0; i < 3; ++i) h.qoffset[i] = float(offset[i]);
          h.pixdim[0] = float(k.qfac);
          for (int i = 0; i < 3; ++i) h.pixdim[i + 1] = float(pixdim[i]);
          h.xyztUnits = 3;
          writeVolume(path, h, big);
        } else {
          Header2 h = header2For({3, 3, 3});
          h.qformCode = 1;
          h.quatern[0] = k.b, h.quatern[1] = k.c, h.quatern[2] = k.d;
          for (int i = 0; i < 3; ++i) h.qoffset[i] = offset[i];
          h.pixdim[0] = k.qfac;
          for (int i = 0; i < 3; ++i) h.pixdim[i + 1] = pixdim[i];
          h.xyztUnits = 3;
          writeVolume2(path, h, big);
        }
        auto src = openNiftiVolume(path);
        ASSERT_TRUE(src->info().affine.has_value());
        EXPECT_EQ(src->info().affineSource, "qform");
        EXPECT_EQ(src->info().spaceUnit, SpaceUnit::kMicrometre);
        const double tolerance = version == 1 ? 1e-5 : 1e-12;
        expectNear(*src->info().affine,
                   qformByHand(k.b, k.c, k.d, pixdim, k.qfac < 0 ? -1 : 1, offset), tolerance);
      }
    }
  }
  // The 30-degree case by plain trigonometry, and the qfac flip on the third column.
  Header2 h = header2For({3, 3, 3});
  h.qformCode = 2;
  h.quatern[2] = s15;
  h.pixdim[0] = -1;
  h.pixdim[1] = 2;
  h.pixdim[2] = 3;
  h.pixdim[3] = 4;
  writeVolume2(dir.file("r.nii"), h, false);
  (void)c15;
  const double c30 = std::cos(M_PI / 6), s30 = std::sin(M_PI / 6);
  const double rows[3][4] = {{2 * c30, -3 * s30, 0, 0}, {2 * s30, 3 * c30, 0, 0}, {0, 0, -4, 0}};
  expectNear(*openNiftiVolume(dir.file("r.nii"))->info().affine, fromRows(rows), 1e-12);
}

TEST(NiftiSource, NoTransformCodeOrSpacingOverrideLeavesTheAffineUnset) {
  test::TempDir dir;
  Header h = headerFor({2, 2, 2});
  h.srow[0][0] = 5;  // present but not selected: codes 0
  h.quatern[0] = 0.5f;
  h.xyztUnits = 1;
  const std::string path = dir.file("n.nii");
  writeVolume(path, h, false);
  auto src = openNiftiVolume(path);
  EXPECT_FALSE(src->info().affine.has_value());
  EXPECT_EQ(src->info().affineSource, "");
  EXPECT_EQ(src->info().spaceUnit, SpaceUnit::kMetre);

  // Negative codes select nothing either.
  h.sformCode = -1;
  h.qformCode = -3;
  writeVolume(path, h, false);
  EXPECT_FALSE(openNiftiVolume(path)->info().affine.has_value());

  // --spacing replaces the header's geometry: a sform, even a damaged one, is unread.
  h.sformCode = 1;
  h.srow[1][1] = std::numeric_limits<float>::quiet_NaN();
  writeVolume(path, h, false);
  EXPECT_THROW(openNiftiVolume(path), InputError);
  VolumeOverrides given;
  given.spacing = glm::dvec3(2.0);
  src = openVolume(path, given);
  EXPECT_FALSE(src->info().affine.has_value());
  EXPECT_EQ(src->info().spacing, glm::dvec3(2.0));

  // A NaN sform that is not selected does not matter; the qform is used.
  h.sformCode = 0;
  h.qformCode = 1;
  h.quatern[0] = 0;
  writeVolume(path, h, false);
  EXPECT_EQ(openNiftiVolume(path)->info().affineSource, "qform");

  // Analyze 7.5 has no transform.
  Header a = headerFor({2, 2, 2});
  std::memset(a.magic, 0, 4);
  a.voxOffset = 0;
  a.sformCode = 1;  // Analyze's bytes there mean something else
  test::writeFile(dir.file("an.hdr"), headerBytes(a, false));
  test::writeFile(dir.file("an.img"), std::vector<uint8_t>(8, 1));
  src = openNiftiVolume(dir.file("an.hdr"));
  EXPECT_EQ(src->info().format, "Analyze 7.5");
  EXPECT_FALSE(src->info().affine.has_value());
}

TEST(NiftiSource, SpaceUnitsFromTheLowBitsOfXyztUnits) {
  test::TempDir dir;
  const std::pair<int, SpaceUnit> cases[] = {
      {0, SpaceUnit::kUnknown},    {1, SpaceUnit::kMetre},           {2, SpaceUnit::kMillimetre},
      {3, SpaceUnit::kMicrometre}, {2 | 16, SpaceUnit::kMillimetre}, {4, SpaceUnit::kUnknown},
      {7, SpaceUnit::kUnknown},    {24, SpaceUnit::kUnknown}};
  for (const auto& [units, want] : cases) {
    SCOPED_TRACE(units);
    Header h = headerFor({2, 2, 2});
    h.xyztUnits = uint8_t(units);
    writeVolume(dir.file("u.nii"), h, true);
    EXPECT_EQ(openNiftiVolume(dir.file("u.nii"))->info().spaceUnit, want);
    Header2 h2 = header2For({2, 2, 2});
    h2.xyztUnits = units;
    writeVolume2(dir.file("u2.nii"), h2, true);
    EXPECT_EQ(openNiftiVolume(dir.file("u2.nii"))->info().spaceUnit, want);
  }
}

TEST(NiftiSource, DamagedSelectedTransformIsRefusedNamingIt) {
  test::TempDir dir;
  const std::string path = dir.file("d.nii");
  Header h = headerFor({2, 2, 2});
  h.sformCode = 2;
  h.srow[0][2] = std::numeric_limits<float>::infinity();
  writeVolume(path, h, false);
  std::string msg = messageOf<InputError>([&] { openNiftiVolume(path); });
  EXPECT_TRUE(contains(msg, "sform_code is 2")) << msg;
  EXPECT_TRUE(contains(msg, "--spacing")) << msg;

  h = headerFor({2, 2, 2});
  h.sformCode = 1;
  for (auto& row : h.srow) std::fill(row, row + 4, 0.0f);  // every voxel at one point
  writeVolume(path, h, false);
  msg = messageOf<InputError>([&] { openNiftiVolume(path); });
  EXPECT_TRUE(contains(msg, "singular")) << msg;

  h = headerFor({2, 2, 2});
  h.qformCode = 1;
  h.quatern[1] = std::numeric_limits<float>::quiet_NaN();
  writeVolume(path, h, false);
  msg = messageOf<InputError>([&] { openNiftiVolume(path); });
  EXPECT_TRUE(contains(msg, "qform_code is 1")) << msg;
}

// ---- Files nibabel writes ----

// Writes NIfTI-2 and NIfTI-1 files of the wide types, in both byte orders, with a
// sform or only a qform, and for each its voxels (x fastest, little-endian) and the
// affine nibabel reads from it.
constexpr const char* kNibabelWriter = R"(
import sys, numpy as np, nibabel as nib
out = sys.argv[1]
oblique = np.array([[0.9, -0.3, 0.1, -40.5], [0.3, 0.9, 0.2, 12.0], [-0.1, -0.2, 1.95, 3.25],
                    [0, 0, 0, 1]])
rot = nib.eulerangles.euler2mat(0.3, -0.2, 0.1)
qonly = np.eye(4)
qonly[:3, :3] = rot @ np.diag([1.5, 0.75, -2.0])  # a flip: qfac -1
qonly[:3, 3] = [10, -20, 30]
cases = [('a.nii', nib.Nifti2Image, nib.Nifti2Header, np.int32, '<', oblique, True),
         ('b.nii.gz', nib.Nifti2Image, nib.Nifti2Header, np.float64, '>', qonly, False),
         ('c.nii', nib.Nifti2Image, nib.Nifti2Header, np.uint32, '>', oblique, True),
         ('d.nii.gz', nib.Nifti1Image, nib.Nifti1Header, np.uint32, '>', qonly, False),
         ('e.nii', nib.Nifti1Image, nib.Nifti1Header, np.uint16, '<', qonly, False),
         ('f.img', nib.Nifti2Pair, nib.Nifti2Header, np.int16, '>', oblique, True)]
rng = np.random.default_rng(5)
for name, image, header, dtype, order, affine, sform in cases:
    shape = (5, 4, 3)
    if np.issubdtype(dtype, np.integer):
        info = np.iinfo(dtype)
        data = rng.integers(info.min, info.max, size=shape, dtype=dtype, endpoint=True)
    else:
        data = rng.normal(size=shape) * 1e5
    img = image(data, None, header=header(endianness=order))
    img.set_data_dtype(dtype)  # else the header's (float32) is taken
    img.set_qform(affine, code=1)
    img.set_sform(affine if sform else None, code=2 if sform else 0)
    img.header.set_xyzt_units('mm')
    nib.save(img, out + '/' + name)
    back = nib.load(out + '/' + name)
    np.ascontiguousarray(data.transpose(2, 1, 0)).astype(np.dtype(dtype).newbyteorder('<')).tofile(
        out + '/' + name + '.raw')
    np.savetxt(out + '/' + name + '.affine', back.affine)
    print(name, back.header['sform_code'], back.header['qform_code'])
)";

TEST(NiftiSource, ReadsWhatNibabelWritesWithItsAffine) {
  if (test::run("/usr/bin/python3 -c 'import nibabel'").exitCode != 0)
    GTEST_SKIP() << "nibabel is not installed for /usr/bin/python3";
  test::TempDir dir;
  { std::ofstream(dir.file("write.py")) << kNibabelWriter; }
  const test::RunResult r =
      test::run("/usr/bin/python3 " + dir.file("write.py") + " " + dir.path().string());
  ASSERT_EQ(r.exitCode, 0) << r.out;
  struct Case {
    const char* name;
    const char* format;
    WideType wide;
    VoxelType type;
    const char* source;
  };
  const Case cases[] = {{"a.nii", "NIfTI-2", WideType::kInt32, VoxelType::kUInt8, "sform"},
                        {"b.nii.gz", "NIfTI-2", WideType::kFloat64, VoxelType::kUInt8, "qform"},
                        {"c.nii", "NIfTI-2", WideType::kUInt32, VoxelType::kUInt8, "sform"},
                        {"d.nii.gz", "NIfTI-1", WideType::kUInt32, VoxelType::kUInt8, "qform"},
                        {"e.nii", "NIfTI-1", WideType::kNone, VoxelType::kUInt16, "qform"},
                        {"f.img", "NIfTI-2 pair", WideType::kNone, VoxelType::kInt16, "sform"}};
  for (const Case& c : cases) {
    SCOPED_TRACE(c.name);
    // The reader itself: openVolume() would store or refuse the wide values.
    auto src = openNiftiVolume(dir.file(c.name));
    const VolumeInfo& info = src->info();
    EXPECT_EQ(info.format, c.format);
    EXPECT_EQ(info.wide, c.wide);
    if (c.wide == WideType::kNone) {
      EXPECT_EQ(info.type, c.type);
    }
    EXPECT_EQ(info.dims, glm::u32vec3(5, 4, 3));
    EXPECT_EQ(info.spaceUnit, SpaceUnit::kMillimetre);
    EXPECT_EQ(info.affineSource, c.source);
    std::ifstream affineText(dir.file(std::string(c.name) + ".affine"));
    glm::dmat4 want(1.0);
    for (int row = 0; row < 4; ++row)
      for (int col = 0; col < 4; ++col) affineText >> want[col][row];
    ASSERT_TRUE(affineText) << "no affine from nibabel";
    ASSERT_TRUE(info.affine.has_value());
    expectNear(*info.affine, want, 1e-5);
    EXPECT_EQ(readAll(*src, 2), test::readFile(dir.file(std::string(c.name) + ".raw")));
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
  // Its sform (code 4, MNI) as nibabel reads it: 1 mm axes, origin at (-90, -125, -71).
  ASSERT_TRUE(info.affine.has_value());
  EXPECT_EQ(info.affineSource, "sform");
  glm::dmat4 mni(1.0);
  mni[3] = glm::dvec4(-90, -125, -71, 1);
  EXPECT_EQ(*info.affine, mni);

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
