// DICOM series: slices written here with GDCM under shuffled names (so order must
// come from positions), an oblique int16 CT with RescaleIntercept -1024; voxels,
// spacing, scaling and affine; every way a folder can fail to be one regular stack;
// damaged files; compressed slices; and a round trip through octbuild.
#include <gdcmAttribute.h>
#include <gdcmImageChangeTransferSyntax.h>
#include <gdcmImageReader.h>
#include <gdcmImageWriter.h>
#include <gdcmReader.h>
#include <gdcmTrace.h>
#include <gdcmWriter.h>
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <glm/geometric.hpp>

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

const char* kSeriesA = "1.2.826.0.1.3680043.9.7777.1";
const char* kSeriesB = "1.2.826.0.1.3680043.9.7777.2";

// An oblique stack: rows along (cos 30, sin 30, 0), columns tilted about x.
glm::dvec3 rowDir() { return glm::normalize(glm::dvec3(std::cos(0.5236), std::sin(0.5236), 0)); }
glm::dvec3 columnDir() {
  const glm::dvec3 c(-std::sin(0.5236) * std::cos(0.3), std::cos(0.5236) * std::cos(0.3),
                     std::sin(0.3));
  return glm::normalize(c - glm::dot(c, rowDir()) * rowDir());
}
glm::dvec3 normalDir() { return glm::normalize(glm::cross(rowDir(), columnDir())); }

struct Slice {
  std::string uid = kSeriesA;
  std::string description = "axial";
  uint16_t columns = 6, rows = 4;
  glm::dvec3 position{0};
  glm::dvec3 row = rowDir(), column = columnDir();
  double rowSpacing = 0.7, columnSpacing = 0.5;  // PixelSpacing's two values
  int instance = 1;
  double slope = 1, intercept = -1024;
  gdcm::PixelFormat format = gdcm::PixelFormat::INT16;
  std::vector<uint8_t> pixels;  // rows * columns values, little-endian
  gdcm::TransferSyntax::TSType syntax = gdcm::TransferSyntax::ExplicitVRLittleEndian;
};

// Writes `s` as a CT slice with GDCM's ImageWriter.
void writeSlice(const std::string& path, const Slice& s) {
  gdcm::Trace::SetWarning(false);  // GDCM's notes on the defaults it fills in
  gdcm::ImageWriter w;
  gdcm::Image& image = w.GetImage();
  image.SetNumberOfDimensions(2);
  image.SetDimension(0, s.columns);
  image.SetDimension(1, s.rows);
  image.SetPixelFormat(s.format);
  image.SetPhotometricInterpretation(gdcm::PhotometricInterpretation::MONOCHROME2);
  const double cosines[6] = {s.row.x, s.row.y, s.row.z, s.column.x, s.column.y, s.column.z};
  image.SetDirectionCosines(cosines);
  image.SetSpacing(0, s.columnSpacing);
  image.SetSpacing(1, s.rowSpacing);
  image.SetSlope(s.slope);
  image.SetIntercept(s.intercept);
  image.SetTransferSyntax(gdcm::TransferSyntax::ExplicitVRLittleEndian);
  gdcm::DataElement pixels(gdcm::Tag(0x7FE0, 0x0010));
  pixels.SetByteValue(reinterpret_cast<const char*>(s.pixels.data()), uint32_t(s.pixels.size()));
  image.SetDataElement(pixels);
  gdcm::DataSet& ds = w.GetFile().GetDataSet();
  gdcm::Attribute<0x0008, 0x0016> sop;
  sop.SetValue("1.2.840.10008.5.1.4.1.1.2");  // CT Image Storage
  ds.Replace(sop.GetAsDataElement());
  gdcm::Attribute<0x0008, 0x0060> modality;
  modality.SetValue("CT");
  ds.Replace(modality.GetAsDataElement());
  gdcm::Attribute<0x0008, 0x103E> description;
  description.SetValue(s.description);
  ds.Replace(description.GetAsDataElement());
  gdcm::Attribute<0x0020, 0x000E> uid;
  uid.SetValue(s.uid);
  ds.Replace(uid.GetAsDataElement());
  gdcm::Attribute<0x0020, 0x0013> instance;
  instance.SetValue(s.instance);
  ds.Replace(instance.GetAsDataElement());
  gdcm::ImageChangeTransferSyntax change;
  if (s.syntax != gdcm::TransferSyntax::ExplicitVRLittleEndian) {
    change.SetTransferSyntax(s.syntax);
    change.SetInput(image);
    ASSERT_TRUE(change.Change());
    w.SetImage(change.GetOutput());
  }
  w.SetFileName(path.c_str());
  ASSERT_TRUE(w.Write()) << path;

  // GDCM writes a 2D image's origin without its z; the position goes in afterwards.
  gdcm::Reader r;
  r.SetFileName(path.c_str());
  ASSERT_TRUE(r.Read());
  gdcm::Attribute<0x0020, 0x0032> ipp = {{s.position.x, s.position.y, s.position.z}};
  r.GetFile().GetDataSet().Replace(ipp.GetAsDataElement());
  gdcm::Writer again;
  again.SetFile(r.GetFile());
  again.SetFileName(path.c_str());
  ASSERT_TRUE(again.Write());
}

// The voxel (i, j, k) of the test volumes: every one different, some negative.
int16_t ctValue(uint32_t i, uint32_t j, uint32_t k) { return int16_t(k * 100 + j * 10 + i) - 300; }

std::vector<uint8_t> ctPixels(const Slice& s, uint32_t k) {
  std::vector<uint8_t> out(size_t(s.columns) * s.rows * 2);
  for (uint32_t j = 0; j < s.rows; ++j)
    for (uint32_t i = 0; i < s.columns; ++i) {
      const int16_t v = ctValue(i, j, k);
      std::memcpy(out.data() + 2 * (size_t(j) * s.columns + i), &v, 2);
    }
  return out;
}

constexpr double kStep = 1.25;
const glm::dvec3 kOrigin(-20.5, 31.25, 12.0);

// Slice k of a stack of `count`: position along the normal, a name that does not
// sort in z order, an instance number.
Slice ctSlice(uint32_t k, const Slice& like = {}) {
  Slice s = like;
  s.position = kOrigin + double(k) * kStep * normalDir();
  s.instance = int(k) + 1;
  s.pixels = ctPixels(s, k);
  return s;
}
std::string shuffledName(uint32_t k) { return "im" + std::to_string((k * 7 + 3) % 11) + ".dcm"; }

void writeStack(const test::TempDir& dir, uint32_t count, const Slice& like = {},
                const std::string& prefix = "") {
  for (uint32_t k = 0; k < count; ++k)
    writeSlice(dir.file(prefix + shuffledName(k)), ctSlice(k, like));
}

std::vector<uint8_t> expectedCt(const Slice& s, uint32_t count) {
  std::vector<uint8_t> out;
  for (uint32_t k = 0; k < count; ++k) {
    const std::vector<uint8_t> p = ctPixels(s, k);
    out.insert(out.end(), p.begin(), p.end());
  }
  return out;
}

glm::dvec3 ras(const glm::dvec3& lps) { return {-lps.x, -lps.y, lps.z}; }

TEST(DicomSource, ObliqueCtInPositionOrder) {
  test::TempDir dir;
  writeStack(dir, 5);
  // Files that are not slices are passed over: text, a folder.
  test::writeFile(dir.file("notes.txt"), std::vector<uint8_t>(300, 'x'));
  std::filesystem::create_directory(dir.path() / "sub");

  const auto src = openVolume(dir.path().string(), VolumeOverrides{});
  const VolumeInfo& info = src->info();
  EXPECT_EQ(info.format, "DICOM");
  EXPECT_EQ(info.dims, glm::u32vec3(6, 4, 5));
  EXPECT_EQ(info.type, VoxelType::kInt16);
  EXPECT_EQ(info.wide, WideType::kNone);
  // PixelSpacing is 0.7 (between rows: y) \ 0.5 (between columns: x).
  EXPECT_NEAR(info.spacing.x, 0.5, 1e-9);
  EXPECT_NEAR(info.spacing.y, 0.7, 1e-9);
  EXPECT_NEAR(info.spacing.z, kStep, 1e-6);
  EXPECT_EQ(info.sclSlope, 1.0);
  EXPECT_EQ(info.sclInter, -1024.0);
  EXPECT_EQ(info.affineSource, "DICOM");
  EXPECT_EQ(info.spaceUnit, SpaceUnit::kMillimetre);
  EXPECT_TRUE(contains(info.description, kSeriesA)) << info.description;

  // The affine puts every voxel centre where its slice's position and orientation say,
  // in RAS.
  ASSERT_TRUE(info.affine);
  for (uint32_t k = 0; k < 5; ++k)
    for (uint32_t j = 0; j < 4; j += 3)
      for (uint32_t i = 0; i < 6; i += 5) {
        const glm::dvec3 lps = kOrigin + double(k) * kStep * normalDir() +
                               double(i) * 0.5 * rowDir() + double(j) * 0.7 * columnDir();
        const glm::dvec4 got = *info.affine * glm::dvec4(i, j, k, 1);
        EXPECT_LT(glm::length(glm::dvec3(got) - ras(lps)), 1e-4) << i << " " << j << " " << k;
      }

  // Slabs of 2 and single slices give the slices in position order.
  EXPECT_EQ(readAll(*src, 2), expectedCt(Slice{}, 5));
  EXPECT_EQ(readAll(*src, 1), expectedCt(Slice{}, 5));
}

TEST(DicomSource, UnsignedTypesStoredBitsAndWideValues) {
  {
    // uint16 with 12 bits stored: the bits above them (overlays) are dropped.
    test::TempDir dir;
    for (uint32_t k = 0; k < 3; ++k) {
      Slice s;
      s.format = gdcm::PixelFormat(1, 16, 12, 11, 0);
      s.intercept = 0;
      s.position = kOrigin + double(k) * normalDir();
      s.instance = int(k);
      s.pixels.resize(size_t(s.columns) * s.rows * 2);
      for (size_t v = 0; v < size_t(s.columns) * s.rows; ++v) {
        const uint16_t x = uint16_t(0xF000 | (v * 37 + k * 5));
        std::memcpy(s.pixels.data() + 2 * v, &x, 2);
      }
      writeSlice(dir.file(shuffledName(k)), s);
    }
    const auto src = openDicomVolume(dir.path().string());
    EXPECT_EQ(src->info().type, VoxelType::kUInt16);
    EXPECT_NEAR(src->info().spacing.z, 1.0, 1e-6);
    const std::vector<uint8_t> all = readAll(*src, 3);
    for (uint32_t k = 0; k < 3; ++k)
      for (size_t v = 0; v < 24; ++v) {
        uint16_t x;
        std::memcpy(&x, all.data() + 2 * (k * 24 + v), 2);
        EXPECT_EQ(x, uint16_t((v * 37 + k * 5) & 0x0FFF));
      }
  }
  {
    // int32: delivered as they are, through `wide`.
    test::TempDir dir;
    for (uint32_t k = 0; k < 2; ++k) {
      Slice s;
      s.format = gdcm::PixelFormat::INT32;
      s.intercept = 0;
      s.position = kOrigin + double(k) * 2.0 * normalDir();
      s.pixels.resize(size_t(s.columns) * s.rows * 4);
      for (size_t v = 0; v < 24; ++v) {
        const int32_t x = int32_t(v) * 100000 - 1000000 + int32_t(k);
        std::memcpy(s.pixels.data() + 4 * v, &x, 4);
      }
      writeSlice(dir.file(shuffledName(k)), s);
    }
    const auto src = openDicomVolume(dir.path().string());
    EXPECT_EQ(src->info().wide, WideType::kInt32);
    EXPECT_EQ(src->info().sliceBytes(), 24u * 4);
    std::vector<uint8_t> all(2 * 24 * 4);
    src->readSlab(0, 2, all.data());
    for (uint32_t k = 0; k < 2; ++k)
      for (size_t v = 0; v < 24; ++v) {
        int32_t x;
        std::memcpy(&x, all.data() + 4 * (k * 24 + v), 4);
        EXPECT_EQ(x, int32_t(v) * 100000 - 1000000 + int32_t(k));
      }
  }
}

TEST(DicomSource, RleCompressedSlicesDecodeThroughGdcm) {
  test::TempDir dir;
  Slice like;
  like.syntax = gdcm::TransferSyntax::RLELossless;
  writeStack(dir, 4, like);
  const auto src = openDicomVolume(dir.path().string());
  EXPECT_EQ(src->info().dims, glm::u32vec3(6, 4, 4));
  EXPECT_EQ(readAll(*src, 3), expectedCt(Slice{}, 4));
}

TEST(DicomSource, JpegSlicesDecodeThroughGdcmAndDamageIsAnError) {
  for (gdcm::TransferSyntax::TSType syntax :
       {gdcm::TransferSyntax::JPEGLSLossless, gdcm::TransferSyntax::JPEGLosslessProcess14_1}) {
    SCOPED_TRACE(gdcm::TransferSyntax::GetTSString(syntax));
    test::TempDir dir;
    Slice like;
    like.syntax = syntax;
    writeStack(dir, 3, like);
    EXPECT_EQ(readAll(*openDicomVolume(dir.path().string()), 2), expectedCt(Slice{}, 3));

    // Compressed bytes overwritten (the walk finds the file whole): GDCM's decoder
    // may abort on them, which must end as an error naming the file.
    const std::string victim = dir.file(shuffledName(2));
    std::vector<uint8_t> bytes = test::readFile(victim);
    for (size_t i = bytes.size() - 40; i < bytes.size() - 12; ++i) bytes[i] = uint8_t(i * 73);
    test::writeFile(victim, bytes);
    const auto src = openDicomVolume(dir.path().string());
    std::vector<uint8_t> slab(src->info().sliceBytes() * 3);
    const std::string msg = messageOf<InputError>([&] { src->readSlab(0, 3, slab.data()); });
    EXPECT_TRUE(contains(msg, victim)) << msg;
    EXPECT_TRUE(contains(msg, "could not decode")) << msg;
  }
}

TEST(DicomSource, SeveralSeriesAreListedAndSeriesPicksOne) {
  test::TempDir dir;
  writeStack(dir, 3, Slice{}, "a_");
  Slice b;
  b.uid = kSeriesB;
  b.description = "scout";
  b.intercept = 0;
  writeStack(dir, 2, b, "b_");
  const std::string msg =
      messageOf<InputError>([&] { openVolume(dir.path().string(), VolumeOverrides{}); });
  EXPECT_TRUE(contains(msg, "2 DICOM series")) << msg;
  EXPECT_TRUE(contains(msg, std::string(kSeriesA) + "  CT \"axial\", 3 slices")) << msg;
  EXPECT_TRUE(contains(msg, std::string(kSeriesB) + "  CT \"scout\", 2 slices")) << msg;
  EXPECT_TRUE(contains(msg, "--series")) << msg;

  VolumeOverrides given;
  given.series = kSeriesB;
  const auto src = openVolume(dir.path().string(), given);
  EXPECT_EQ(src->info().dims.z, 2u);
  EXPECT_EQ(src->info().sclInter, 0.0);
  EXPECT_EQ(readAll(*src, 2), expectedCt(b, 2));

  given.series = "1.2.3.999";
  const std::string none = messageOf<UsageError>([&] { openVolume(dir.path().string(), given); });
  EXPECT_TRUE(contains(none, "no series of that SeriesInstanceUID")) << none;
  EXPECT_TRUE(contains(none, kSeriesA)) << none;
}

TEST(DicomSource, SeriesIsRefusedForOtherInputs) {
  test::TempDir dir;
  test::writeFile(dir.file("v.raw"), std::vector<uint8_t>(8, 0));
  VolumeOverrides given;
  given.series = kSeriesA;
  given.dims = glm::u32vec3(2, 2, 2);
  const std::string msg = messageOf<UsageError>([&] { openVolume(dir.file("v.raw"), given); });
  EXPECT_TRUE(contains(msg, "--series applies to a folder of DICOM series only")) << msg;
}

TEST(DicomSource, MissingSliceIsNamed) {
  test::TempDir dir;
  for (uint32_t k : {0u, 1u, 2u, 4u, 5u}) writeSlice(dir.file(shuffledName(k)), ctSlice(k));
  const std::string msg = messageOf<InputError>([&] { openDicomVolume(dir.path().string()); });
  EXPECT_TRUE(contains(msg, "missing 1 slice between")) << msg;
  EXPECT_TRUE(contains(msg, shuffledName(2) + " (instance 3")) << msg;
  EXPECT_TRUE(contains(msg, shuffledName(4) + " (instance 5")) << msg;
}

TEST(DicomSource, UnevenDuplicateTiltedMixedAndMismatchedStacksAreRefused) {
  auto refusal = [](const std::vector<Slice>& slices) {
    test::TempDir dir;
    for (size_t k = 0; k < slices.size(); ++k)
      writeSlice(dir.file(shuffledName(uint32_t(k))), slices[k]);
    return messageOf<InputError>([&] { openDicomVolume(dir.path().string()); });
  };
  std::vector<Slice> stack;
  for (uint32_t k = 0; k < 4; ++k) stack.push_back(ctSlice(k));

  std::vector<Slice> tilted = stack;
  for (uint32_t k = 0; k < 4; ++k) tilted[k].position += double(k) * 0.4 * columnDir();
  EXPECT_TRUE(contains(refusal(tilted), "gantry tilt"));

  std::vector<Slice> duplicate = stack;
  duplicate[2].position = duplicate[1].position;
  EXPECT_TRUE(contains(refusal(duplicate), "at the same position"));

  std::vector<Slice> uneven = stack;
  uneven[3].position += 0.5 * normalDir();
  EXPECT_TRUE(contains(refusal(uneven), "unevenly spaced"));

  std::vector<Slice> sizes = stack;
  sizes[1].columns = 5;
  sizes[1].pixels.resize(5 * 4 * 2);
  const std::string size = refusal(sizes);
  EXPECT_TRUE(contains(size, "differ in size")) << size;
  EXPECT_TRUE(contains(size, "5x4 pixels")) << size;

  std::vector<Slice> orientations = stack;
  orientations[2].row = columnDir();
  orientations[2].column = rowDir();
  EXPECT_TRUE(contains(refusal(orientations), "mixes slice orientations"));

  std::vector<Slice> types = stack;
  types[0].format = gdcm::PixelFormat::UINT16;
  EXPECT_TRUE(contains(refusal(types), "differ in pixel type"));

  std::vector<Slice> scaling = stack;
  scaling[3].slope = 2;
  EXPECT_TRUE(contains(refusal(scaling), "differ in scaling"));
}

TEST(DicomSource, DamagedFilesEmptyFoldersAndSingleFilesAreRefused) {
  {
    // A folder with nothing in it, and one with no DICOM file.
    test::TempDir dir;
    std::string msg = messageOf<InputError>([&] { openDicomVolume(dir.path().string()); });
    EXPECT_TRUE(contains(msg, "holds no DICOM images")) << msg;
    test::writeFile(dir.file("readme"), std::vector<uint8_t>(10, 'a'));
    msg = messageOf<InputError>([&] { openVolume(dir.path().string(), VolumeOverrides{}); });
    EXPECT_TRUE(contains(msg, "1 are not DICOM")) << msg;
  }
  test::TempDir dir;
  writeStack(dir, 3);
  const std::string victim = dir.file(shuffledName(1));
  const std::vector<uint8_t> whole = test::readFile(victim);
  // Cut inside the pixel data, inside an element header, and inside the meta header.
  for (size_t cut : {size_t(10), size_t(52), whole.size() - 200}) {
    SCOPED_TRACE(cut);
    test::writeFile(victim, std::vector<uint8_t>(whole.begin(), whole.end() - ptrdiff_t(cut)));
    const std::string msg = messageOf<InputError>([&] { openDicomVolume(dir.path().string()); });
    EXPECT_TRUE(contains(msg, victim)) << msg;
    EXPECT_TRUE(contains(msg, "truncated")) << msg;
  }
  // A file truncated after the scan is caught when its slice is read.
  test::writeFile(victim, whole);
  const auto src = openDicomVolume(dir.path().string());
  test::writeFile(victim, std::vector<uint8_t>(whole.begin(), whole.end() - 10));
  std::vector<uint8_t> slab(src->info().sliceBytes() * 3);
  const std::string late = messageOf<InputError>([&] { src->readSlab(0, 3, slab.data()); });
  EXPECT_TRUE(contains(late, victim)) << late;

  // One slice given as the input: the folder is what to give.
  test::writeFile(victim, whole);
  const std::string single = messageOf<InputError>([&] { openVolume(victim, VolumeOverrides{}); });
  EXPECT_TRUE(contains(single, "give the folder")) << single;
  // Every file of the folder is an input that no output may replace.
  const std::vector<std::string> files = volumeFiles(dir.path().string());
  EXPECT_EQ(files.size(), 3u);
  EXPECT_NE(std::find(files.begin(), files.end(), victim), files.end());
}

TEST(DicomSource, OctbuildRoundTripEqualsWhatGdcmReads) {
  test::TempDir dir;
  const std::filesystem::path series = dir.path() / "series";
  std::filesystem::create_directory(series);
  for (uint32_t k = 0; k < 7; ++k) {
    Slice like;
    like.columns = 9;
    like.rows = 5;
    writeSlice((series / shuffledName(k)).string(), ctSlice(k, like));
  }
  // What GDCM itself reads from each file, stacked by position along the normal.
  std::vector<std::pair<double, std::vector<char>>> slices;
  for (const auto& e : std::filesystem::directory_iterator(series)) {
    gdcm::ImageReader r;
    r.SetFileName(e.path().c_str());
    ASSERT_TRUE(r.Read());
    const gdcm::Image& image = r.GetImage();
    std::vector<char> buffer(image.GetBufferLength());
    ASSERT_TRUE(image.GetBuffer(buffer.data()));
    const double* origin = image.GetOrigin();
    slices.emplace_back(glm::dot(glm::dvec3(origin[0], origin[1], origin[2]), normalDir()),
                        std::move(buffer));
  }
  std::sort(slices.begin(), slices.end());
  std::vector<uint8_t> expected;
  for (const auto& s : slices) expected.insert(expected.end(), s.second.begin(), s.second.end());

  const std::string octbuild = test::tool("octbuild");
  test::RunResult r =
      test::run("'" + octbuild + "' '" + series.string() + "' -q -o '" + dir.file("ct.octv") + "'");
  ASSERT_EQ(r.exitCode, 0) << r.out;
  r = test::run("'" + octbuild + "' export '" + dir.file("ct.octv") + "' -q -o '" +
                dir.file("back.raw") + "'");
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_EQ(test::readFile(dir.file("back.raw")), expected);

  // --series through the tool; refused for other inputs.
  r = test::run("'" + octbuild + "' '" + series.string() + "' --series 1.2.3 -q -o '" +
                dir.file("x.octv") + "'");
  EXPECT_NE(r.exitCode, 0);
  EXPECT_TRUE(contains(r.out, "no series of that SeriesInstanceUID")) << r.out;
  r = test::run("'" + octbuild + "' '" + dir.file("back.raw") +
                "' --dims 9,5,7 --type int16 --series 1.2.3 -q -o '" + dir.file("y.octv") + "'");
  EXPECT_NE(r.exitCode, 0);
  EXPECT_TRUE(contains(r.out, "--series applies")) << r.out;
}

}  // namespace
}  // namespace octvol
