// NRRD: headers written here, attached and detached, raw, gzip and ascii, in both byte
// orders, with byte and line skips; every type the format stores and the wide ones;
// space directions (LPS, oblique) to the RAS affine; every way a header can be wrong;
// and a round trip through octbuild.
#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <glm/geometric.hpp>
#include <string>
#include <vector>

#include "format/error.h"
#include "format/voxel_type.h"
#include "lib/volume/volume_source.h"
#include "tests/test_util.h"
#include "tests/volume/source_test_util.h"

namespace octvol {
namespace {

using test::contains;
using test::messageOf;

std::vector<uint8_t> bytesOf(const std::string& s) { return {s.begin(), s.end()}; }

std::vector<uint8_t> gzipped(const std::vector<uint8_t>& data) {
  z_stream z{};
  EXPECT_EQ(deflateInit2(&z, 6, Z_DEFLATED, 15 + 16, 8, Z_DEFAULT_STRATEGY), Z_OK);
  std::vector<uint8_t> out(deflateBound(&z, uLong(data.size())));
  z.next_in = const_cast<Bytef*>(data.data());
  z.avail_in = uInt(data.size());
  z.next_out = out.data();
  z.avail_out = uInt(out.size());
  EXPECT_EQ(deflate(&z, Z_FINISH), Z_STREAM_END);
  out.resize(z.total_out);
  deflateEnd(&z);
  return out;
}

// The header's text: the magic line, `fields` (each ending in \n), the blank line.
std::string header(const std::string& fields) { return "NRRD0004\n" + fields + "\n"; }

// Writes an attached .nrrd: header then `data`.
void writeAttached(const std::string& path, const std::string& fields,
                   const std::vector<uint8_t>& data) {
  std::vector<uint8_t> file = bytesOf(header(fields));
  file.insert(file.end(), data.begin(), data.end());
  test::writeFile(path, file);
}

// Host-order values and the same stored in the file's order.
void makeVoxels(size_t n, size_t width, bool big, uint64_t seed, std::vector<uint8_t>& host,
                std::vector<uint8_t>& stored) {
  host = test::randomBytes(n * width, seed);
  stored = host;
  if (big)
    for (size_t i = 0; i < n; ++i)
      std::reverse(stored.begin() + std::ptrdiff_t(i * width),
                   stored.begin() + std::ptrdiff_t((i + 1) * width));
}

// Every voxel, read in slabs of `slab` slices, as readSlab() delivers them.
std::vector<uint8_t> readAll(VolumeSource& src, uint32_t slab) {
  const VolumeInfo& info = src.info();
  std::vector<uint8_t> out(info.voxelCount() * info.sampleBytes());
  for (uint32_t z = 0; z < info.dims.z; z += slab)
    src.readSlab(z, std::min(slab, info.dims.z - z), out.data() + z * info.sliceBytes());
  return out;
}

struct TypeCase {
  const char* name;  // as the header spells it
  size_t width;
  VoxelType type;
  WideType wide;
};
constexpr TypeCase kTypes[] = {
    {"uchar", 1, VoxelType::kUInt8, WideType::kNone},
    {"unsigned char", 1, VoxelType::kUInt8, WideType::kNone},
    {"short", 2, VoxelType::kInt16, WideType::kNone},
    {"int16_t", 2, VoxelType::kInt16, WideType::kNone},
    {"unsigned short int", 2, VoxelType::kUInt16, WideType::kNone},
    {"uint16", 2, VoxelType::kUInt16, WideType::kNone},
    {"float", 4, VoxelType::kFloat32, WideType::kNone},
    {"int", 4, VoxelType::kUInt8, WideType::kInt32},
    {"uint32_t", 4, VoxelType::kUInt8, WideType::kUInt32},
    {"double", 8, VoxelType::kUInt8, WideType::kFloat64},
};

TEST(NrrdSource, ReadsEveryTypeInBothByteOrdersRawAndGzip) {
  test::TempDir dir;
  const glm::u32vec3 dims(5, 4, 3);
  const size_t n = 5 * 4 * 3;
  for (const TypeCase& t : kTypes) {
    for (bool big : {false, true}) {
      for (bool gz : {false, true}) {
        SCOPED_TRACE(std::string(t.name) + (big ? " big" : " little") + (gz ? " gzip" : " raw"));
        std::vector<uint8_t> host, stored;
        makeVoxels(n, t.width, big, 11, host, stored);
        const std::string path = dir.file("t.nrrd");
        writeAttached(path,
                      std::string("type: ") + t.name + "\ndimension: 3\nsizes: 5 4 3\nendian: " +
                          (big ? "big" : "little") + "\nencoding: " + (gz ? "gzip" : "raw") + "\n",
                      gz ? gzipped(stored) : stored);
        auto src = openNrrdVolume(path);
        const VolumeInfo& info = src->info();
        EXPECT_EQ(info.dims, dims);
        EXPECT_EQ(info.wide, t.wide);
        if (t.wide == WideType::kNone) {
          EXPECT_EQ(info.type, t.type);
        }
        EXPECT_EQ(info.sampleBytes(), t.width);
        EXPECT_EQ(info.format, "NRRD");
        EXPECT_FALSE(info.affine);
        EXPECT_EQ(readAll(*src, 2), host);
      }
    }
  }
}

TEST(NrrdSource, GzipReadsSlabsInAnyOrder) {
  test::TempDir dir;
  std::vector<uint8_t> host, stored;
  makeVoxels(6 * 5 * 7, 2, false, 3, host, stored);
  const std::string path = dir.file("t.nrrd");
  writeAttached(path, "type: ushort\ndimension: 3\nsizes: 6 5 7\nendian: little\nencoding: gz\n",
                gzipped(stored));
  auto src = openNrrdVolume(path);
  const uint64_t slice = src->info().sliceBytes();
  std::vector<uint8_t> got(host.size());
  for (uint32_t z : {5u, 1u, 6u, 0u, 2u, 3u, 4u}) src->readSlab(z, 1, got.data() + z * slice);
  EXPECT_EQ(got, host);
}

TEST(NrrdSource, DetachedDataRelativeToTheHeadersFolder) {
  test::TempDir dir;
  std::filesystem::create_directories(dir.path() / "hdr" / "voxels");
  std::vector<uint8_t> host, stored;
  makeVoxels(4 * 3 * 5, 2, true, 5, host, stored);
  for (bool gz : {false, true}) {
    SCOPED_TRACE(gz ? "gzip" : "raw");
    const std::string data = gz ? "voxels/v.raw.gz" : "voxels/v.raw";
    test::writeFile(dir.file("hdr/" + data), gz ? gzipped(stored) : stored);
    const std::string nhdr = dir.file("hdr/v.nhdr");
    // A detached header may end at the end of the file, with no blank line.
    test::writeFile(nhdr, bytesOf("NRRD0005\n# a comment\ntype: int16\ndimension: 3\n"
                                  "sizes: 4 3 5\nendian: big\nencoding: " +
                                  std::string(gz ? "gzip" : "raw") + "\ndata file: " + data +
                                  "\nmodality:=CT\n"));
    auto src = openNrrdVolume(nhdr);
    EXPECT_EQ(src->info().type, VoxelType::kInt16);
    EXPECT_TRUE(contains(src->info().description, "v.nhdr")) << src->info().description;
    EXPECT_EQ(readAll(*src, 3), host);
    // No output may replace the data file: it is one of the input's files.
    const std::vector<std::string> files = volumeFiles(nhdr);
    ASSERT_EQ(files.size(), 2u);
    EXPECT_EQ(files[0], nhdr);
    EXPECT_EQ(std::filesystem::path(files[1]), dir.path() / "hdr" / data);
  }
}

TEST(NrrdSource, ByteSkipLineSkipAndDataAtTheEnd) {
  test::TempDir dir;
  std::vector<uint8_t> host, stored;
  makeVoxels(3 * 3 * 3, 4, false, 8, host, stored);
  const std::string fields =
      "type: float\ndimension: 3\nsizes: 3 3 3\nendian: little\nencoding: raw\n";

  // Two text lines, then 7 bytes, then the voxels.
  std::vector<uint8_t> data = bytesOf("first line\nsecond\n1234567");
  data.insert(data.end(), stored.begin(), stored.end());
  test::writeFile(dir.file("skip.raw"), data);
  test::writeFile(dir.file("skip.nhdr"),
                  bytesOf(header(fields + "data file: skip.raw\nline skip: 2\nbyte skip: 7\n")));
  EXPECT_EQ(readAll(*openNrrdVolume(dir.file("skip.nhdr")), 2), host);

  // Attached, with 5 bytes of padding before the voxels.
  std::vector<uint8_t> padded = stored;
  padded.insert(padded.begin(), 5, 0xAB);
  writeAttached(dir.file("pad.nrrd"), fields + "byteskip: 5\n", padded);
  EXPECT_EQ(readAll(*openNrrdVolume(dir.file("pad.nrrd")), 1), host);

  // byte skip -1: the voxels are the file's last bytes, whatever comes before.
  std::vector<uint8_t> tail = test::randomBytes(1000, 2);
  tail.insert(tail.end(), stored.begin(), stored.end());
  test::writeFile(dir.file("tail.raw"), tail);
  test::writeFile(dir.file("tail.nhdr"),
                  bytesOf(header(fields + "data file: tail.raw\nbyte skip: -1\n")));
  EXPECT_EQ(readAll(*openNrrdVolume(dir.file("tail.nhdr")), 3), host);

  // Gzip: the byte skip counts uncompressed bytes.
  test::writeFile(dir.file("skip.raw.gz"), gzipped(padded));
  test::writeFile(dir.file("gz.nhdr"),
                  bytesOf(header("type: float\ndimension: 3\nsizes: 3 3 3\nendian: little\n"
                                 "encoding: gzip\ndata file: skip.raw.gz\nbyte skip: 5\n")));
  EXPECT_EQ(readAll(*openNrrdVolume(dir.file("gz.nhdr")), 3), host);
}

TEST(NrrdSource, AsciiValuesAreParsedAndChecked) {
  test::TempDir dir;
  const std::string path = dir.file("a.nrrd");
  writeAttached(path, "type: short\ndimension: 3\nsizes: 2 2 2\nencoding: ascii\n",
                bytesOf("1 -2 3\n4,5 -32768\r\n32767 0\n"));
  auto src = openNrrdVolume(path);
  std::vector<int16_t> got(8);
  src->readSlab(1, 1, got.data() + 4);
  src->readSlab(0, 1, got.data());  // back to the top
  EXPECT_EQ(got, (std::vector<int16_t>{1, -2, 3, 4, 5, -32768, 32767, 0}));

  writeAttached(path, "type: double\ndimension: 3\nsizes: 3 1 1\nencoding: text\n",
                bytesOf("0.5 -1e300 nan\n"));
  std::vector<double> d(3);
  openNrrdVolume(path)->readSlab(0, 1, d.data());
  EXPECT_EQ(d[0], 0.5);
  EXPECT_EQ(d[1], -1e300);
  EXPECT_TRUE(std::isnan(d[2]));

  writeAttached(path, "type: uchar\ndimension: 3\nsizes: 2 1 1\nencoding: ascii\n",
                bytesOf("1 256\n"));
  std::vector<uint8_t> b(2);
  std::string msg = messageOf<InputError>([&] { openNrrdVolume(path)->readSlab(0, 1, b.data()); });
  EXPECT_TRUE(contains(msg, "\"256\" is out of the range")) << msg;

  writeAttached(path, "type: uchar\ndimension: 3\nsizes: 2 2 1\nencoding: ascii\n",
                bytesOf("1 2 3\n"));
  b.resize(4);  // the slice is 2 x 2: the first three values land before the error
  msg = messageOf<InputError>([&] { openNrrdVolume(path)->readSlab(0, 1, b.data()); });
  EXPECT_TRUE(contains(msg, "truncated")) << msg;
}

TEST(NrrdSource, LpsSpaceDirectionsGiveTheRasAffine) {
  test::TempDir dir;
  const std::string path = dir.file("lps.nrrd");
  // An oblique x axis (rotated in the x-y plane), y and z along LPS's axes.
  const double c = std::cos(0.3), s = std::sin(0.3);
  char dirs[256];
  std::snprintf(dirs, sizeof dirs, "space directions: (%.17g,%.17g,0) (0, 0.5,0) (0,0,2.5)\n",
                0.75 * c, 0.75 * s);
  writeAttached(path,
                std::string("type: uchar\ndimension: 3\nsizes: 2 3 4\nencoding: raw\n"
                            "space: left-posterior-superior\n") +
                    dirs +
                    "space origin: (10, -20.5, 30)\nspace units: \"mm\" \"mm\" \"mm\"\n"
                    "kinds: domain domain domain\n",
                test::randomBytes(24, 1));
  auto src = openNrrdVolume(path);
  const VolumeInfo& info = src->info();
  ASSERT_TRUE(info.affine);
  EXPECT_EQ(info.affineSource, "NRRD space directions");
  EXPECT_EQ(info.spaceUnit, SpaceUnit::kMillimetre);
  EXPECT_NEAR(info.spacing.x, 0.75, 1e-12);
  EXPECT_NEAR(info.spacing.y, 0.5, 1e-12);
  EXPECT_NEAR(info.spacing.z, 2.5, 1e-12);
  // RAS = LPS with world x and y negated; columns are the index axes.
  const glm::dmat4 expected(glm::dvec4(-0.75 * c, -0.75 * s, 0, 0), glm::dvec4(0, -0.5, 0, 0),
                            glm::dvec4(0, 0, 2.5, 0), glm::dvec4(-10, 20.5, 30, 1));
  for (int col = 0; col < 4; ++col)
    for (int row = 0; row < 4; ++row)
      EXPECT_NEAR((*info.affine)[col][row], expected[col][row], 1e-12) << col << "," << row;
  // Voxel (1, 2, 3) lies at origin + 1 * dx + 2 * dy + 3 * dz, in RAS.
  const glm::dvec4 world = *info.affine * glm::dvec4(1, 2, 3, 1);
  EXPECT_NEAR(world.x, -(10 + 0.75 * c), 1e-12);
  EXPECT_NEAR(world.y, -(-20.5 + 0.75 * s + 1.0), 1e-12);
  EXPECT_NEAR(world.z, 30 + 7.5, 1e-12);

  // --spacing replaces the lengths and keeps the orientation.
  auto scaled = openNrrdVolume(path, glm::dvec3(1.5, 1, 5));
  EXPECT_EQ(scaled->info().spacing, glm::dvec3(1.5, 1, 5));
  EXPECT_NEAR((*scaled->info().affine)[0][0], -1.5 * c, 1e-12);
  EXPECT_NEAR((*scaled->info().affine)[2][2], 5, 1e-12);
  EXPECT_NEAR((*scaled->info().affine)[3][1], 20.5, 1e-12);
}

TEST(NrrdSource, OtherSpacesAndSpacings) {
  test::TempDir dir;
  const std::string path = dir.file("s.nrrd");
  const std::string base = "type: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: raw\n";
  const std::vector<uint8_t> voxels = test::randomBytes(8, 4);
  const std::string dirs = "space directions: (1,0,0) (0,2,0) (0,0,3)\nspace origin: (1,2,3)\n";

  writeAttached(path, base + "space: RAS\n" + dirs, voxels);
  auto src = openNrrdVolume(path);
  ASSERT_TRUE(src->info().affine);
  EXPECT_EQ((*src->info().affine)[1][1], 2);
  EXPECT_EQ((*src->info().affine)[3], glm::dvec4(1, 2, 3, 1));

  writeAttached(path, base + "space: left-anterior-superior\n" + dirs, voxels);
  src = openNrrdVolume(path);
  EXPECT_EQ((*src->info().affine)[0][0], -1);
  EXPECT_EQ((*src->info().affine)[1][1], 2);
  EXPECT_EQ((*src->info().affine)[3], glm::dvec4(-1, 2, 3, 1));

  // A world without anatomical meaning: the spacing, but no RAS affine.
  writeAttached(path, base + "space: scanner-xyz\n" + dirs, voxels);
  src = openNrrdVolume(path);
  EXPECT_FALSE(src->info().affine);
  EXPECT_EQ(src->info().spacing, glm::dvec3(1, 2, 3));

  // No directions: spacings says the spacing.
  writeAttached(path, base + "spacings: 0.5 0.25 4\nunits: \"mm\" \"mm\" \"mm\"\n", voxels);
  src = openNrrdVolume(path);
  EXPECT_FALSE(src->info().affine);
  EXPECT_EQ(src->info().spacing, glm::dvec3(0.5, 0.25, 4));
  EXPECT_EQ(readAll(*src, 2), voxels);

  // 4D with a first axis of one sample (a scalar written with a component axis).
  writeAttached(path,
                "type: uchar\ndimension: 4\nsizes: 1 2 2 2\nencoding: raw\nkinds: scalar domain "
                "domain domain\nspace: LPS\nspace directions: none (1,0,0) (0,1,0) (0,0,1)\n",
                voxels);
  src = openNrrdVolume(path);
  EXPECT_EQ(src->info().dims, glm::u32vec3(2, 2, 2));
  EXPECT_EQ((*src->info().affine)[0][0], -1);
  EXPECT_EQ(readAll(*src, 1), voxels);

  // 4D with a single time point last; micrometres.
  writeAttached(path,
                "type: uchar\ndimension: 4\nsizes: 2 2 2 1\nencoding: raw\nspace: RAST\n"
                "space directions: (1,0,0,0) (0,1,0,0) (0,0,1,0) none\n"
                "space units: \"um\" \"um\" \"um\" \"s\"\n",
                voxels);
  src = openNrrdVolume(path);
  EXPECT_EQ(src->info().dims, glm::u32vec3(2, 2, 2));
  EXPECT_EQ(src->info().spaceUnit, SpaceUnit::kMicrometre);
  EXPECT_EQ(*src->info().affine, glm::dmat4(1.0));
  EXPECT_EQ(readAll(*src, 2), voxels);
}

TEST(NrrdSource, MalformedHeadersAreRefusedWithAMessage) {
  test::TempDir dir;
  const std::string path = dir.file("bad.nrrd");
  const std::vector<uint8_t> voxels = test::randomBytes(8, 9);  // 2x2x2 uchar
  const std::string fields = "dimension: 3\nsizes: 2 2 2\nencoding: raw\n";
  struct Case {
    std::string fields;
    std::string expect;  // part of the message
  };
  const Case cases[] = {
      {"type: uchar\ndimension: 3\nencoding: raw\n", "no \"sizes\" field"},
      {"dimension: 3\nsizes: 2 2 2\nencoding: raw\n", "no \"type\" field"},
      {"type: uchar\ndimension: 3\nsizes: 2 2 2\n", "no \"encoding\" field"},
      {"type: quaternion\n" + fields, "unknown NRRD type"},
      {"type: int8\n" + fields, "int8 voxels are not supported"},
      {"type: signed char\n" + fields, "int8 voxels are not supported"},
      {"type: long long\nendian: little\n" + fields, "64-bit integer"},
      {"type: ushort\n" + fields, "no \"endian\" field"},
      {"type: ushort\nendian: middle\n" + fields, "expected little or big"},
      {"type: uchar\ndimension: 3\nsizes: 2 2\nencoding: raw\n", "has 2 entries"},
      {"type: uchar\ndimension: 3\nsizes: 2 0 2\nencoding: raw\n", "at least one sample"},
      {"type: uchar\ndimension: 3\nsizes: 2 x 2\nencoding: raw\n", "not a whole number"},
      {"type: uchar\ndimension: 2\nsizes: 2 2\nencoding: raw\n", "3D scalar volumes"},
      {"type: uchar\ndimension: 4\nsizes: 3 2 2 2\nencoding: raw\n", "scalar volumes only"},
      {"type: uchar\ndimension: 3\nsizes: 3 2 2\nencoding: raw\nkinds: RGB-color domain domain\n",
       "kind RGB-color"},
      {"type: uchar\n" + fields + "encoding: gzip\n", "given twice"},
      {"type: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: bzip2\n", "bzip2"},
      {"type: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: hex\n", "not read"},
      {"type: uchar\ndimension: 3\nsizes: 1048576 1048576 1\nencoding: raw\n", "truncated"},
      {"type: uchar\ndimension: 3\nsizes: 4294967296 1 1\nencoding: raw\n", "2^31"},
      {"type: uchar\n" + fields + "spacings: 1 -1 1\n", "positive finite"},
      {"type: uchar\n" + fields + "spacings: 1 nan 1\n", "positive finite"},
      {"type: uchar\n" + fields + "spacings: 1 1\n", "has 2 entries"},
      {"type: uchar\n" + fields + "space: LPS\nspace directions: (1,0,0) (2,0,0) (0,0,1)\n",
       "zero or parallel"},
      {"type: uchar\n" + fields + "space: LPS\nspace directions: (1,0,0) (0,1,0) (0,0,nan)\n",
       "not finite"},
      {"type: uchar\n" + fields + "space: LPS\nspace directions: (1,0) (0,1,0) (0,0,1)\n",
       "2 components"},
      {"type: uchar\n" + fields + "space: LPS\nspace directions: (1,0,0) none (0,0,1)\n",
       "no direction"},
      {"type: uchar\n" + fields + "space directions: (1,0,0) (0,1,0) (0,0,1)\n",
       "needs a \"space\""},
      {"type: uchar\n" + fields + "space: upside-down\n", "unknown space"},
      {"type: uchar\n" + fields + "space: LPS\nspace units: \"mm\" \"m\" \"mm\"\n",
       "different units"},
      {"type: uchar\n" + fields + "spaceship: yes\n", "unknown NRRD field"},
      {"type: uchar\n" + fields + "data file: LIST\n", "several files"},
      {"type: uchar\n" + fields + "data file: slice%03d.raw 1 10 1\n", "several files"},
      {"type: uchar\n" + fields + "byte skip: -2\n", "byte skip"},
      {"type: uchar\ndimension: 3\nsizes: 2 2 2\nencoding: gzip\nbyte skip: -1\n", "raw encoding"},
      {"type: uchar\n" + fields + "line skip: 1000\n", "ends after"},
      {"type: uchar\ndimension: 3\nsizes: 2 2 2 encoding: raw\n", "has 5 entries"},
      {"type: uchar\nthis is not a field\n", "neither a field"},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(c.fields);
    writeAttached(path, c.fields, voxels);
    const std::string msg = messageOf<InputError>([&] { openNrrdVolume(path); });
    EXPECT_TRUE(contains(msg, c.expect)) << msg;
    EXPECT_TRUE(contains(msg, "bad.nrrd")) << msg;
  }
}

TEST(NrrdSource, BadFilesAreRefusedWithAMessage) {
  test::TempDir dir;
  const std::string fields = "type: ushort\ndimension: 3\nsizes: 4 4 4\nendian: little\n";

  // Not NRRD, and an unknown version.
  test::writeFile(dir.file("no.nrrd"), bytesOf("P6\n4 4\n255\n"));
  std::string msg = messageOf<InputError>([&] { openNrrdVolume(dir.file("no.nrrd")); });
  EXPECT_TRUE(contains(msg, "is not an NRRD file")) << msg;
  test::writeFile(dir.file("v9.nrrd"), bytesOf("NRRD0009\ntype: uchar\n\n"));
  msg = messageOf<InputError>([&] { openNrrdVolume(dir.file("v9.nrrd")); });
  EXPECT_TRUE(contains(msg, "NRRD0009")) << msg;
  test::writeFile(dir.file("empty.nrrd"), std::vector<uint8_t>{});
  msg = messageOf<InputError>([&] { openNrrdVolume(dir.file("empty.nrrd")); });
  EXPECT_TRUE(contains(msg, "empty")) << msg;

  // Raw voxels short of the sizes: refused at open with both byte counts.
  writeAttached(dir.file("short.nrrd"), fields + "encoding: raw\n", test::randomBytes(100, 1));
  msg = messageOf<InputError>([&] { openNrrdVolume(dir.file("short.nrrd")); });
  EXPECT_TRUE(contains(msg, "expected 128 bytes, found 100")) << msg;
  // A slice or more too many: other sizes than the header says.
  writeAttached(dir.file("long.nrrd"), fields + "encoding: raw\n", test::randomBytes(160, 1));
  msg = messageOf<InputError>([&] { openNrrdVolume(dir.file("long.nrrd")); });
  EXPECT_TRUE(contains(msg, "do not match the data")) << msg;

  // Gzip: a whole stream with too few voxels, and a stream cut off, reported when met.
  writeAttached(dir.file("few.nrrd"), fields + "encoding: gzip\n",
                gzipped(test::randomBytes(100, 1)));
  auto src = openNrrdVolume(dir.file("few.nrrd"));
  msg = messageOf<InputError>([&] { readAll(*src, 2); });
  EXPECT_TRUE(contains(msg, "truncated")) << msg;
  std::vector<uint8_t> big = gzipped(test::randomBytes(64 * 64 * 64 * 2, 3));
  big.resize(big.size() / 2);
  writeAttached(dir.file("cut.nrrd"),
                "type: ushort\ndimension: 3\nsizes: 64 64 64\nendian: little\nencoding: gzip\n",
                big);
  src = openNrrdVolume(dir.file("cut.nrrd"));
  msg = messageOf<InputError>([&] { readAll(*src, 8); });
  EXPECT_TRUE(contains(msg, "cut off")) << msg;
  // Data that are not gzip at all.
  writeAttached(dir.file("notgz.nrrd"), fields + "encoding: gzip\n", test::randomBytes(300, 5));
  msg = messageOf<InputError>([&] { readAll(*openNrrdVolume(dir.file("notgz.nrrd")), 4); });
  EXPECT_TRUE(contains(msg, "gzip")) << msg;
  // Sizes no gzip stream of this length can hold: refused before reading.
  writeAttached(dir.file("huge.nrrd"),
                "type: float\ndimension: 3\nsizes: 1048576 1048576 1\nendian: little\n"
                "encoding: gzip\n",
                gzipped(test::randomBytes(100, 1)));
  msg = messageOf<InputError>([&] { openNrrdVolume(dir.file("huge.nrrd")); });
  EXPECT_TRUE(contains(msg, "inflate to at most")) << msg;

  // The data file: missing, a folder, or the header ends with no data and no file.
  test::writeFile(dir.file("missing.nhdr"),
                  bytesOf(header(fields + "encoding: raw\ndata file: nowhere.raw\n")));
  msg = messageOf<InputError>([&] { openNrrdVolume(dir.file("missing.nhdr")); });
  EXPECT_TRUE(contains(msg, "nowhere.raw does not exist")) << msg;
  std::filesystem::create_directory(dir.path() / "folder.raw");
  test::writeFile(dir.file("folder.nhdr"),
                  bytesOf(header(fields + "encoding: raw\ndata file: folder.raw\n")));
  msg = messageOf<InputError>([&] { openNrrdVolume(dir.file("folder.nhdr")); });
  EXPECT_TRUE(contains(msg, "not a regular file")) << msg;
  test::writeFile(dir.file("nodata.nrrd"), bytesOf("NRRD0004\n" + fields + "encoding: raw\n"));
  msg = messageOf<InputError>([&] { openNrrdVolume(dir.file("nodata.nrrd")); });
  EXPECT_TRUE(contains(msg, "no voxels follow")) << msg;

  // The header itself: a folder, missing.
  std::filesystem::create_directory(dir.path() / "dir.nrrd");
  messageOf<InputError>([&] { openNrrdVolume(dir.file("dir.nrrd")); });
  messageOf<IoError>([&] { openNrrdVolume(dir.file("absent.nrrd")); });
}

TEST(NrrdSource, OpenVolumePicksNrrdByNameAndContent) {
  test::TempDir dir;
  const std::vector<uint8_t> voxels = test::randomBytes(3 * 2 * 4, 6);
  const std::string fields =
      "type: uchar\ndimension: 3\nsizes: 3 2 4\nencoding: raw\nspacings: 0.25 0.25 0.25\n";
  for (const char* name : {"a.nrrd", "b.NRRD", "c.vol"}) {
    SCOPED_TRACE(name);
    const std::string path = dir.file(name);
    writeAttached(path, fields, voxels);
    auto src = openVolume(path, nullptr);
    EXPECT_EQ(src->info().format, "NRRD");
    EXPECT_EQ(src->info().spacing, glm::dvec3(0.25));
    EXPECT_EQ(readAll(*src, 3), voxels);
    VolumeOverrides override;
    override.spacing = glm::dvec3(2, 3, 4);
    EXPECT_EQ(openVolume(path, override)->info().spacing, glm::dvec3(2, 3, 4));
    EXPECT_EQ(volumeFiles(path), std::vector<std::string>{path});
  }
  VolumeOverrides dims;
  dims.dims = glm::u32vec3(3, 2, 4);
  const std::string msg = messageOf<UsageError>([&] { openVolume(dir.file("a.nrrd"), dims); });
  EXPECT_TRUE(contains(msg, "--dims applies to raw input only")) << msg;
}

// ---- Through octbuild ----

std::string quoted(const std::string& s) { return "'" + s + "'"; }

TEST(NrrdSource, OctbuildConvertsADetachedGzipNrrdLosslessly) {
  test::TempDir dir;
  const glm::u32vec3 dims(37, 19, 23);
  std::vector<uint8_t> host, stored;
  makeVoxels(size_t(dims.x) * dims.y * dims.z, 2, true, 21, host, stored);
  test::writeFile(dir.file("ct.raw.gz"), gzipped(stored));
  test::writeFile(dir.file("ct.nhdr"),
                  bytesOf(header("type: short\ndimension: 3\nsizes: 37 19 23\nendian: big\n"
                                 "encoding: gzip\ndata file: ct.raw.gz\nspace: LPS\n"
                                 "space directions: (0.5,0,0) (0,0.75,0) (0,0,1.25)\n"
                                 "space origin: (0,0,0)\n")));
  const std::string octbuild = quoted(test::tool("octbuild"));
  test::RunResult r = test::run(octbuild + " " + quoted(dir.file("ct.nhdr")) + " -q -o " +
                                quoted(dir.file("ct.octv")));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  r = test::run(quoted(test::tool("octrender")) + " info " + quoted(dir.file("ct.octv")));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_TRUE(contains(r.out, "37 x 19 x 23")) << r.out;
  EXPECT_TRUE(contains(r.out, "0.5 x 0.75 x 1.25")) << r.out;
  r = test::run(octbuild + " export " + quoted(dir.file("ct.octv")) + " -o " +
                quoted(dir.file("ct.out")));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_EQ(test::readFile(dir.file("ct.out")), host);

  // The data file is an input: an output naming it is refused, and it is untouched.
  const std::vector<uint8_t> before = test::readFile(dir.file("ct.raw.gz"));
  r = test::run(octbuild + " " + quoted(dir.file("ct.nhdr")) + " -q -f -o " +
                quoted(dir.file("ct.raw.gz")));
  EXPECT_NE(r.exitCode, 0) << r.out;
  EXPECT_EQ(test::readFile(dir.file("ct.raw.gz")), before);
}

}  // namespace
}  // namespace octvol
