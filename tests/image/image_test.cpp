// Image files: round trips per format, alpha handling checked against the bytes in
// the file (a tiny PNG codec over zlib, independent of OpenImageIO), and failures
// (a file cut short mid-write among them) that must leave neither a target nor a
// temporary behind.
#include "lib/image/image.h"

#include <gtest/gtest.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <string>
#include <vector>

#include "format/error.h"
#include "tests/scenes.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

namespace fs = std::filesystem;

// --- A minimal PNG codec: 8-bit RGBA, no interlace, just enough for the tests ---

struct RawPng {
  uint32_t width = 0, height = 0;
  int colourType = -1;        // 6 = RGBA, 2 = RGB
  std::vector<uint8_t> data;  // unfiltered rows, top row first
};

uint32_t readBigEndian(const uint8_t* p) {
  return uint32_t(p[0]) << 24 | uint32_t(p[1]) << 16 | uint32_t(p[2]) << 8 | uint32_t(p[3]);
}

void appendBigEndian(std::vector<uint8_t>& out, uint32_t v) {
  for (int shift = 24; shift >= 0; shift -= 8) out.push_back(uint8_t(v >> shift));
}

const uint8_t kPngSignature[8] = {137, 80, 78, 71, 13, 10, 26, 10};

int paeth(int a, int b, int c) {
  const int p = a + b - c, pa = std::abs(p - a), pb = std::abs(p - b), pc = std::abs(p - c);
  if (pa <= pb && pa <= pc) return a;
  return pb <= pc ? b : c;
}

// Decodes an 8-bit RGB(A) PNG as written by libpng; fails the test on anything else.
RawPng decodePng(const std::vector<uint8_t>& file) {
  RawPng png;
  EXPECT_GE(file.size(), 8u);
  EXPECT_TRUE(std::equal(kPngSignature, kPngSignature + 8, file.begin()));
  std::vector<uint8_t> compressed;
  for (size_t pos = 8; pos + 12 <= file.size();) {
    const uint32_t length = readBigEndian(&file[pos]);
    const std::string type(file.begin() + long(pos) + 4, file.begin() + long(pos) + 8);
    const uint8_t* body = &file[pos + 8];
    if (type == "IHDR") {
      png.width = readBigEndian(body);
      png.height = readBigEndian(body + 4);
      EXPECT_EQ(body[8], 8) << "bit depth";
      png.colourType = body[9];
      EXPECT_EQ(body[12], 0) << "interlace";
    } else if (type == "IDAT") {
      compressed.insert(compressed.end(), body, body + length);
    }
    pos += 12 + length;
  }
  const size_t bpp = png.colourType == 6 ? 4 : 3;
  const size_t stride = png.width * bpp;
  std::vector<uint8_t> filtered(png.height * (stride + 1));
  uLongf size = uLongf(filtered.size());
  EXPECT_EQ(uncompress(filtered.data(), &size, compressed.data(), uLong(compressed.size())), Z_OK);
  png.data.assign(png.height * stride, 0);
  for (size_t y = 0; y < png.height; ++y) {
    const uint8_t filter = filtered[y * (stride + 1)];
    const uint8_t* in = &filtered[y * (stride + 1) + 1];
    uint8_t* row = &png.data[y * stride];
    const uint8_t* up = y > 0 ? &png.data[(y - 1) * stride] : nullptr;
    for (size_t i = 0; i < stride; ++i) {
      const int a = i >= bpp ? row[i - bpp] : 0, b = up ? up[i] : 0;
      const int c = (up && i >= bpp) ? up[i - bpp] : 0;
      int predicted = 0;
      switch (filter) {
        case 0:
          predicted = 0;
          break;
        case 1:
          predicted = a;
          break;
        case 2:
          predicted = b;
          break;
        case 3:
          predicted = (a + b) / 2;
          break;
        case 4:
          predicted = paeth(a, b, c);
          break;
        default:
          ADD_FAILURE() << "unknown PNG filter " << int(filter);
      }
      row[i] = uint8_t(in[i] + predicted);
    }
  }
  return png;
}

void appendChunk(std::vector<uint8_t>& out, const char* type, const std::vector<uint8_t>& body) {
  appendBigEndian(out, uint32_t(body.size()));
  std::vector<uint8_t> typed(type, type + 4);
  typed.insert(typed.end(), body.begin(), body.end());
  out.insert(out.end(), typed.begin(), typed.end());
  appendBigEndian(out, uint32_t(crc32(0, typed.data(), uInt(typed.size()))));
}

// Encodes 8-bit straight RGBA rows (top first) as a PNG, as any other tool would.
std::vector<uint8_t> encodePng(uint32_t width, uint32_t height, const std::vector<uint8_t>& rgba) {
  std::vector<uint8_t> out(kPngSignature, kPngSignature + 8);
  std::vector<uint8_t> header;
  appendBigEndian(header, width);
  appendBigEndian(header, height);
  header.insert(header.end(), {8, 6, 0, 0, 0});
  appendChunk(out, "IHDR", header);
  // Each row is filter type 0 (none) followed by its pixels.
  const size_t stride = size_t(width) * 4;
  std::vector<uint8_t> rows(height * (stride + 1), 0);
  for (size_t y = 0; y < height; ++y)
    std::copy_n(&rgba[y * stride], stride, &rows[y * (stride + 1) + 1]);
  uLongf size = compressBound(uLong(rows.size()));
  std::vector<uint8_t> compressed(size);
  EXPECT_EQ(compress(compressed.data(), &size, rows.data(), uLong(rows.size())), Z_OK);
  compressed.resize(size);
  appendChunk(out, "IDAT", compressed);
  appendChunk(out, "IEND", {});
  return out;
}

// --- Test images ---

void setPixel(Image& image, uint32_t x, uint32_t y, float r, float g, float b, float a) {
  float* p = image.pixel(x, y);
  p[0] = r, p[1] = g, p[2] = b, p[3] = a;
}

// Valid premultiplied pixels (colour <= alpha) with varied alpha, including
// transparent, half-transparent and opaque ones; no two rows alike.
Image testImage(uint32_t width = 7, uint32_t height = 5) {
  Image image(width, height);
  for (uint32_t y = 0; y < height; ++y)
    for (uint32_t x = 0; x < width; ++x) {
      const float a = float((x + 2 * y) % 5) / 4.0f;
      setPixel(image, x, y, a * float(x) / float(width), a * float(y) / float(height), a * 0.3f, a);
    }
  setPixel(image, 0, 0, 0.25f, 0.1f, 0.0f, 0.5f);  // the half-transparent pixel
  return image;
}

std::vector<std::string> folderEntries(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  return names;
}

void expectNear(const Image& expected, const Image& actual, float tolerance) {
  ASSERT_EQ(expected.width(), actual.width());
  ASSERT_EQ(expected.height(), actual.height());
  for (uint32_t y = 0; y < expected.height(); ++y)
    for (uint32_t x = 0; x < expected.width(); ++x)
      for (int c = 0; c < 4; ++c)
        ASSERT_NEAR(expected.pixel(x, y)[c], actual.pixel(x, y)[c], tolerance)
            << "pixel (" << x << ", " << y << ") channel " << c;
}

constexpr float kOneStep = 1.0f / 255.0f + 1e-6f;

// --- Round trips ---

TEST(Image, ConstructsTransparentBlack) {
  Image image(3, 2);
  EXPECT_EQ(image.width(), 3u);
  EXPECT_EQ(image.height(), 2u);
  ASSERT_EQ(image.data().size(), 24u);
  for (float v : image.data()) EXPECT_EQ(v, 0.0f);
}

TEST(Image, PngRoundTripWithinOneStep) {
  test::TempDir dir;
  const Image image = testImage();
  writeImage(image, dir.file("a.png"));
  const Image back = readImage(dir.file("a.png"));
  expectNear(image, back, kOneStep);
  // Premultiplied on the way back: the half-transparent pixel keeps 0.25, not 0.5.
  EXPECT_NEAR(back.pixel(0, 0)[0], 0.25f, kOneStep);
  EXPECT_NEAR(back.pixel(0, 0)[3], 0.5f, kOneStep);
}

TEST(Image, TiffRoundTripWithinOneStep) {
  test::TempDir dir;
  const Image image = testImage();
  for (const char* name : {"a.tif", "b.tiff"}) {
    writeImage(image, dir.file(name));
    const Image back = readImage(dir.file(name));
    expectNear(image, back, kOneStep);
    EXPECT_NEAR(back.pixel(0, 0)[0], 0.25f, kOneStep) << name;
    EXPECT_NEAR(back.pixel(0, 0)[3], 0.5f, kOneStep) << name;
  }
}

TEST(Image, ExrRoundTripIsExact) {
  test::TempDir dir;
  Image image = testImage();
  setPixel(image, 1, 0, 0.123456789f, 1e-7f, 3.5f, 0.333333f);  // not 8-bit representable, HDR
  writeImage(image, dir.file("a.exr"));
  const Image back = readImage(dir.file("a.exr"));
  ASSERT_EQ(back.width(), image.width());
  ASSERT_EQ(back.height(), image.height());
  EXPECT_EQ(back.data(), image.data());
}

TEST(Image, ExtensionIsCaseInsensitive) {
  test::TempDir dir;
  const Image image = testImage();
  for (const char* name : {"a.PNG", "b.Tif", "c.TIFF", "d.EXR"}) {
    writeImage(image, dir.file(name));
    expectNear(image, readImage(dir.file(name)), kOneStep);
  }
  // The .PNG really is a PNG, whatever the temporary was called.
  EXPECT_EQ(decodePng(test::readFile(dir.file("a.PNG"))).width, image.width());
}

// --- What the file holds ---

TEST(Image, PngStoresStraightAlphaTopRowFirst) {
  test::TempDir dir;
  Image image(2, 2);
  setPixel(image, 0, 0, 0.25f, 0.1f, 0.0f, 0.5f);  // straight (0.5, 0.2, 0)
  setPixel(image, 1, 0, 1.0f, 1.0f, 1.0f, 1.0f);
  setPixel(image, 0, 1, 0.3f, 0.3f, 0.3f, 0.0f);  // alpha 0: colour goes to 0
  setPixel(image, 1, 1, 2.0f, -1.0f, NAN, 1.0f);  // clamped; NaN to 0
  writeImage(image, dir.file("a.png"));
  const RawPng png = decodePng(test::readFile(dir.file("a.png")));
  ASSERT_EQ(png.width, 2u);
  ASSERT_EQ(png.height, 2u);
  ASSERT_EQ(png.colourType, 6);
  const std::vector<uint8_t> expected = {128, 51, 0, 128, 255, 255, 255, 255,
                                         0,   0,  0, 0,   255, 0,   0,   255};
  EXPECT_EQ(png.data, expected);
}

TEST(Image, ReadsStraightAlphaPngAsPremultiplied) {
  test::TempDir dir;
  // Top row: half-transparent red, opaque green; bottom row: transparent, opaque grey.
  const std::vector<uint8_t> rgba = {255, 0,   0,   128, 0,  255, 0,  255,
                                     200, 200, 200, 0,   51, 51,  51, 255};
  test::writeFile(dir.file("in.png"), encodePng(2, 2, rgba));
  const Image image = readImage(dir.file("in.png"));
  ASSERT_EQ(image.width(), 2u);
  ASSERT_EQ(image.height(), 2u);
  const float half = 128.0f / 255.0f;
  EXPECT_NEAR(image.pixel(0, 0)[0], half, 1e-6f);
  EXPECT_NEAR(image.pixel(0, 0)[1], 0.0f, 1e-6f);
  EXPECT_NEAR(image.pixel(0, 0)[3], half, 1e-6f);
  EXPECT_NEAR(image.pixel(1, 0)[1], 1.0f, 1e-6f);
  EXPECT_NEAR(image.pixel(0, 1)[0], 0.0f, 1e-6f);
  EXPECT_NEAR(image.pixel(0, 1)[3], 0.0f, 1e-6f);
  EXPECT_NEAR(image.pixel(1, 1)[2], 0.2f, 1e-6f);
  EXPECT_NEAR(image.pixel(1, 1)[3], 1.0f, 1e-6f);
}

TEST(Image, FlattenCompositesOverBackgroundAndDropsAlpha) {
  test::TempDir dir;
  Image image(1, 1);
  setPixel(image, 0, 0, 0.25f, 0.0f, 0.0f, 0.5f);
  WriteOptions options;
  options.flatten = true;
  options.background = Background::opaque(0.0f, 0.0f, 1.0f);
  writeImage(image, dir.file("a.png"), options);
  const RawPng png = decodePng(test::readFile(dir.file("a.png")));
  ASSERT_EQ(png.colourType, 2);
  EXPECT_EQ(png.data, (std::vector<uint8_t>{64, 0, 128}));
  // A file without alpha reads back opaque.
  const Image back = readImage(dir.file("a.png"));
  EXPECT_NEAR(back.pixel(0, 0)[2], 128.0f / 255.0f, 1e-6f);
  EXPECT_EQ(back.pixel(0, 0)[3], 1.0f);
}

// --- Backgrounds ---

// Two pixels of each kind a render holds: half-covered red, uncovered, opaque green.
Image coveredAndNot() {
  Image image(3, 1);
  setPixel(image, 0, 0, 0.4f, 0.0f, 0.0f, 0.5f);  // straight (0.8, 0, 0) at alpha 0.5
  setPixel(image, 1, 0, 0.0f, 0.0f, 0.0f, 0.0f);
  setPixel(image, 2, 0, 0.0f, 1.0f, 0.0f, 1.0f);
  return image;
}

TEST(ImageBackground, CompositeOverGivesColourPlusWhatShowsThroughAndAlphaOne) {
  Image image = coveredAndNot();
  compositeOver(image, Background::opaque(0.2f, 0.6f, 1.0f));
  const float* half = image.pixel(0, 0);
  EXPECT_EQ(half[0], 0.4f + 0.5f * 0.2f);
  EXPECT_EQ(half[1], 0.5f * 0.6f);
  EXPECT_EQ(half[2], 0.5f * 1.0f);
  EXPECT_EQ(half[3], 1.0f);
  EXPECT_EQ(std::vector<float>(image.pixel(1, 0), image.pixel(1, 0) + 4),
            (std::vector<float>{0.2f, 0.6f, 1.0f, 1.0f}));
  EXPECT_EQ(std::vector<float>(image.pixel(2, 0), image.pixel(2, 0) + 4),
            (std::vector<float>{0.0f, 1.0f, 0.0f, 1.0f}))
      << "an opaque pixel keeps its colour exactly";
  const Image before = coveredAndNot();
  Image same = before;
  compositeOver(same, Background::none());
  EXPECT_EQ(same.data(), before.data());
  EXPECT_EQ(compositedOver(before, Background::opaque(0.2f, 0.6f, 1.0f)).data(), image.data());
}

// The file's own bytes: over black and white, opaque RGBA (alpha 255) holding the
// composited colour; transparent, the straight alpha written before backgrounds.
TEST(ImageBackground, PngPixelsOverBlackWhiteAndTransparent) {
  test::TempDir dir;
  const struct {
    const char* name;
    Background background;
    std::vector<uint8_t> bytes;
  } cases[] = {
      {"black.png", Background::opaque(0, 0, 0), {102, 0, 0, 255, 0, 0, 0, 255, 0, 255, 0, 255}},
      {"white.png",
       Background::opaque(1, 1, 1),
       {230, 128, 128, 255, 255, 255, 255, 255, 0, 255, 0, 255}},
      {"clear.png", Background::none(), {204, 0, 0, 128, 0, 0, 0, 0, 0, 255, 0, 255}},
  };
  for (const auto& c : cases) {
    SCOPED_TRACE(c.name);
    writeImage(coveredAndNot(), dir.file(c.name), {.background = c.background});
    const RawPng png = decodePng(test::readFile(dir.file(c.name)));
    ASSERT_EQ(png.colourType, 6) << "four channels whatever the background";
    EXPECT_EQ(png.data, c.bytes);
    const Image back = readImage(dir.file(c.name));
    expectNear(compositedOver(coveredAndNot(), c.background), back, kOneStep);
  }
}

// EXR holds the composited floats themselves, alpha 1.
TEST(ImageBackground, ExrHoldsTheCompositedFloats) {
  test::TempDir dir;
  const Background grey = Background::opaque(0.5f, 0.5f, 0.5f);
  writeImage(coveredAndNot(), dir.file("a.exr"), {.background = grey});
  EXPECT_EQ(readImage(dir.file("a.exr")).data(), compositedOver(coveredAndNot(), grey).data());
  writeImage(coveredAndNot(), dir.file("b.exr"), {.background = Background::none()});
  EXPECT_EQ(readImage(dir.file("b.exr")).data(), coveredAndNot().data());
}

// --- Failures ---

TEST(Image, UnknownExtensionThrowsUsageError) {
  test::TempDir dir;
  for (const char* name : {"a.jpg", "a", "a.png.bak"}) {
    try {
      writeImage(testImage(), dir.file(name));
      ADD_FAILURE() << "no error for " << name;
    } catch (const UsageError& e) {
      const std::string what = e.what();
      EXPECT_NE(what.find(dir.file(name)), std::string::npos) << what;
      EXPECT_NE(what.find(".png"), std::string::npos) << what;
      EXPECT_NE(what.find(".exr"), std::string::npos) << what;
    }
  }
  EXPECT_TRUE(folderEntries(dir.path()).empty());
}

TEST(Image, EmptyImageThrowsUsageError) {
  test::TempDir dir;
  EXPECT_THROW(writeImage(Image(), dir.file("a.png")), UsageError);
  EXPECT_THROW(writeImage(Image(0, 4), dir.file("a.exr")), UsageError);
  EXPECT_TRUE(folderEntries(dir.path()).empty());
}

TEST(Image, MissingFolderThrowsIoErrorAndLeavesNothing) {
  test::TempDir dir;
  const std::string path = dir.file("missing/a.png");
  try {
    writeImage(testImage(), path);
    ADD_FAILURE() << "no error";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
  EXPECT_TRUE(folderEntries(dir.path()).empty());
}

TEST(Image, FolderThatIsAFileThrowsIoError) {
  test::TempDir dir;
  test::writeFile(dir.file("plain"), std::vector<uint8_t>{1, 2, 3});
  EXPECT_THROW(writeImage(testImage(), dir.file("plain/a.exr")), IoError);
  EXPECT_EQ(folderEntries(dir.path()), std::vector<std::string>{"plain"});
}

TEST(Image, TargetThatIsAFolderThrowsIoError) {
  test::TempDir dir;
  fs::create_directory(dir.file("a.png"));
  EXPECT_THROW(writeImage(testImage(), dir.file("a.png")), IoError);
  EXPECT_EQ(folderEntries(dir.path()), std::vector<std::string>{"a.png"});
  EXPECT_TRUE(fs::is_directory(dir.file("a.png")));
}

// The file system refuses bytes partway through the file, as a full disk would (here
// the process's file size limit, restored after): an error, and no target or
// temporary. OpenImageIO's PNG writer reports this only in its error message.
TEST(Image, AFileCutShortMidWriteThrowsIoErrorAndLeavesNothing) {
  test::TempDir dir;
  // Does not compress: about 256 KiB as PNG, 1 MiB as EXR.
  const Image noise = test::opaqueNoise(256, 256, 11);
  {
    const test::FileSizeLimit limit(16 * 1024);
    ASSERT_TRUE(limit.active());
    for (const char* name : {"a.png", "a.tif", "a.exr"}) {
      try {
        writeImage(noise, dir.file(name));
        ADD_FAILURE() << name << ": no error";
      } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find(name), std::string::npos) << e.what();
      }
    }
  }
  EXPECT_TRUE(folderEntries(dir.path()).empty());
}

TEST(Image, NoOverwriteKeepsExistingFile) {
  test::TempDir dir;
  const std::vector<uint8_t> old = {'o', 'l', 'd'};
  for (const char* name : {"a.png", "a.exr"}) {
    test::writeFile(dir.file(name), old);
    WriteOptions options;
    options.overwrite = false;
    EXPECT_THROW(writeImage(testImage(), dir.file(name), options), IoError) << name;
    EXPECT_EQ(test::readFile(dir.file(name)), old) << name;
  }
  EXPECT_EQ(folderEntries(dir.path()).size(), 2u);
}

TEST(Image, OverwriteReplacesExistingFile) {
  test::TempDir dir;
  test::writeFile(dir.file("a.png"), std::vector<uint8_t>{'o', 'l', 'd'});
  const Image image = testImage();
  writeImage(image, dir.file("a.png"));  // overwrite is the default
  expectNear(image, readImage(dir.file("a.png")), kOneStep);
  EXPECT_EQ(folderEntries(dir.path()), std::vector<std::string>{"a.png"});
}

TEST(Image, ReadMissingFileThrowsIoError) {
  test::TempDir dir;
  const std::string path = dir.file("nothing.png");
  try {
    readImage(path);
    ADD_FAILURE() << "no error";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(path), std::string::npos) << e.what();
  }
}

TEST(Image, ReadNotAnImageThrowsIoError) {
  test::TempDir dir;
  test::writeFile(dir.file("text.png"),
                  std::vector<uint8_t>{'n', 'o', 't', ' ', 'a', 'n', ' ', 'i', 'm', 'a', 'g', 'e'});
  EXPECT_THROW(readImage(dir.file("text.png")), IoError);
  // A PNG cut short: the header is there, the pixels are not.
  std::vector<uint8_t> png = encodePng(4, 4, std::vector<uint8_t>(64, 100));
  png.resize(png.size() - 30);
  test::writeFile(dir.file("cut.png"), png);
  EXPECT_THROW(readImage(dir.file("cut.png")), IoError);
}

}  // namespace
}  // namespace octvol
