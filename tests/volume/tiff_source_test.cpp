// TIFF stacks written here with OpenImageIO: multi-page files and numbered series of
// every sample type, ImageJ and resolution spacing, and the inputs that must be
// refused (mismatched pages, a missing number, truncated or foreign files, colour,
// hyperstacks); then a stack through octbuild and back.
#include <gtest/gtest.h>
#include <sys/stat.h>

#include <cstring>
#include <filesystem>
#include <fstream>

#include "format/error.h"
#include "lib/image/tiff_stack.h"
#include "lib/volume/volume_source.h"
#include "tests/test_util.h"
#include "tests/volume/source_test_util.h"
#include "tests/volume/tiff_writer.h"

namespace octvol {
namespace {

using test::contains;
using test::messageOf;
using test::TiffPageSpec;

struct SampleCase {
  const char* oiioType;
  size_t bytes;
  std::optional<VoxelType> type;  // unset: delivered wide
  WideType wide;
};
const SampleCase kSamples[] = {
    {"uint8", 1, VoxelType::kUInt8, WideType::kNone},
    {"uint16", 2, VoxelType::kUInt16, WideType::kNone},
    {"int16", 2, VoxelType::kInt16, WideType::kNone},
    {"float", 4, VoxelType::kFloat32, WideType::kNone},
    {"uint", 4, std::nullopt, WideType::kUInt32},
    {"int", 4, std::nullopt, WideType::kInt32},
    {"double", 8, std::nullopt, WideType::kFloat64},
};

// Random pages of `bytes`-byte samples; floats kept finite (no all-ones exponent).
std::vector<std::vector<uint8_t>> randomPages(uint32_t w, uint32_t h, uint32_t n, size_t bytes,
                                              uint64_t seed, bool isFloat = false) {
  std::vector<std::vector<uint8_t>> pages;
  for (uint32_t z = 0; z < n; ++z) {
    std::vector<uint8_t> p = test::randomBytes(size_t(w) * h * bytes, seed + z);
    if (isFloat)
      for (size_t i = 0; i < p.size(); i += bytes) p[i + bytes - 1] &= 0x3F;  // |v| small, finite
    pages.push_back(std::move(p));
  }
  return pages;
}

std::vector<uint8_t> joined(const std::vector<std::vector<uint8_t>>& pages) {
  std::vector<uint8_t> out;
  for (const auto& p : pages) out.insert(out.end(), p.begin(), p.end());
  return out;
}

// The whole volume in slabs of `slab` slices, in the size readSlab() delivers.
std::vector<uint8_t> readAllSamples(VolumeSource& src, uint32_t slab) {
  const VolumeInfo& info = src.info();
  std::vector<uint8_t> out(info.dims.z * info.sliceBytes());
  for (uint32_t z = 0; z < info.dims.z; z += slab)
    src.readSlab(z, std::min(slab, info.dims.z - z), out.data() + z * info.sliceBytes());
  return out;
}

TiffPageSpec page(uint32_t w, uint32_t h, const std::string& type = "uint16") {
  TiffPageSpec s;
  s.width = w;
  s.height = h;
  s.type = type;
  return s;
}

std::string numbered(const test::TempDir& dir, const char* format, int n) {
  char name[64];
  std::snprintf(name, sizeof name, format, n);
  return dir.file(name);
}

// ---- Reading back ----

TEST(TiffSource, MultiPageFilesOfEveryTypeReadBack) {
  test::TempDir dir;
  for (const SampleCase& c : kSamples) {
    SCOPED_TRACE(c.oiioType);
    const bool isFloat = std::string(c.oiioType) == "float" || std::string(c.oiioType) == "double";
    const auto pages = randomPages(7, 5, 4, c.bytes, 11, isFloat);
    const std::string path = dir.file(std::string("stack_") + c.oiioType + ".tif");
    test::writeTiff(path, {page(7, 5, c.oiioType)}, pages);
    const auto src = openTiffVolume(path);
    const VolumeInfo& info = src->info();
    EXPECT_EQ(info.dims, glm::u32vec3(7, 5, 4));
    EXPECT_EQ(info.wide, c.wide);
    if (c.type) {
      EXPECT_EQ(info.type, *c.type);
    }
    EXPECT_EQ(info.format, "TIFF");
    EXPECT_FALSE(info.affine.has_value());
    EXPECT_EQ(info.spacing, glm::dvec3(1.0));
    EXPECT_EQ(info.spaceUnit, SpaceUnit::kUnknown);
    EXPECT_EQ(readAllSamples(*src, 3), joined(pages));  // slabs across the page boundary
    EXPECT_EQ(readAllSamples(*src, 1), joined(pages));
  }
}

TEST(TiffSource, OpenVolumePicksTiffByNameAndByContent) {
  test::TempDir dir;
  const auto pages = randomPages(6, 4, 3, 2, 21);
  test::writeTiff(dir.file("v.TIFF"), {page(6, 4)}, pages);
  auto src = openVolume(dir.file("v.TIFF"), VolumeOverrides{});
  EXPECT_EQ(src->info().type, VoxelType::kUInt16);
  EXPECT_EQ(test::readAll(*src, 2), joined(pages));
  // The same bytes under a name no reader claims: told by the magic.
  std::filesystem::copy_file(dir.file("v.TIFF"), dir.file("v.dat"));
  src = openVolume(dir.file("v.dat"), VolumeOverrides{});
  EXPECT_EQ(src->info().format, "TIFF");
  EXPECT_EQ(test::readAll(*src, 3), joined(pages));
  // Raw-only flags are refused rather than dropped.
  VolumeOverrides given;
  given.dims = glm::u32vec3(6, 4, 3);
  EXPECT_TRUE(
      contains(messageOf<UsageError>([&] { openVolume(dir.file("v.TIFF"), given); }), "--dims"));
  EXPECT_EQ(volumeFiles(dir.file("v.TIFF")), std::vector<std::string>{dir.file("v.TIFF")});
}

TEST(TiffSource, NumberedSeriesByPatternHashesAndFolder) {
  test::TempDir dir;
  const auto pages = randomPages(9, 6, 5, 2, 31);
  std::vector<std::string> files;
  for (int i = 0; i < 5; ++i) {
    files.push_back(numbered(dir, "slice_%04d.tif", i + 1));  // numbered from 1
    test::writeTiff(files.back(), {page(9, 6, "int16")}, {pages[size_t(i)]});
  }
  for (const std::string& spec :
       {dir.file("slice_%04d.tif"), dir.file("slice_####.tif"), dir.path().string()}) {
    SCOPED_TRACE(spec);
    const auto src = openVolume(spec, VolumeOverrides{});
    EXPECT_EQ(src->info().dims, glm::u32vec3(9, 6, 5));
    EXPECT_EQ(src->info().type, VoxelType::kInt16);
    EXPECT_EQ(src->info().format, "TIFF series");
    EXPECT_EQ(test::readAll(*src, 2), joined(pages));
    EXPECT_EQ(volumeFiles(spec), files);
  }
  // %d prints no zeros, so it names none of these files.
  const std::string msg =
      messageOf<InputError>([&] { openVolume(dir.file("slice_%d.tif"), VolumeOverrides{}); });
  EXPECT_TRUE(contains(msg, "no file matches")) << msg;
  EXPECT_TRUE(contains(messageOf<InputError>([&] { TiffStack::open(dir.file("a_%d_%d.tif")); }),
                       "more than one"));
  EXPECT_TRUE(contains(messageOf<InputError>([&] { TiffStack::open(dir.file("a_%x.tif")); }),
                       "not a series placeholder"));
}

TEST(TiffSource, AFolderWithAStrayFileIsRefused) {
  test::TempDir dir;
  for (int i = 0; i < 3; ++i)
    test::writeTiff(numbered(dir, "z%d.tif", i), {page(3, 3, "uint8")}, randomPages(3, 3, 1, 1, 5));
  test::writeTiff(dir.file("preview.tif"), {page(3, 3, "uint8")}, randomPages(3, 3, 1, 1, 6));
  std::string msg = messageOf<InputError>([&] { TiffStack::open(dir.path().string()); });
  EXPECT_TRUE(contains(msg, "preview.tif")) << msg;
  std::filesystem::remove(dir.file("preview.tif"));
  test::writeTiff(dir.file("y7.tif"), {page(3, 3, "uint8")}, randomPages(3, 3, 1, 1, 6));
  msg = messageOf<InputError>([&] { TiffStack::open(dir.path().string()); });
  EXPECT_TRUE(contains(msg, "named differently")) << msg;
  std::filesystem::remove(dir.file("y7.tif"));
  EXPECT_EQ(TiffStack::open(dir.path().string())->info().depth, 3u);
  test::TempDir empty;
  EXPECT_TRUE(
      contains(messageOf<InputError>([&] { TiffStack::open(empty.path().string()); }), "no .tif"));
  // openVolume() reads a folder without .tif files as DICOM; its message names both.
  const std::string folder =
      messageOf<InputError>([&] { openVolume(empty.path().string(), nullptr); });
  EXPECT_TRUE(contains(folder, "no DICOM images")) << folder;
  EXPECT_TRUE(contains(folder, ".tif")) << folder;
}

// ---- Spacing ----

TEST(TiffSource, ImageJSpacingAndUnit) {
  test::TempDir dir;
  TiffPageSpec s = page(4, 3);
  s.description = "ImageJ=1.53t\nimages=2\nslices=2\nunit=micron\nspacing=2.5\nloop=false\n";
  s.xResolution = 2;  // pixels per micron
  s.yResolution = 4;
  s.resolutionUnit = "none";
  test::writeTiff(dir.file("ij.tif"), {s}, randomPages(4, 3, 2, 2, 41));
  auto src = openVolume(dir.file("ij.tif"), VolumeOverrides{});
  EXPECT_EQ(src->info().spacing, glm::dvec3(0.5, 0.25, 2.5));
  EXPECT_EQ(src->info().spaceUnit, SpaceUnit::kMicrometre);

  // --spacing replaces what the file says.
  VolumeOverrides given;
  given.spacing = glm::dvec3(1, 2, 3);
  src = openVolume(dir.file("ij.tif"), given);
  EXPECT_EQ(src->info().spacing, glm::dvec3(1, 2, 3));

  // Nanometres come out in micrometres.
  s.description = "ImageJ=1.53t\nimages=2\nslices=2\nunit=nm\nspacing=500\n";
  s.xResolution = s.yResolution = 2;  // 0.5 nm per pixel
  test::writeTiff(dir.file("nm.tif"), {s}, randomPages(4, 3, 2, 2, 42));
  const glm::dvec3 nm = openTiffVolume(dir.file("nm.tif"))->info().spacing;
  EXPECT_NEAR(nm.x, 0.0005, 1e-12);
  EXPECT_NEAR(nm.y, 0.0005, 1e-12);
  EXPECT_NEAR(nm.z, 0.5, 1e-12);
  EXPECT_EQ(openTiffVolume(dir.file("nm.tif"))->info().spaceUnit, SpaceUnit::kMicrometre);

  // Resolution in pixels per centimetre, no ImageJ: x and y in millimetres, z 1.
  TiffPageSpec cm = page(4, 3);
  cm.xResolution = 100;
  cm.yResolution = 50;
  cm.resolutionUnit = "cm";
  test::writeTiff(dir.file("cm.tif"), {cm}, randomPages(4, 3, 2, 2, 43));
  const auto cmSrc = openTiffVolume(dir.file("cm.tif"));
  EXPECT_NEAR(cmSrc->info().spacing.x, 0.1, 1e-6);
  EXPECT_NEAR(cmSrc->info().spacing.y, 0.2, 1e-6);
  EXPECT_EQ(cmSrc->info().spacing.z, 1.0);
  EXPECT_EQ(cmSrc->info().spaceUnit, SpaceUnit::kMillimetre);

  // A bare 72 dpi with ResolutionUnit "none" is an aspect ratio, not a size.
  TiffPageSpec bare = page(4, 3);
  bare.xResolution = bare.yResolution = 72;
  bare.resolutionUnit = "none";
  test::writeTiff(dir.file("bare.tif"), {bare}, randomPages(4, 3, 1, 2, 44));
  EXPECT_EQ(openTiffVolume(dir.file("bare.tif"))->info().spacing, glm::dvec3(1.0));

  // A spacing no renderer can use is refused, pointing at --spacing.
  s.description = "ImageJ=1.53t\nimages=2\nslices=2\nunit=micron\nspacing=0\n";
  s.xResolution = s.yResolution = 1;
  test::writeTiff(dir.file("zero.tif"), {s}, randomPages(4, 3, 2, 2, 45));
  EXPECT_TRUE(
      contains(messageOf<InputError>([&] { openTiffVolume(dir.file("zero.tif")); }), "--spacing"));
  EXPECT_NO_THROW(openTiffVolume(dir.file("zero.tif"), glm::dvec3(1.0)));
}

// ---- Refused ----

TEST(TiffSource, MismatchedPagesAreNamed) {
  test::TempDir dir;
  auto pages = randomPages(5, 4, 3, 2, 51);
  pages[2] = test::randomBytes(6 * 4 * 2, 52);
  test::writeTiff(dir.file("m.tif"), {page(5, 4), page(5, 4), page(6, 4)}, pages);
  std::string msg = messageOf<InputError>([&] { openTiffVolume(dir.file("m.tif")); });
  EXPECT_TRUE(contains(msg, "page 2")) << msg;
  EXPECT_TRUE(contains(msg, "6x4 uint16")) << msg;

  // A series file of another sample type.
  test::writeTiff(dir.file("s_0.tif"), {page(5, 4)}, {pages[0]});
  test::writeTiff(dir.file("s_1.tif"), {page(5, 4, "uint8")}, {test::randomBytes(20, 53)});
  msg = messageOf<InputError>([&] { openTiffVolume(dir.file("s_#.tif")); });
  EXPECT_TRUE(contains(msg, "s_1.tif")) << msg;
  EXPECT_TRUE(contains(msg, "uint8")) << msg;

  // A multi-page file inside a series.
  test::writeTiff(dir.file("s_1.tif"), {page(5, 4)}, {pages[0], pages[1]});
  msg = messageOf<InputError>([&] { openTiffVolume(dir.file("s_#.tif")); });
  EXPECT_TRUE(contains(msg, "2 pages")) << msg;
}

TEST(TiffSource, AMissingNumberIsNamed) {
  test::TempDir dir;
  for (int i : {5, 6, 8, 9, 12})
    test::writeTiff(numbered(dir, "cut_%03d.tif", i), {page(3, 2)}, randomPages(3, 2, 1, 2, 60));
  const std::string msg = messageOf<InputError>([&] { openTiffVolume(dir.file("cut_%03d.tif")); });
  EXPECT_TRUE(contains(msg, "3 numbers are missing (7, 10, 11)")) << msg;
}

TEST(TiffSource, TruncatedAndForeignFilesAreInputErrors) {
  test::TempDir dir;
  TiffPageSpec s = page(64, 48);
  s.compression = "none";
  test::writeTiff(dir.file("good.tif"), {s}, randomPages(64, 48, 6, 2, 71));
  const std::vector<uint8_t> good = test::readFile(dir.file("good.tif"));
  // Cut at several points: inside the pixels of a page, inside the directories.
  for (size_t keep : {good.size() / 2, good.size() - 10, size_t(200), size_t(7)}) {
    SCOPED_TRACE(keep);
    test::writeFile(dir.file("cut.tif"), good.data(), keep);
    EXPECT_THROW(
        {
          const auto src = openTiffVolume(dir.file("cut.tif"));
          readAllSamples(*src, 2);
        },
        InputError);
  }
  // Compressed pixels damaged in the middle.
  test::writeTiff(dir.file("zip.tif"), {page(64, 48)}, randomPages(64, 48, 2, 2, 72));
  std::vector<uint8_t> zip = test::readFile(dir.file("zip.tif"));
  for (size_t i = 16; i < zip.size() / 2; ++i) zip[i] ^= 0x5A;
  test::writeFile(dir.file("zip_bad.tif"), zip);
  EXPECT_THROW(
      {
        const auto src = openTiffVolume(dir.file("zip_bad.tif"));
        readAllSamples(*src, 1);
      },
      InputError);

  test::writeFile(dir.file("text.tif"), std::vector<uint8_t>{'h', 'e', 'l', 'l', 'o'});
  EXPECT_TRUE(
      contains(messageOf<InputError>([&] { openTiffVolume(dir.file("text.tif")); }), "not a TIFF"));
  test::writeFile(dir.file("empty.tif"), std::vector<uint8_t>{});
  EXPECT_TRUE(
      contains(messageOf<InputError>([&] { openTiffVolume(dir.file("empty.tif")); }), "empty"));
  ASSERT_EQ(::mkfifo(dir.file("fifo.tif").c_str(), 0600), 0);
  EXPECT_TRUE(contains(messageOf<InputError>([&] { openTiffVolume(dir.file("fifo.tif")); }),
                       "not a regular file"));
  EXPECT_THROW(openTiffVolume(dir.file("absent.tif")), IoError);
}

TEST(TiffSource, ColourAndHyperstacksAreRefusedWithWhatToDo) {
  test::TempDir dir;
  TiffPageSpec rgb = page(4, 4, "uint8");
  rgb.channels = 3;
  test::writeTiff(dir.file("rgb.tif"), {rgb}, randomPages(4, 4, 2, 3, 81));
  std::string msg = messageOf<InputError>([&] { openVolume(dir.file("rgb.tif"), nullptr); });
  EXPECT_TRUE(contains(msg, "3 channels (R, G, B)")) << msg;
  EXPECT_TRUE(contains(msg, "greyscale")) << msg;

  TiffPageSpec hyper = page(4, 4);
  hyper.description = "ImageJ=1.53t\nimages=4\nchannels=2\nslices=2\nhyperstack=true\n";
  test::writeTiff(dir.file("hyper.tif"), {hyper}, randomPages(4, 4, 4, 2, 82));
  msg = messageOf<InputError>([&] { openTiffVolume(dir.file("hyper.tif")); });
  EXPECT_TRUE(contains(msg, "2 channels")) << msg;

  TiffPageSpec frames = page(4, 4);
  frames.description = "ImageJ=1.53t\nimages=3\nframes=3\n";
  test::writeTiff(dir.file("frames.tif"), {frames}, randomPages(4, 4, 3, 2, 83));
  msg = messageOf<InputError>([&] { openTiffVolume(dir.file("frames.tif")); });
  EXPECT_TRUE(contains(msg, "3 time frames")) << msg;

  // ImageJ's layout for stacks over 4 GiB: one directory, the other images behind it.
  TiffPageSpec big = page(4, 4);
  big.description = "ImageJ=1.53t\nimages=40\nslices=40\n";
  test::writeTiff(dir.file("big.tif"), {big}, randomPages(4, 4, 1, 2, 84));
  msg = messageOf<InputError>([&] { openTiffVolume(dir.file("big.tif")); });
  EXPECT_TRUE(contains(msg, "4 GiB")) << msg;

  test::writeTiff(dir.file("int8.tif"), {page(4, 4, "int8")}, randomPages(4, 4, 1, 1, 85));
  msg = messageOf<InputError>([&] { openTiffVolume(dir.file("int8.tif")); });
  EXPECT_TRUE(contains(msg, "int8 samples")) << msg;
}

TEST(TiffSource, PagesAreCountedFromTheDirectoryChain) {
  test::TempDir dir;
  test::writeTiff(dir.file("five.tif"), {page(3, 3)}, randomPages(3, 3, 5, 2, 91));
  EXPECT_EQ(tiffPageCount(dir.file("five.tif")), 5u);
  // A loop: the first directory's "next" pointing back at itself.
  std::vector<uint8_t> f = test::readFile(dir.file("five.tif"));
  uint32_t first;
  std::memcpy(&first, f.data() + 4, 4);
  uint16_t entries;
  std::memcpy(&entries, f.data() + first, 2);
  std::memcpy(f.data() + first + 2 + 12 * size_t(entries), &first, 4);
  test::writeFile(dir.file("loop.tif"), f);
  EXPECT_TRUE(
      contains(messageOf<InputError>([&] { tiffPageCount(dir.file("loop.tif")); }), "loop"));
}

// ---- Through octbuild ----

std::string quoted(const std::string& s) { return "'" + s + "'"; }

TEST(TiffSource, StacksRoundTripThroughOctbuild) {
  test::TempDir dir;
  // A multi-page file with ImageJ spacing, and the same voxels as a series.
  const auto pages = randomPages(37, 19, 23, 2, 101);
  TiffPageSpec s = page(37, 19);
  s.description = "ImageJ=1.53t\nimages=23\nslices=23\nunit=micron\nspacing=1.25\n";
  s.xResolution = 2;
  s.yResolution = 1 / 0.75f;
  s.resolutionUnit = "none";
  test::writeTiff(dir.file("stack.tif"), {s}, pages);
  for (int i = 0; i < 23; ++i)
    test::writeTiff(numbered(dir, "slice_%03d.tif", i), {page(37, 19)}, {pages[size_t(i)]});

  for (const std::string& spec : {dir.file("stack.tif"), dir.file("slice_%03d.tif")}) {
    SCOPED_TRACE(spec);
    const std::string octv = dir.file("out.octv"), raw = dir.file("back.raw");
    test::RunResult r = test::run(quoted(test::tool("octbuild")) + " " + quoted(spec) +
                                  " --brick 16 -q --force -o " + quoted(octv));
    ASSERT_EQ(r.exitCode, 0) << r.out;
    r = test::run(quoted(test::tool("octbuild")) + " export --force " + quoted(octv) + " -o " +
                  quoted(raw));
    ASSERT_EQ(r.exitCode, 0) << r.out;
    EXPECT_EQ(test::readFile(raw), joined(pages));
    r = test::run(quoted(test::tool("octrender")) + " info " + quoted(octv));
    ASSERT_EQ(r.exitCode, 0) << r.out;
    EXPECT_TRUE(contains(r.out, "37 x 19 x 23")) << r.out;
    if (spec == dir.file("stack.tif")) {
      EXPECT_TRUE(contains(r.out, "0.5 x 0.75 x 1.25")) << r.out;
    }
  }
}

}  // namespace
}  // namespace octvol
