// Box-filter downsampling on images whose averages are known by hand.
#include "lib/image/downsample.h"

#include <gtest/gtest.h>

#include "format/error.h"

namespace octvol {
namespace {

void set(Image& image, uint32_t x, uint32_t y, float r, float g, float b, float a) {
  float* p = image.pixel(x, y);
  p[0] = r, p[1] = g, p[2] = b, p[3] = a;
}

TEST(Downsample, AveragesEachBlockOfPremultipliedPixels) {
  // 4x2 -> 2x1: the left block mixes an opaque red, a half-covered green (premultiplied)
  // and two empty pixels; the right block is a ramp.
  Image image(4, 2);
  set(image, 0, 0, 1.0f, 0.0f, 0.0f, 1.0f);
  set(image, 1, 0, 0.0f, 0.5f, 0.0f, 0.5f);
  set(image, 2, 0, 0.1f, 0.2f, 0.3f, 0.4f);
  set(image, 3, 0, 0.2f, 0.3f, 0.4f, 0.5f);
  set(image, 2, 1, 0.3f, 0.4f, 0.5f, 0.6f);
  set(image, 3, 1, 0.4f, 0.5f, 0.6f, 0.7f);
  const Image out = downsample(image, 2);
  ASSERT_EQ(out.width(), 2u);
  ASSERT_EQ(out.height(), 1u);
  const float* left = out.pixel(0, 0);
  EXPECT_FLOAT_EQ(left[0], 0.25f);
  EXPECT_FLOAT_EQ(left[1], 0.125f);
  EXPECT_FLOAT_EQ(left[2], 0.0f);
  EXPECT_FLOAT_EQ(left[3], 0.375f);
  const float* right = out.pixel(1, 0);
  EXPECT_FLOAT_EQ(right[0], 0.25f);
  EXPECT_FLOAT_EQ(right[1], 0.35f);
  EXPECT_FLOAT_EQ(right[2], 0.45f);
  EXPECT_FLOAT_EQ(right[3], 0.55f);
}

TEST(Downsample, KeepsConstantImagesAndMeansOfThreeByThree) {
  Image image(6, 9);
  for (uint32_t y = 0; y < 9; ++y)
    for (uint32_t x = 0; x < 6; ++x) set(image, x, y, 0.3f, 0.6f, 0.9f, 1.0f);
  // One block gets the values 0..8 in its red channel: mean 4.
  for (uint32_t y = 3; y < 6; ++y)
    for (uint32_t x = 3; x < 6; ++x) image.pixel(x, y)[0] = float((y - 3) * 3 + (x - 3));
  const Image out = downsample(image, 3);
  ASSERT_EQ(out.width(), 2u);
  ASSERT_EQ(out.height(), 3u);
  for (uint32_t y = 0; y < 3; ++y)
    for (uint32_t x = 0; x < 2; ++x) {
      const float* p = out.pixel(x, y);
      EXPECT_FLOAT_EQ(p[0], x == 1 && y == 1 ? 4.0f : 0.3f) << x << "," << y;
      EXPECT_FLOAT_EQ(p[1], 0.6f);
      EXPECT_FLOAT_EQ(p[2], 0.9f);
      EXPECT_FLOAT_EQ(p[3], 1.0f);
    }
}

TEST(Downsample, FactorOneIsACopy) {
  Image image(3, 2);
  set(image, 2, 1, 0.1f, 0.2f, 0.3f, 0.4f);
  const Image out = downsample(image, 1);
  EXPECT_EQ(out.width(), 3u);
  EXPECT_EQ(out.height(), 2u);
  EXPECT_EQ(out.data(), image.data());
}

TEST(Downsample, RejectsSizesThatAreNotMultiplesAndBadFactors) {
  EXPECT_THROW(downsample(Image(5, 4), 2), UsageError);
  EXPECT_THROW(downsample(Image(4, 5), 2), UsageError);
  EXPECT_THROW(downsample(Image(4, 4), 0), UsageError);
  EXPECT_THROW(downsample(Image(4, 4), -2), UsageError);
  try {
    downsample(Image(10, 7), 4);
    FAIL() << "no error";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("10x7"), std::string::npos) << e.what();
  }
}

}  // namespace
}  // namespace octvol
