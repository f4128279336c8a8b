// Pixels blended from sparse rays (lib/rc/sparse_rays.h), and frames rendered with
// rays sparser than pixels (RayDensity, lib/rc/renderer.h).
#include "lib/rc/sparse_rays.h"

#include <gtest/gtest.h>

#include <cmath>

namespace octvol {
namespace {

Image sparseImage(uint32_t w, uint32_t h, float (*f)(uint32_t, uint32_t, int)) {
  Image im(w, h);
  for (uint32_t y = 0; y < h; ++y)
    for (uint32_t x = 0; x < w; ++x)
      for (int c = 0; c < 4; ++c) im.pixel(x, y)[c] = f(x, y, c);
  return im;
}

TEST(BlendSparseRays, ReproducesLinearImagesAndMarksNothingWhereRaysAgree) {
  // A gentle linear ramp: rays one apart differ by 0.001 a channel.
  const Image sparse = sparseImage(
      9, 7, [](uint32_t x, uint32_t y, int c) { return 0.001f * float(x + 2 * y + c); });
  Image out;
  std::vector<uint8_t> mask;
  const double pixels = 2.5;
  const uint64_t marked = blendSparseRays(sparse, pixels, 0.01f, 20, 15, out, mask);
  EXPECT_EQ(marked, 0u);
  ASSERT_EQ(out.width(), 20u);
  ASSERT_EQ(out.height(), 15u);
  for (uint32_t y = 0; y < 15; ++y)
    for (uint32_t x = 0; x < 20; ++x) {
      EXPECT_EQ(mask[y * 20 + x], 0);
      for (int c = 0; c < 4; ++c)
        EXPECT_NEAR(out.pixel(x, y)[c], 0.001 * (x / pixels + 2 * y / pixels + c), 1e-6)
            << x << "," << y;
    }
}

TEST(BlendSparseRays, MarksExactlyThePixelsBetweenDisagreeingRays) {
  // An edge between ray columns 3 and 4: pixel 7 sees both sides; pixels 6 and 8 lie
  // on rays 3 and 4.
  const Image sparse =
      sparseImage(8, 5, [](uint32_t x, uint32_t, int c) { return x >= 4 && c == 3 ? 1.0f : 0.0f; });
  Image out;
  std::vector<uint8_t> mask;
  const uint64_t marked = blendSparseRays(sparse, 2.0, 0.5f, 13, 9, out, mask);
  uint64_t count = 0;
  for (uint32_t y = 0; y < 9; ++y)
    for (uint32_t x = 0; x < 13; ++x) {
      const bool between = x > 6 && x < 8;  // x / 2 in (3, 4)
      EXPECT_EQ(mask[y * 13 + x], between ? 1 : 0) << x << "," << y;
      count += between;
      if (!between) {
        EXPECT_EQ(out.pixel(x, y)[3], x >= 8 ? 1.0f : 0.0f) << x << "," << y;
      }
    }
  EXPECT_EQ(marked, count);
  // A threshold above the step marks nothing, and blends across it.
  EXPECT_EQ(blendSparseRays(sparse, 2.0, 1.0f, 13, 9, out, mask), 0u);
  EXPECT_FLOAT_EQ(out.pixel(7, 4)[3], 0.5f);
}

TEST(BlendSparseRays, NanNeverAgrees) {
  const Image sparse = sparseImage(
      3, 3, [](uint32_t x, uint32_t y, int) { return x == 1 && y == 1 ? std::nanf("") : 0.0f; });
  Image out;
  std::vector<uint8_t> mask;
  // The 3x3 pixels around ray (1, 1) see it; the others lie between rays 0 and 2 or
  // on them.
  EXPECT_EQ(blendSparseRays(sparse, 2.0, 255.0f, 5, 5, out, mask), 9u);
}

}  // namespace
}  // namespace octvol
