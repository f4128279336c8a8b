// octrender compare with images that hold no numbers, or that differ in channels
// (issue 17): an all-NaN image was "PSNR inf dB (identical)" (999 in JSON). NaN and
// Inf pixels are counted, left out of the figures and never called identical; how
// each file's channels were matched (grey, RGB, straight alpha) is said.
#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <nlohmann/json.hpp>
#include <string>

#include "lib/image/image.h"
#include "lib/image/metrics.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

Image filled(uint32_t w, uint32_t h, float v) {
  Image img(w, h);
  for (float& x : img.data()) x = v;
  return img;
}

TEST(CompareImages, NaNPixelsAreCountedAndNeverIdentical) {
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const Image a = filled(8, 8, nan);
  ImageDifference d = compareImages(a, a);
  EXPECT_EQ(d.nonFiniteA, 64u);
  EXPECT_EQ(d.nonFiniteB, 64u);
  EXPECT_FALSE(d.identical());
  EXPECT_TRUE(std::isnan(d.rmse));
  EXPECT_TRUE(std::isnan(d.psnr)) << "no pixel compared is not infinitely good";

  Image b = filled(8, 8, 0.5f);
  Image c = b;
  c.data()[4 * 9 + 1] = std::numeric_limits<float>::infinity();  // pixel 9, green
  d = compareImages(b, c);
  EXPECT_EQ(d.nonFiniteA, 0u);
  EXPECT_EQ(d.nonFiniteB, 1u);
  EXPECT_EQ(d.rmse, 0.0) << "the other 63 pixels are equal";
  EXPECT_FALSE(d.identical());
  EXPECT_TRUE(compareImages(b, b).identical());
}

TEST(CompareTool, ReportsNaNAndHowChannelsWereMatched) {
  test::TempDir dir;
  const float nan = std::numeric_limits<float>::quiet_NaN();
  writeImage(filled(8, 8, nan), dir.file("nan.exr"));
  const std::string compare = test::tool("octrender") + " compare ";
  test::RunResult r = test::run(compare + dir.file("nan.exr") + " " + dir.file("nan.exr"));
  EXPECT_EQ(r.exitCode, 0) << r.out;
  EXPECT_EQ(r.out.find("(identical)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("NaN or Inf  64 pixels of a, 64 of b"), std::string::npos) << r.out;
  r = test::run(compare + "--json " + dir.file("nan.exr") + " " + dir.file("nan.exr"));
  const nlohmann::json j = nlohmann::json::parse(r.out, nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << r.out;
  EXPECT_EQ(j["identical"], false);
  EXPECT_TRUE(j["psnr_db"].is_null()) << r.out;
  EXPECT_EQ(j["nonfinite_pixels_a"], 64);

  // RGBA PNG against an opaque RGB flattening of it and a grey one: the report says
  // that alpha was read as 1 and grey copied to R, G, B.
  Image grey = filled(8, 8, 0.25f);
  for (size_t i = 3; i < grey.data().size(); i += 4) grey.data()[i] = 1.0f;
  writeImage(grey, dir.file("rgba.png"));
  writeImage(grey, dir.file("rgb.png"), {.flatten = true});
  r = test::run(compare + dir.file("rgba.png") + " " + dir.file("rgb.png"));
  EXPECT_EQ(r.exitCode, 0) << r.out;
  EXPECT_NE(r.out.find("a: RGB, straight alpha"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("b: RGB, alpha read as 1 (opaque)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("(identical)"), std::string::npos) << r.out;
  r = test::run(compare + "--json " + dir.file("rgb.png") + " " + dir.file("rgb.png"));
  EXPECT_NE(r.out.find("\"b_channels\": \"RGB, alpha read as 1 (opaque)\""), std::string::npos)
      << r.out;
}

}  // namespace
}  // namespace octvol
