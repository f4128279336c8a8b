// Format 1.4's value extension: the content kind and level 0's histogram round-trip
// through the writer, files before 1.4 read as intensities without a histogram, damage
// and impossible counts are refused at open, and the bin rule and the percentiles
// behave as value_histogram.h says.
#include <gtest/gtest.h>
#include <hdf5.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "format/brick_codec.h"
#include "format/error.h"
#include "format/layout.h"
#include "format/reader.h"
#include "format/value_histogram.h"
#include "format/version.h"
#include "format/writer.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

using format::ContentKind;
using format::Histogram;
using format::ValueHistogram;
using format::VoxelType;

// A 10^3 volume of one fill brick under a homogeneous root: the smallest file the
// writer makes. Its header's value range and NaN count are the histogram's, which the
// reader checks the histogram against (it does not read the voxels).
std::string writeVolume(const test::TempDir& dir, VoxelType type,
                        const std::optional<ValueHistogram>& histogram,
                        ContentKind content = ContentKind::kIntensity) {
  format::VolumeLayout l;
  l.dims = {10, 10, 10};
  l.type = type;
  l.rootLog2 = 5;
  l.content = content;
  format::Tables t;
  t.nodes.push_back(format::Node{0, 0, format::kNoChildren, format::kNodeHomogeneous});
  if (histogram) {
    t.valueMin = histogram->valueMin;
    t.valueMax = histogram->valueMax;
    t.nanVoxels = histogram->nanVoxels + histogram->posInfVoxels + histogram->negInfVoxels;
  }
  t.histogram = histogram;
  t.provenanceJson = "{}";
  const std::string path = dir.file("v.octv");
  format::Writer w(path, l, true);
  w.finish(t);
  w.commit();
  return path;
}

// uint16 values 20 .. 35 in bins of 4 (bins 5 .. 8), 1000 voxels in all.
ValueHistogram uint16Histogram() {
  ValueHistogram h;
  h.log2Width = 2;
  h.firstBin = 5;
  h.counts = {100, 0, 600, 300};
  h.integral = true;
  h.valueMin = 20;
  h.valueMax = 35;
  return h;
}

format::ValueExtension readExtension(const std::vector<uint8_t>& file) {
  format::ValueExtension v;
  std::memcpy(&v, file.data() + format::kValueExtensionOffset, sizeof(v));
  return v;
}

// Writes `v` back with its checksum made right again: damage a checksum cannot see.
void writeExtension(std::vector<uint8_t>& file, format::ValueExtension v) {
  v.checksum = format::checksum64(&v, offsetof(format::ValueExtension, checksum));
  std::memcpy(file.data() + format::kValueExtensionOffset, &v, sizeof(v));
}

void expectRefused(const std::string& path, const std::string& words) {
  try {
    format::OctvFile::open(path);
    ADD_FAILURE() << "opened, though it should fail with '" << words << "'";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find(words), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

// ---- Through the file ----

TEST(ValueExtension, HistogramAndKindRoundTripThroughTheFile) {
  test::TempDir dir;
  const ValueHistogram want = uint16Histogram();
  const auto f =
      format::OctvFile::open(writeVolume(dir, VoxelType::kUInt16, want, ContentKind::kLabels));
  EXPECT_EQ(f->header().minor, format::kMinorValues);
  EXPECT_EQ(f->header().headerBytes, 536u);
  EXPECT_TRUE(f->labels());
  EXPECT_EQ(f->content(), ContentKind::kLabels);
  ASSERT_TRUE(f->histogram());
  const Histogram& h = *f->histogram();
  EXPECT_EQ(h.log2Width, 2);
  EXPECT_EQ(h.firstBin, 5);
  EXPECT_EQ(std::vector<uint64_t>(h.counts.begin(), h.counts.end()), want.counts);
  EXPECT_TRUE(h.integral);
  EXPECT_EQ(h.valueMin, 20.0);
  EXPECT_EQ(h.valueMax, 35.0);
  EXPECT_EQ(h.valueVoxels(), 1000u);
  // Bin 5 holds 20..23 (100 voxels), bin 7 holds 28..31 (600), bin 8 32..35 (300).
  EXPECT_EQ(*f->valuePercentile(0.0), 20.0);
  EXPECT_EQ(*f->valuePercentile(0.05), 20.0 + 0.5 * 3);
  EXPECT_EQ(*f->valuePercentile(0.1), 23.0);
  EXPECT_EQ(*f->valuePercentile(0.4), 28.0 + 0.5 * 3);
  EXPECT_EQ(*f->valuePercentile(1.0), 35.0);
}

TEST(ValueExtension, HdfAttributesNameTheKindAndTheBins) {
  test::TempDir dir;
  const std::string path =
      writeVolume(dir, VoxelType::kUInt16, uint16Histogram(), ContentKind::kLabels);
  const hid_t f = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(f, 0);
  const hid_t content = H5Aopen(f, "content", H5P_DEFAULT);
  ASSERT_GE(content, 0);
  const hid_t type = H5Aget_type(content);
  std::string text(H5Tget_size(type), '\0');
  ASSERT_GE(H5Aread(content, type, text.data()), 0);
  H5Tclose(type);
  H5Aclose(content);
  EXPECT_STREQ(text.c_str(), "labels");
  const hid_t ds = H5Dopen2(f, "/histogram", H5P_DEFAULT);
  ASSERT_GE(ds, 0);
  uint64_t counts[4] = {};
  ASSERT_GE(H5Dread(ds, H5T_NATIVE_UINT64, H5S_ALL, H5S_ALL, H5P_DEFAULT, counts), 0);
  EXPECT_EQ(counts[2], 600u);
  const std::pair<const char*, double> attributes[] = {{"first_edge", 20.0}, {"bin_width", 4.0}};
  for (const auto& [name, value] : attributes) {
    const hid_t a = H5Aopen(ds, name, H5P_DEFAULT);
    ASSERT_GE(a, 0) << name;
    double got = 0;
    ASSERT_GE(H5Aread(a, H5T_NATIVE_DOUBLE, &got), 0);
    H5Aclose(a);
    EXPECT_EQ(got, value) << name;
  }
  H5Dclose(ds);
  H5Fclose(f);
}

TEST(ValueExtension, AFileWrittenWithoutAHistogramSaysSo) {
  test::TempDir dir;
  const auto f = format::OctvFile::open(writeVolume(dir, VoxelType::kUInt8, std::nullopt));
  EXPECT_EQ(f->header().minor, format::kMinorValues);
  EXPECT_FALSE(f->labels());
  EXPECT_FALSE(f->histogram());
  EXPECT_FALSE(f->valuePercentile(0.5));
  const format::ValueExtension v = readExtension(test::readFile(f->path()));
  EXPECT_EQ(v.counted, 0);
  EXPECT_EQ(v.histogram.count, 0u);
}

// Every voxel NaN: a histogram with no bins, whose NaN counts cover the volume.
TEST(ValueExtension, AnAllNaNVolumeHasNoBinsAndNoPercentiles) {
  test::TempDir dir;
  ValueHistogram h;
  h.valueMin = h.valueMax = std::numeric_limits<double>::quiet_NaN();
  h.nanVoxels = 990;
  h.posInfVoxels = 7;
  h.negInfVoxels = 3;
  const auto f = format::OctvFile::open(writeVolume(dir, VoxelType::kFloat32, h));
  ASSERT_TRUE(f->histogram());
  EXPECT_TRUE(f->histogram()->counts.empty());
  EXPECT_EQ(f->histogram()->posInfVoxels, 7u);
  EXPECT_FALSE(f->valuePercentile(0.5));
}

// Files before 1.4 (the golden files) are intensities without a histogram.
TEST(ValueExtension, FilesBeforeVersion1_4HaveNoHistogram) {
  for (const char* name :
       {"v1_0_uint8.octv", "v1_0_float32.octv", "v1_1_uint8.octv", "v1_3_uint8.octv"}) {
    SCOPED_TRACE(name);
    const auto f = format::OctvFile::open(std::string(OCTVOL_SOURCE_DIR) + "/tests/golden/" + name);
    EXPECT_LT(f->header().minor, format::kMinorValues);
    EXPECT_EQ(f->content(), ContentKind::kIntensity);
    EXPECT_FALSE(f->labels());
    EXPECT_FALSE(f->histogram());
    EXPECT_FALSE(f->valuePercentile(0.5));
    for (int k = 0; k < f->levelCount(); ++k) EXPECT_FALSE(f->levelOf(k).histogram());
  }
}

// ---- Damage ----

TEST(ValueExtension, AFlippedByteInTheExtensionOrTheTableIsRefused) {
  test::TempDir dir;
  const std::string path = writeVolume(dir, VoxelType::kUInt16, uint16Histogram());
  const std::vector<uint8_t> good = test::readFile(path);
  std::vector<uint8_t> bytes = good;
  bytes[format::kValueExtensionOffset + 4] ^= 0x01;  // the bin width
  test::writeFile(path, bytes);
  expectRefused(path, "value extension (bytes 456..535) checksum mismatch");

  bytes = good;
  bytes[readExtension(good).histogram.offset + 17] ^= 0x01;  // bin 2's count
  test::writeFile(path, bytes);
  expectRefused(path, "table /histogram: checksum mismatch");
}

// Damage that keeps every checksum right (or a writer's bug): counts that do not add
// up, bins that do not span the header's range, unknown codes, float labels.
TEST(ValueExtension, ImpossibleContentIsRefusedWithAReason) {
  test::TempDir dir;
  const std::string path = writeVolume(dir, VoxelType::kUInt16, uint16Histogram());
  const std::vector<uint8_t> good = test::readFile(path);
  const format::ValueExtension v = readExtension(good);

  const auto withCounts = [&](std::vector<uint64_t> counts, const std::string& words) {
    std::vector<uint8_t> bytes = good;
    std::memcpy(bytes.data() + v.histogram.offset, counts.data(), v.histogram.bytes);
    format::ValueExtension w = v;
    w.histogramChecksum = format::checksum64(counts.data(), v.histogram.bytes);
    writeExtension(bytes, w);
    test::writeFile(path, bytes);
    expectRefused(path, words);
  };
  withCounts({100, 0, 600, 299}, "leave 1 of the 1000 voxels uncounted");
  withCounts({100, 0, 600, 301}, "count more voxels than the volume has");
  withCounts({0, 100, 600, 300}, "smallest or the largest value are empty");
  withCounts({~uint64_t(0), 1, 600, 300}, "count more voxels than the volume has");

  const auto withExtension = [&](auto change, const std::string& words) {
    std::vector<uint8_t> bytes = good;
    format::ValueExtension w = v;
    change(w);
    writeExtension(bytes, w);
    test::writeFile(path, bytes);
    expectRefused(path, words);
  };
  withExtension([](format::ValueExtension& w) { w.firstBin = 4; }, "do not span the value range");
  withExtension([](format::ValueExtension& w) { w.log2BinWidth = 3; }, "do not span");
  withExtension([](format::ValueExtension& w) { w.log2BinWidth = -1; }, "bin width 2^-1");
  withExtension([](format::ValueExtension& w) { w.nanVoxels = 5; }, "NaN and Inf counts");
  withExtension([](format::ValueExtension& w) { w.content = 2; }, "unknown content kind");
  withExtension([](format::ValueExtension& w) { w.counted = 2; }, "unknown content kind or flag");
  withExtension([](format::ValueExtension& w) { w.histogram.count = 5; }, "impossible size");
  withExtension([](format::ValueExtension& w) { w.histogram.offset = 1u << 30; }, "outside");
}

TEST(ValueExtension, FloatLabelsAreNeitherWrittenNorRead) {
  test::TempDir dir;
  EXPECT_THROW(writeVolume(dir, VoxelType::kFloat32, std::nullopt, ContentKind::kLabels),
               FormatError);
  EXPECT_FALSE(std::filesystem::exists(dir.file("v.octv")));
  const std::string path = writeVolume(dir, VoxelType::kFloat32, std::nullopt);
  std::vector<uint8_t> bytes = test::readFile(path);
  format::ValueExtension v = readExtension(bytes);
  v.content = uint8_t(ContentKind::kLabels);
  writeExtension(bytes, v);
  test::writeFile(path, bytes);
  expectRefused(path, "label map of float32 voxels");
}

TEST(ValueExtension, TheWriterRefusesAHistogramOfOtherValues) {
  test::TempDir dir;
  ValueHistogram h = uint16Histogram();
  h.counts[0] = 99;  // 999 voxels counted of 1000
  EXPECT_THROW(writeVolume(dir, VoxelType::kUInt16, h), FormatError);
  h = uint16Histogram();
  EXPECT_THROW(writeVolume(dir, VoxelType::kFloat32, h), FormatError);  // integer bins
  EXPECT_FALSE(std::filesystem::exists(dir.file("v.octv")));
}

// ---- The bin rule ----

TEST(BinLayout, IsTheSmallestAlignedPowerOfTwoThatFits) {
  struct Case {
    double lo, hi;
    bool integral;
    int log2Width;
    int64_t first;
    size_t count;
  };
  const Case cases[] = {
      {0, 255, true, 0, 0, 256},            // every uint8 volume: one bin per value
      {0, 2047, true, 0, 0, 2048},          // the widest integer range of one value per bin
      {0, 2048, true, 1, 0, 1025},          // one more value: bins of two
      {0, 65535, true, 5, 0, 2048},         // uint16: bins of 32
      {-1000, 1000, true, 0, -1000, 2001},  // int16 around zero
      {-32768, 32767, true, 5, -1024, 2048},
      {7, 7, true, 0, 7, 1},                  // one value
      {0, 1, false, -10, 0, 1025},            // [0, 1]: 1024 bins of 2^-10 and one for 1.0
      {-2.625, 6.25, false, -7, -336, 1137},  // 2273 bins of 2^-8 would not fit
      {1000.0, 1000.0, false, 9 - 40, int64_t(1000.0 * 0x1p31), 1},
      {0, 0, false, -149, 0, 1},
  };
  for (const Case& c : cases) {
    SCOPED_TRACE(std::to_string(c.lo) + " .. " + std::to_string(c.hi));
    const format::BinLayout l = format::binLayoutFor(c.lo, c.hi, c.integral);
    EXPECT_EQ(l.log2Width, c.log2Width);
    EXPECT_EQ(l.first, c.first);
    EXPECT_EQ(l.count, c.count);
  }
}

// The property the streaming builder relies on: a range that grows never narrows the
// bins, and every bin of the narrower layout lies inside one bin of the wider.
TEST(BinLayout, WidensMonotonicallyAndNests) {
  uint64_t state = 12345;
  const auto next = [&state] {
    state = state * 6364136223846793005ull + 1442695040888963407ull;
    return double(int64_t(state >> 11) - (int64_t(1) << 52)) / double(int64_t(1) << 40);
  };
  for (int i = 0; i < 2000; ++i) {
    const bool integral = i % 2 == 0;
    // Magnitudes from 2^-60 to 2^60 (integers: up to 2^52), the growth by another scale.
    const auto scale = [&](int most) {
      return std::ldexp(1.0, int(state % (2 * most + 1)) - most);
    };
    const double s1 = scale(integral ? 40 : 48), s2 = scale(integral ? 40 : 48);
    double a = next() * s1, b = next() * s1, c = next() * s2, d = next() * s2;
    if (integral) a = std::round(a), b = std::round(b), c = std::round(c), d = std::round(d);
    const double lo = std::min(a, b), hi = std::max(a, b);
    const double lo2 = std::min({lo, c, d}), hi2 = std::max({hi, c, d});
    const format::BinLayout inner = format::binLayoutFor(lo, hi, integral);
    const format::BinLayout outer = format::binLayoutFor(lo2, hi2, integral);
    ASSERT_LE(inner.count, format::kHistogramBins);
    ASSERT_LE(outer.count, format::kHistogramBins);
    ASSERT_GE(outer.log2Width, inner.log2Width);
    for (double v : {lo, hi, (lo + hi) / 2})
      ASSERT_EQ(
          *format::binOf(v, outer.log2Width),
          *format::binOf(std::ldexp(double(*format::binOf(v, inner.log2Width)), inner.log2Width),
                         outer.log2Width));
  }
}

// ---- Percentiles ----

// The exact percentile by NumPy's "inverted_cdf": the smallest value v such that at
// least fraction * N of the sorted values are <= v.
double invertedCdf(std::vector<double> sorted, double fraction) {
  const double rank = fraction * double(sorted.size());
  size_t i = size_t(std::ceil(rank));
  return sorted[i == 0 ? 0 : i - 1];
}

TEST(Percentile, IsExactForBinsOfOneIntegerValue) {
  // 0 .. 99 with value v held by v % 7 + 1 voxels.
  std::vector<double> values;
  ValueHistogram h;
  h.integral = true;
  h.valueMin = 0;
  h.valueMax = 99;
  for (int v = 0; v < 100; ++v) {
    h.counts.push_back(uint64_t(v % 7 + 1));
    values.insert(values.end(), size_t(v % 7 + 1), double(v));
  }
  for (double f = 0; f <= 1.0; f += 1.0 / 512)
    EXPECT_EQ(*h.view().percentile(f), invertedCdf(values, f)) << f;
  EXPECT_EQ(*h.view().percentile(-3), 0.0);
  EXPECT_EQ(*h.view().percentile(7), 99.0);
  EXPECT_FALSE(h.view().percentile(std::nan("")));
  h.counts.assign(100, 0);
  EXPECT_FALSE(h.view().percentile(0.5));
}

TEST(Percentile, LiesWithinTheBinOfTheExactValue) {
  // float values 0.37 .. 9.81, bins of 1/256: a bin's values interpolate over its edges.
  std::vector<double> values;
  for (int i = 0; i < 5000; ++i) values.push_back(0.37 + 9.44 * std::pow(double(i) / 4999, 3));
  ValueHistogram h;
  h.valueMin = values.front();
  h.valueMax = values.back();
  const format::BinLayout l = format::binLayoutFor(h.valueMin, h.valueMax, false);
  h.log2Width = l.log2Width;
  h.firstBin = l.first;
  h.counts.assign(l.count, 0);
  for (double v : values) ++h.counts[size_t(*format::binOf(v, l.log2Width) - l.first)];
  const double width = std::ldexp(1.0, l.log2Width);
  EXPECT_LT(width, (h.valueMax - h.valueMin) / 1023);
  for (double f = 0; f <= 1.0; f += 1.0 / 1000) {
    const double exact = invertedCdf(values, f), got = *h.view().percentile(f);
    const double edge = std::ldexp(double(*format::binOf(exact, l.log2Width)), l.log2Width);
    EXPECT_GE(got, edge) << f;  // from the exact value's bin's lower edge to its upper one
    EXPECT_LE(got, edge + width) << f;
    EXPECT_LE(std::abs(got - exact), width) << f;
  }
  EXPECT_EQ(*h.view().percentile(0), h.valueMin);
  EXPECT_EQ(*h.view().percentile(1), h.valueMax);
}

}  // namespace
}  // namespace octvol
