#include "lib/shade/color_table.h"

#include <gtest/gtest.h>
#include <sys/stat.h>
#include <unistd.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <functional>
#include <string>
#include <vector>

#include "format/error.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

namespace fs = std::filesystem;

void writeText(const std::string& path, const std::string& text) {
  test::writeFile(path, text.data(), text.size());
}

// The message of the exception of type E that `f` throws; fails the test if none.
template <typename E>
std::string errorOf(const std::function<void()>& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "threw another type: " << e.what();
    return "";
  }
  ADD_FAILURE() << "did not throw";
  return "";
}

// The UsageError that loading `text` from a file called `name` throws.
std::string loadError(const test::TempDir& dir, const std::string& text,
                      const std::string& name = "labels.txt") {
  const std::string path = dir.file(name);
  writeText(path, text);
  return errorOf<UsageError>([&] { ColorTable::load(path); });
}

// A 768-byte MRIcron .lut: entry i is (i, 255 - i, i / 2).
std::vector<uint8_t> rampLut() {
  std::vector<uint8_t> bytes(768);
  for (int i = 0; i < 256; ++i) {
    bytes[size_t(i)] = uint8_t(i);
    bytes[size_t(256 + i)] = uint8_t(255 - i);
    bytes[size_t(512 + i)] = uint8_t(i / 2);
  }
  return bytes;
}

void expectColor(const LabelColor* c, int r, int g, int b, int a, const std::string& name) {
  ASSERT_NE(c, nullptr);
  EXPECT_EQ(int(c->r), r);
  EXPECT_EQ(int(c->g), g);
  EXPECT_EQ(int(c->b), b);
  EXPECT_EQ(int(c->a), a);
  EXPECT_EQ(c->name, name);
}

double rgbDistance(const LabelColor& x, const LabelColor& y) {
  const double dr = double(x.r) - y.r, dg = double(x.g) - y.g, db = double(x.b) - y.b;
  return std::sqrt(dr * dr + dg * dg + db * db);
}

// --- Text formats ------------------------------------------------------------------

TEST(ColorTableTest, ReadsFreeSurferWithItsTransparency) {
  test::TempDir dir;
  const std::string path = dir.file("FreeSurferColorLUT.txt");
  writeText(path,
            "#$Id: FreeSurferColorLUT.txt,v 1.105 2015/07/29 18:29:17 zkaufman Exp $\r\n"
            "\r\n"
            "#No. Label Name:                            R   G   B   A\r\n"
            "0   Unknown                                 0   0   0   0\r\n"
            "2   Left-Cerebral-White-Matter              245 245 245 0\r\n"
            "3   Left-Cerebral-Cortex                    205 62  78  100   # trailing comment\r\n"
            "\t4 Left-Lateral-Ventricle 120 18 134\r\n"
            "1000 ctx-lh-unknown 25 5 25 0 1\r\n");
  ColorTable t = ColorTable::load(path);
  EXPECT_EQ(t.format(), ColorTableFormat::kFreeSurfer);
  ASSERT_EQ(t.size(), 5u);
  EXPECT_EQ(t.maxId(), 1000);
  // FreeSurfer's 4th value is transparency: alpha = 255 - it.
  expectColor(t.find(2), 245, 245, 245, 255, "Left-Cerebral-White-Matter");
  expectColor(t.find(3), 205, 62, 78, 155, "Left-Cerebral-Cortex");
  expectColor(t.find(4), 120, 18, 134, 255, "Left-Lateral-Ventricle");
  expectColor(t.find(1000), 25, 5, 25, 255, "ctx-lh-unknown");
  // Label 0 is the background: transparent whatever the file says.
  expectColor(t.find(0), 0, 0, 0, 0, "Unknown");
  EXPECT_EQ(t.find(1), nullptr);
  EXPECT_EQ(t.find(-1), nullptr);
  EXPECT_EQ(t.find(1001), nullptr);
}

TEST(ColorTableTest, ReadsSlicerOpacityAfterItsHeader) {
  test::TempDir dir;
  const std::string path = dir.file("Segmentation-label_ColorTable.ctbl");
  writeText(path,
            "# Color table file C:/Users/someone/Segmentation-label_ColorTable.ctbl\n"
            "# 4 values\n"
            "0 Background 0 0 0 0\n"
            "1 artery 216 101 79 255\n"
            "2 bone 241 214 145 128\n"
            "3 connective_tissue 111 184 210\n");
  ColorTable t = ColorTable::load(path);
  EXPECT_EQ(t.format(), ColorTableFormat::kSlicer);
  ASSERT_EQ(t.size(), 4u);
  expectColor(t.find(1), 216, 101, 79, 255, "artery");
  expectColor(t.find(2), 241, 214, 145, 128, "bone");
  expectColor(t.find(3), 111, 184, 210, 255, "connective_tissue");
  EXPECT_EQ(int(t.find(0)->a), 0);
}

TEST(ColorTableTest, RefusesAFreeSurferTableThatWouldShowNothing) {
  // Opacity 255 in FreeSurfer's transparency column: Slicer's convention without its header.
  test::TempDir dir;
  std::string e = loadError(dir, "0 Background 0 0 0 0\n1 artery 216 101 79 255\n");
  EXPECT_NE(e.find("labels.txt"), std::string::npos) << e;
  EXPECT_NE(e.find("transparent"), std::string::npos) << e;
  EXPECT_NE(e.find("# Color table file"), std::string::npos) << e;
}

TEST(ColorTableTest, ReadsItkSnapLabelDescriptions) {
  test::TempDir dir;
  const std::string path = dir.file("snap_labels.txt");
  writeText(path,
            "################################################\n"
            "# ITK-SnAP Label Description File\n"
            "# File format: \n"
            "# IDX   -R-  -G-  -B-  -A--  VIS MSH  LABEL\n"
            "#    -A-:   Label transparency (0.00 .. 1.00)\n"
            "################################################\n"
            "    0     0    0    0        0  0  0    \"Clear Label\"\n"
            "    1   255    0    0        1  1  1    \"Label 1\"\n"
            "    2     0  255    0     0.50  1  1    \"Half # seen\"\n"
            "    7     0    0  255        1  0  1    \"Hidden\"\n");
  ColorTable t = ColorTable::load(path);
  EXPECT_EQ(t.format(), ColorTableFormat::kItkSnap);
  ASSERT_EQ(t.size(), 4u);
  expectColor(t.find(0), 0, 0, 0, 0, "Clear Label");
  expectColor(t.find(1), 255, 0, 0, 255, "Label 1");
  expectColor(t.find(2), 0, 255, 0, 128, "Half # seen");
  expectColor(t.find(7), 0, 0, 255, 0, "Hidden");  // VIS 0: not drawn
}

TEST(ColorTableTest, ReadsFsleyesLookupTables) {
  test::TempDir dir;
  const std::string path = dir.file("harvard-oxford-cortical.lut");
  writeText(path,
            "1 0.00000 0.93333 0.00000 Frontal Pole\n"
            "2 0.62745 0.12549 0.94118 Insular Cortex\n"
            "3 1 0 0.5 Superior_Frontal_Gyrus\n");
  ColorTable t = ColorTable::load(path);
  EXPECT_EQ(t.format(), ColorTableFormat::kFsleyes);
  ASSERT_EQ(t.size(), 3u);
  expectColor(t.find(1), 0, 238, 0, 255, "Frontal Pole");
  expectColor(t.find(2), 160, 32, 240, 255, "Insular Cortex");
  expectColor(t.find(3), 255, 0, 128, 255, "Superior_Frontal_Gyrus");
}

TEST(ColorTableTest, ReadsMricronTextLut) {
  test::TempDir dir;
  const std::string path = dir.file("overlay.lut");
  std::string text = "* s=byte\tindex\tred\tgreen\tblue\r\n";
  for (int i = 0; i < 256; ++i) {
    text += "S\t" + std::to_string(i) + "\t" + std::to_string(255 - i) + "\t0\t" +
            std::to_string(i) + "\r\n";
  }
  writeText(path, text);
  ColorTable t = ColorTable::load(path);
  EXPECT_EQ(t.format(), ColorTableFormat::kMricronText);
  ASSERT_EQ(t.size(), 255u);  // entry 0 is the background, as in the binary form
  EXPECT_EQ(t.find(0), nullptr);
  expectColor(t.find(1), 254, 0, 1, 255, "");
  expectColor(t.find(255), 0, 0, 255, 255, "");
}

TEST(ColorTableTest, SkipsAByteOrderMark) {
  test::TempDir dir;
  const std::string path = dir.file("bom.txt");
  writeText(path,
            "\xEF\xBB\xBF"
            "1 one 1 2 3\n");
  ColorTable t = ColorTable::load(path);
  expectColor(t.find(1), 1, 2, 3, 255, "one");
}

// --- MRIcron .lut ----------------------------------------------------------------------

TEST(ColorTableTest, ReadsABinaryLutWithoutNames) {
  test::TempDir dir;
  const std::string path = dir.file("ramp.lut");
  test::writeFile(path, rampLut());
  ColorTable t = ColorTable::load(path);
  EXPECT_EQ(t.format(), ColorTableFormat::kMricronBinary);
  ASSERT_EQ(t.size(), 255u);  // every entry but the background
  EXPECT_EQ(t.find(0), nullptr);
  EXPECT_EQ(t.entries().front().id, 1);
  EXPECT_EQ(t.maxId(), 255);
  expectColor(t.find(1), 1, 254, 0, 255, "");
  expectColor(t.find(200), 200, 55, 100, 255, "");
  int64_t previous = 0;
  for (const LabelColor& c : t) {
    EXPECT_EQ(c.id, previous + 1);
    previous = c.id;
  }
}

TEST(ColorTableTest, TakesNamesAndPresenceFromTheTxtBesideALut) {
  test::TempDir dir;
  test::writeFile(dir.file("atlas.nii.lut"), rampLut());
  writeText(dir.file("atlas.nii.txt"),
            "0\tUnclassified\r\n"
            "1 Precentral_L 2001\r\n"
            "17 Rolandic Oper L\r\n"
            "\r\n");
  ColorTable t = ColorTable::load(dir.file("atlas.nii.lut"));
  EXPECT_EQ(t.format(), ColorTableFormat::kMricronBinary);
  ASSERT_EQ(t.size(), 3u);  // only the ids the names file lists
  expectColor(t.find(0), 0, 0, 0, 0, "Unclassified");
  expectColor(t.find(1), 1, 254, 0, 255, "Precentral_L");  // AAL's code 2001 is no part of it
  expectColor(t.find(17), 17, 238, 8, 255, "Rolandic Oper L");
  EXPECT_EQ(t.find(2), nullptr);
}

TEST(ColorTableTest, RefusesABadNamesFile) {
  test::TempDir dir;
  test::writeFile(dir.file("a.lut"), rampLut());
  auto namesError = [&](const std::string& names) {
    writeText(dir.file("a.txt"), names);
    return errorOf<UsageError>([&] { ColorTable::load(dir.file("a.lut")); });
  };
  std::string e = namesError("1 one\n300 big\n");
  EXPECT_NE(e.find("a.txt:2:"), std::string::npos) << e;
  EXPECT_NE(e.find("300"), std::string::npos) << e;
  e = namesError("1 one\n1 again\n");
  EXPECT_NE(e.find("a.txt:2:"), std::string::npos) << e;
  EXPECT_NE(e.find("first on line 1"), std::string::npos) << e;
  e = namesError("# nothing\n");
  EXPECT_NE(e.find("lists no labels"), std::string::npos) << e;
  e = namesError("7\n");
  EXPECT_NE(e.find("no name"), std::string::npos) << e;
}

TEST(ColorTableTest, DetectsTheFormatByContentNotByName) {
  test::TempDir dir;
  // A binary .lut under another name.
  test::writeFile(dir.file("ramp.bin"), rampLut());
  EXPECT_EQ(ColorTable::load(dir.file("ramp.bin")).format(), ColorTableFormat::kMricronBinary);
  // A FreeSurfer table named .lut: read as text, and no names file is applied.
  writeText(dir.file("fs.lut"), "5 five 10 20 30 0\n");
  writeText(dir.file("fs.txt"), "9 nine\n");
  ColorTable t = ColorTable::load(dir.file("fs.lut"));
  EXPECT_EQ(t.format(), ColorTableFormat::kFreeSurfer);
  expectColor(t.find(5), 10, 20, 30, 255, "five");
  // 768 printable bytes that are no text table: a binary .lut of light colours.
  std::vector<uint8_t> light(768, uint8_t('A'));
  light[0] = uint8_t('B');
  test::writeFile(dir.file("light.lut"), light);
  ColorTable l = ColorTable::load(dir.file("light.lut"));
  EXPECT_EQ(l.format(), ColorTableFormat::kMricronBinary);
  expectColor(l.find(1), 'A', 'A', 'A', 255, "");
}

// --- The real files of mricron-data ---------------------------------------------------

const char* kMricronDir = "/usr/share/mricron";

TEST(ColorTableTest, ReadsTheAalAtlasTable) {
  const std::string lut = std::string(kMricronDir) + "/templates/aal.nii.lut";
  if (!fs::exists(lut)) GTEST_SKIP() << lut << " is absent (Debian package mricron-data)";
  ColorTable t = ColorTable::load(lut);
  EXPECT_EQ(t.format(), ColorTableFormat::kMricronBinary);
  ASSERT_EQ(t.size(), 116u);  // aal.nii.txt lists labels 1..116
  EXPECT_EQ(t.entries().front().id, 1);
  EXPECT_EQ(t.maxId(), 116);
  std::vector<uint8_t> bytes = test::readFile(lut);
  ASSERT_EQ(bytes.size(), 768u);
  expectColor(t.find(1), bytes[1], bytes[257], bytes[513], 255, "Precentral_L");
  expectColor(t.find(116), bytes[116], bytes[256 + 116], bytes[512 + 116], 255, "Vermis_10");
  EXPECT_EQ(t.find(117), nullptr);
}

TEST(ColorTableTest, ReadsEveryMricronTable) {
  if (!fs::exists(kMricronDir)) GTEST_SKIP() << kMricronDir << " is absent (mricron-data)";
  int tables = 0;
  for (const char* sub : {"/lut", "/templates"}) {
    const fs::path folder = std::string(kMricronDir) + sub;
    if (!fs::is_directory(folder)) continue;
    for (const fs::directory_entry& e : fs::directory_iterator(folder)) {
      if (e.path().extension() != ".lut") continue;
      SCOPED_TRACE(e.path().string());
      ColorTable t = ColorTable::load(e.path().string());
      EXPECT_TRUE(t.format() == ColorTableFormat::kMricronBinary ||
                  t.format() == ColorTableFormat::kMricronText);
      fs::path names = e.path();
      names.replace_extension(".txt");
      if (!fs::exists(names)) {
        EXPECT_EQ(t.size(), 255u);
      }
      EXPECT_GT(t.size(), 0u);
      ++tables;
    }
  }
  EXPECT_GT(tables, 0);
  // The JHU atlas names its background: it is present, and transparent.
  const std::string jhu =
      std::string(kMricronDir) + "/templates/JHU-WhiteMatter-labels-1mm.nii.lut";
  if (fs::exists(jhu)) {
    ColorTable t = ColorTable::load(jhu);
    ASSERT_NE(t.find(0), nullptr);
    EXPECT_EQ(t.find(0)->name, "Unclassified");
    EXPECT_EQ(int(t.find(0)->a), 0);
    EXPECT_EQ(t.find(1)->name, "Middle_cerebellar_peduncle");
  }
}

TEST(ColorTableTest, SendsANamesFileToItsLut) {
  const std::string txt = std::string(kMricronDir) + "/templates/aal.nii.txt";
  if (!fs::exists(txt)) GTEST_SKIP() << txt << " is absent (mricron-data)";
  std::string e = errorOf<UsageError>([&] { ColorTable::load(txt); });
  EXPECT_NE(e.find("aal.nii.txt:1:"), std::string::npos) << e;
  EXPECT_NE(e.find(".lut beside it"), std::string::npos) << e;
}

// --- Refusals ------------------------------------------------------------------------------

TEST(ColorTableTest, RefusesUnknownFormats) {
  test::TempDir dir;
  std::string e = loadError(dir, "# a comment\nhello colour world\n");
  EXPECT_NE(e.find("labels.txt:2:"), std::string::npos) << e;
  EXPECT_NE(e.find("'hello colour world'"), std::string::npos) << e;
  EXPECT_NE(e.find("FreeSurfer"), std::string::npos) << e;
  // Binary of the wrong size.
  std::vector<uint8_t> bytes(100, 0);
  test::writeFile(dir.file("x.bin"), bytes);
  e = errorOf<UsageError>([&] { ColorTable::load(dir.file("x.bin")); });
  EXPECT_NE(e.find("x.bin"), std::string::npos) << e;
  EXPECT_NE(e.find("768"), std::string::npos) << e;
  // A continuous colour map of 3D Slicer.
  e = loadError(dir, "# Color procedural file /x.txt\n# 2 points\n0 0 0 0\n255 1 1 1\n");
  EXPECT_NE(e.find("procedural"), std::string::npos) << e;
}

TEST(ColorTableTest, RefusesRepeatedIds) {
  test::TempDir dir;
  std::string e = loadError(dir, "1 a 1 2 3\n2 b 1 2 3\n\n1 c 1 2 3\n");
  EXPECT_NE(e.find("labels.txt:4:"), std::string::npos) << e;
  EXPECT_NE(e.find("label 1 is listed again (first on line 1"), std::string::npos) << e;
  e = loadError(dir,
                "    1   255    0    0        1  1  1    \"A\"\n"
                "    1   255    0    0        1  1  1    \"B\"\n");
  EXPECT_NE(e.find("labels.txt:2:"), std::string::npos) << e;
}

TEST(ColorTableTest, RefusesValuesOutOfRange) {
  test::TempDir dir;
  std::string e = loadError(dir, "1 a 1 2 3\n2 b 1 256 3\n");
  EXPECT_NE(e.find("labels.txt:2: green 256 is outside 0..255"), std::string::npos) << e;
  e = loadError(dir, "1 a 1 -2 3\n");
  EXPECT_NE(e.find("green -2 is outside 0..255"), std::string::npos) << e;
  e = loadError(dir, "1 a 1 2.5 3\n");
  EXPECT_NE(e.find("green '2.5' is not an integer"), std::string::npos) << e;
  e = loadError(dir, "1 a 1 2 3 300\n");
  EXPECT_NE(e.find("transparency 300"), std::string::npos) << e;
  e = loadError(dir, "1 255 0 0 1.5 1 1 \"A\"\n");
  EXPECT_NE(e.find("alpha 1.5 is outside [0, 1]"), std::string::npos) << e;
  e = loadError(dir, "1 255 0 0 1 2 1 \"A\"\n");
  EXPECT_NE(e.find("visibility 2 is outside 0..1"), std::string::npos) << e;
  e = loadError(dir, "1 0.5 1.5 0 Name\n");
  EXPECT_NE(e.find("green 1.5 is above 1"), std::string::npos) << e;
  e = loadError(dir, "1 255 0 0 Name\n");
  EXPECT_NE(e.find("'INDEX NAME R G B'"), std::string::npos) << e;
  e = loadError(dir, "* header\nS 256 1 2 3\n");
  EXPECT_NE(e.find("labels.txt:2: index 256 is outside 0..255"), std::string::npos) << e;
  e = loadError(dir, "1 a 1 2 3\n2 b 1 2\n");
  EXPECT_NE(e.find("labels.txt:2: the row has 4 field(s)"), std::string::npos) << e;
  e = loadError(dir, "99999999999999999999 a 1 2 3\n");
  EXPECT_NE(e.find("is no colour-table row"), std::string::npos) << e;
  e = loadError(dir, "1 a 1 2 3\n99999999999999999999 a 1 2 3\n");
  EXPECT_NE(e.find("labels.txt:2: label id '99999999999999999999' is not an integer"),
            std::string::npos)
      << e;
}

TEST(ColorTableTest, RefusesNegativeIds) {
  test::TempDir dir;
  std::string e = loadError(dir, "1 a 1 2 3\n-4 b 1 2 3\n");
  EXPECT_NE(e.find("labels.txt:2: label id -4 is negative"), std::string::npos) << e;
  e = errorOf<UsageError>([] {
    ColorTable({{-1, 1, 2, 3, 255, "x"}}, ColorTableFormat::kGenerated);
  });
  EXPECT_NE(e.find("-1"), std::string::npos) << e;
}

TEST(ColorTableTest, RefusesEmptyTables) {
  test::TempDir dir;
  std::string e = loadError(dir, "");
  EXPECT_NE(e.find("is empty"), std::string::npos) << e;
  e = loadError(dir, "# only a comment\n\n   \n");
  EXPECT_NE(e.find("lists no labels"), std::string::npos) << e;
  e = loadError(dir, "* s=byte index red green blue\nS 0 0 0 0\n");
  EXPECT_NE(e.find("lists no labels"), std::string::npos) << e;  // only the background
  e = errorOf<UsageError>([] { ColorTable({}, ColorTableFormat::kGenerated); });
  EXPECT_NE(e.find("no entries"), std::string::npos) << e;
}

TEST(ColorTableTest, RefusesOversizedFilesUnread) {
  test::TempDir dir;
  const std::string path = dir.file("huge.txt");
  { std::ofstream(path) << "1 a 1 2 3\n"; }
  fs::resize_file(path, ColorTable::kMaxFileBytes + 1);  // sparse: no disk used
  std::string e = errorOf<UsageError>([&] { ColorTable::load(path); });
  EXPECT_NE(e.find("huge.txt"), std::string::npos) << e;
  EXPECT_NE(e.find("too large"), std::string::npos) << e;
}

TEST(ColorTableTest, RefusesFoldersFifosAndMissingFiles) {
  test::TempDir dir;
  std::string e = errorOf<IoError>([&] { ColorTable::load(dir.path().string()); });
  EXPECT_NE(e.find("is a folder"), std::string::npos) << e;
  // A FIFO with no writer: opening it to read would block.
  const std::string fifo = dir.file("pipe.lut");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0600), 0);
  e = errorOf<IoError>([&] { ColorTable::load(fifo); });
  EXPECT_NE(e.find("pipe.lut: is not a regular file"), std::string::npos) << e;
  e = errorOf<IoError>([&] { ColorTable::load(dir.file("absent.txt")); });
  EXPECT_NE(e.find("absent.txt"), std::string::npos) << e;
  // A names file that is a folder is refused too, not silently skipped.
  test::writeFile(dir.file("b.lut"), rampLut());
  fs::create_directory(dir.file("b.txt"));
  e = errorOf<IoError>([&] { ColorTable::load(dir.file("b.lut")); });
  EXPECT_NE(e.find("b.txt: is a folder"), std::string::npos) << e;
}

TEST(ColorTableTest, RefusesBrokenQuotes) {
  test::TempDir dir;
  std::string e = loadError(dir, "1 255 0 0 1 1 1 \"open\n");
  EXPECT_NE(e.find("labels.txt:1:"), std::string::npos) << e;
  EXPECT_NE(e.find("closing quote"), std::string::npos) << e;
}

// --- The table itself ----------------------------------------------------------------------

TEST(ColorTableTest, SortsEntriesAndFindsThem) {
  ColorTable t({{30, 3, 3, 3, 255, "c"}, {0, 9, 9, 9, 255, "bg"}, {10, 1, 1, 1, 200, "a"}},
               ColorTableFormat::kGenerated);
  ASSERT_EQ(t.size(), 3u);
  EXPECT_EQ(t.entries()[0].id, 0);
  EXPECT_EQ(t.entries()[1].id, 10);
  EXPECT_EQ(t.entries()[2].id, 30);
  expectColor(t.find(0), 9, 9, 9, 0, "bg");  // the background made transparent
  expectColor(t.find(10), 1, 1, 1, 200, "a");
  EXPECT_EQ(t.find(20), nullptr);
  EXPECT_EQ(ColorTable().find(0), nullptr);
  EXPECT_EQ(ColorTable().maxId(), -1);
  std::string e = errorOf<UsageError>([] {
    ColorTable({{4, 0, 0, 0, 0, "x"}, {4, 0, 0, 0, 0, "y"}}, ColorTableFormat::kGenerated);
  });
  EXPECT_NE(e.find("label 4"), std::string::npos) << e;
}

// --- The generated palette -----------------------------------------------------------------

TEST(ColorTableTest, GeneratedPaletteIsDeterministic) {
  ColorTable a = ColorTable::generated(300);
  ColorTable b = ColorTable::generated(300);
  ASSERT_EQ(a.size(), 301u);
  EXPECT_EQ(a.format(), ColorTableFormat::kGenerated);
  for (size_t i = 0; i < a.size(); ++i) {
    const LabelColor &x = a.entries()[i], &y = b.entries()[i];
    EXPECT_EQ(x.id, int64_t(i));
    EXPECT_TRUE(x.r == y.r && x.g == y.g && x.b == y.b && x.a == y.a);
    const LabelColor single = ColorTable::generatedColor(int64_t(i));
    EXPECT_TRUE(x.r == single.r && x.g == single.g && x.b == single.b && x.a == single.a);
  }
  // Fixed values, so a change of palette is a deliberate one.
  expectColor(a.find(0), 0, 0, 0, 0, "");
  expectColor(a.find(1), 82, 117, 204, 255, "");
  expectColor(a.find(2), 154, 224, 56, 255, "");
}

TEST(ColorTableTest, GeneratedPaletteSeparatesLabels) {
  ColorTable t = ColorTable::generated(2000);
  for (int64_t id = 1; id <= 2000; ++id) EXPECT_EQ(int(t.find(id)->a), 255);
  // Consecutive labels, which touch most often in an atlas, are far apart.
  double closestConsecutive = 1e9;
  for (int64_t id = 1; id < 2000; ++id) {
    closestConsecutive = std::min(closestConsecutive, rgbDistance(*t.find(id), *t.find(id + 1)));
  }
  EXPECT_GT(closestConsecutive, 120.0);
  // And no two of the first 100 labels look alike.
  double closestAny = 1e9;
  for (int64_t i = 1; i <= 100; ++i) {
    for (int64_t j = i + 1; j <= 100; ++j) {
      closestAny = std::min(closestAny, rgbDistance(*t.find(i), *t.find(j)));
    }
  }
  EXPECT_GT(closestAny, 12.0);
}

TEST(ColorTableTest, GeneratedPaletteHasBounds) {
  EXPECT_EQ(ColorTable::generated(0).size(), 1u);
  errorOf<UsageError>([] { ColorTable::generated(-1); });
  errorOf<UsageError>([] { ColorTable::generated(ColorTable::kMaxGeneratedLabel + 1); });
  errorOf<UsageError>([] { ColorTable::generatedColor(-1); });
  // Any id has a colour without a table.
  EXPECT_EQ(int(ColorTable::generatedColor(int64_t(1) << 40).a), 255);
}

}  // namespace
}  // namespace octvol
