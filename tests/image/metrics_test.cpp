// Error metrics on images whose answers are known: zero, a constant offset, counted
// pixels, and SSIM values worked out by hand from its definition.
#include "lib/image/metrics.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>
#include <random>

#include "format/error.h"

namespace octvol {
namespace {

void fill(Image& image, float r, float g, float b, float a) {
  for (uint32_t y = 0; y < image.height(); ++y)
    for (uint32_t x = 0; x < image.width(); ++x) {
      float* p = image.pixel(x, y);
      p[0] = r, p[1] = g, p[2] = b, p[3] = a;
    }
}

void setGrey(Image& image, uint32_t x, uint32_t y, float v) {
  float* p = image.pixel(x, y);
  p[0] = p[1] = p[2] = v;
  p[3] = 1.0f;
}

// Smooth gradients with a few edges: enough structure for SSIM to judge.
Image structuredImage(uint32_t width = 48, uint32_t height = 40) {
  Image image(width, height);
  for (uint32_t y = 0; y < height; ++y)
    for (uint32_t x = 0; x < width; ++x) {
      float* p = image.pixel(x, y);
      const float u = float(x) / float(width), v = float(y) / float(height);
      const float disc = (u - 0.5f) * (u - 0.5f) + (v - 0.5f) * (v - 0.5f) < 0.08f ? 0.4f : 0.0f;
      p[0] = 0.1f + 0.5f * u + disc;
      p[1] = 0.2f + 0.4f * v;
      p[2] = ((x / 6 + y / 6) % 2) ? 0.8f : 0.1f;
      p[3] = 1.0f;
    }
  return image;
}

TEST(ImageMetrics, IdenticalImagesHaveNoError) {
  const Image a = structuredImage();
  const ImageDifference d = compareImages(a, a);
  EXPECT_EQ(d.rmse, 0.0);
  EXPECT_EQ(d.psnr, std::numeric_limits<double>::infinity());
  EXPECT_EQ(d.ssim, 1.0);
  EXPECT_EQ(d.maxAbs, 0.0);
  EXPECT_EQ(d.fractionOver, 0.0);
}

TEST(ImageMetrics, ConstantOffsetGivesRmseAndPsnr) {
  Image a(16, 12), b(16, 12);
  fill(a, 0.2f, 0.3f, 0.4f, 0.5f);
  fill(b, 0.3f, 0.4f, 0.5f, 0.6f);
  for (bool includeAlpha : {true, false}) {
    const ImageDifference d = compareImages(a, b, 1.0 / 255.0, includeAlpha);
    EXPECT_NEAR(d.rmse, 0.1, 1e-6);
    EXPECT_NEAR(d.psnr, 20.0, 1e-4);
    EXPECT_NEAR(d.maxAbs, 0.1, 1e-6);
    EXPECT_EQ(d.fractionOver, 1.0);
  }
}

TEST(ImageMetrics, AlphaCountsOnlyWhenIncluded) {
  Image a(4, 4), b(4, 4);
  fill(a, 0.5f, 0.5f, 0.5f, 1.0f);
  fill(b, 0.5f, 0.5f, 0.5f, 0.6f);
  const ImageDifference without = compareImages(a, b, 0.01, false);
  EXPECT_EQ(without.rmse, 0.0);
  EXPECT_EQ(without.fractionOver, 0.0);
  const ImageDifference with = compareImages(a, b, 0.01, true);
  EXPECT_NEAR(with.rmse, 0.4 / 2.0, 1e-6);  // one channel in four differs by 0.4
  EXPECT_NEAR(with.maxAbs, 0.4, 1e-6);
  EXPECT_EQ(with.fractionOver, 1.0);
}

TEST(ImageMetrics, FractionOverCountsPixelsNotChannels) {
  Image a(4, 4), b(4, 4);
  fill(a, 0.5f, 0.5f, 0.5f, 1.0f);
  fill(b, 0.5f, 0.5f, 0.5f, 1.0f);
  b.pixel(0, 0)[0] = 0.6f;                           // one channel over
  b.pixel(1, 2)[1] = 0.3f, b.pixel(1, 2)[2] = 0.3f;  // two channels over, one pixel
  b.pixel(3, 3)[2] = 0.9f;                           // the largest difference
  b.pixel(2, 0)[0] = 0.52f;                          // under the threshold
  const ImageDifference d = compareImages(a, b, 0.05);
  EXPECT_DOUBLE_EQ(d.fractionOver, 3.0 / 16.0);
  EXPECT_NEAR(d.maxAbs, 0.4, 1e-6);
  // A looser threshold leaves only the largest one.
  EXPECT_DOUBLE_EQ(compareImages(a, b, 0.3).fractionOver, 1.0 / 16.0);
}

// Constant images: only SSIM's luminance term is left, (2 mx my + C1) / (mx^2 + my^2 + C1).
TEST(ImageMetrics, SsimOfConstantImagesIsItsLuminanceTerm) {
  Image a(12, 10), b(12, 10);
  fill(a, 0.5f, 0.5f, 0.5f, 1.0f);
  fill(b, 0.6f, 0.6f, 0.6f, 1.0f);
  const double c1 = 1e-4;
  const double expected = (2 * 0.5 * 0.6 + c1) / (0.25 + 0.36 + c1);
  EXPECT_NEAR(compareImages(a, b).ssim, expected, 1e-6);
}

// A 0/1 checkerboard against its mean: every 8x8 window holds 32 of each, so
// mean 0.5, (1/N) variance 0.25, covariance 0 -> SSIM = C2 / (0.25 + C2).
TEST(ImageMetrics, SsimOfCheckerboardAgainstItsMeanUsesC2) {
  for (uint32_t size : {8u, 16u, 21u}) {
    Image a(size, size), b(size, size);
    for (uint32_t y = 0; y < size; ++y)
      for (uint32_t x = 0; x < size; ++x) {
        setGrey(a, x, y, float((x + y) % 2));
        setGrey(b, x, y, 0.5f);
      }
    const double c2 = 9e-4;
    EXPECT_NEAR(compareImages(a, b).ssim, c2 / (0.25 + c2), 1e-6) << size;
  }
}

// Luminance weights: swapping red and blue changes Y by 0.185 * (R - B).
TEST(ImageMetrics, SsimUsesLuminanceWeights) {
  Image a(8, 8), b(8, 8);
  fill(a, 1.0f, 0.0f, 0.0f, 1.0f);
  fill(b, 0.0f, 0.0f, 1.0f, 1.0f);
  const double ya = 0.299, yb = 0.114, c1 = 1e-4;
  EXPECT_NEAR(compareImages(a, b).ssim, (2 * ya * yb + c1) / (ya * ya + yb * yb + c1), 1e-6);
  // Same luminance, different colour: SSIM cannot tell, RMSE can.
  fill(b, 0.0f, 0.299f / 0.587f, 0.0f, 1.0f);
  const ImageDifference d = compareImages(a, b);
  EXPECT_NEAR(d.ssim, 1.0, 1e-9);
  EXPECT_GT(d.rmse, 0.3);
}

TEST(ImageMetrics, SsimFallsWithNoiseAndMoreWithInversion) {
  const Image a = structuredImage();
  Image noisy = a, inverted = a;
  std::mt19937 rng(7);
  std::normal_distribution<float> noise(0.0f, 0.05f);
  for (size_t i = 0; i < a.data().size(); ++i) {
    if (i % 4 == 3) continue;  // alpha stays 1
    noisy.data()[i] += noise(rng);
    inverted.data()[i] = 1.0f - a.data()[i];
  }
  const double ssimNoisy = compareImages(a, noisy).ssim;
  const double ssimInverted = compareImages(a, inverted).ssim;
  EXPECT_LT(ssimNoisy, 0.99);
  EXPECT_GT(ssimNoisy, 0.3);
  EXPECT_LT(ssimInverted, 0.1);
  EXPECT_LT(ssimInverted, ssimNoisy - 0.5);
}

TEST(ImageMetrics, SmallImagesUseTheWholeImageAsWindow) {
  Image a(3, 2), b(3, 2);
  fill(a, 0.2f, 0.2f, 0.2f, 1.0f);
  fill(b, 0.2f, 0.2f, 0.2f, 1.0f);
  EXPECT_EQ(compareImages(a, b).ssim, 1.0);
  setGrey(b, 1, 1, 0.8f);
  const double s = compareImages(a, b).ssim;
  EXPECT_TRUE(std::isfinite(s));
  EXPECT_LT(s, 1.0);
}

TEST(ImageMetrics, SizeMismatchThrowsUsageError) {
  EXPECT_THROW(compareImages(Image(4, 4), Image(4, 5)), UsageError);
  EXPECT_THROW(compareImages(Image(3, 4), Image(4, 4)), UsageError);
}

TEST(ImageMetrics, EmptyImagesCompareEqual) {
  const ImageDifference d = compareImages(Image(), Image());
  EXPECT_EQ(d.rmse, 0.0);
  EXPECT_EQ(d.psnr, std::numeric_limits<double>::infinity());
  EXPECT_EQ(d.ssim, 1.0);
}

}  // namespace
}  // namespace octvol
