// Error metrics between two images: RMSE, PSNR, largest difference, share of
// pixels over a threshold, and SSIM.
//
// SSIM follows Wang, Bovik, Sheikh and Simoncelli (2004) on luminance
// Y = 0.299 R + 0.587 G + 0.114 B of the premultiplied colour, with square 8x8
// windows of uniform weight slid one pixel at a time over every position that lies
// wholly inside the image (an image smaller than 8 in a direction uses its whole
// extent there). Statistics use 1/N (population) variances, C1 = (0.01 L)^2 and
// C2 = (0.03 L)^2 for data range L = 1, and the result is the mean over windows.
// Window sums are recomputed per position (no running sums), so the result does
// not drift with image size and identical images give exactly 1.
#include "lib/image/metrics.h"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <vector>

#include "format/error.h"

namespace octvol {

namespace {

constexpr uint32_t kSsimWindow = 8;
constexpr double kC1 = 0.01 * 0.01;
constexpr double kC2 = 0.03 * 0.03;

std::vector<double> luminance(const Image& image) {
  const size_t count = size_t(image.width()) * image.height();
  std::vector<double> y(count);
  const std::vector<float>& d = image.data();
  for (size_t i = 0; i < count; ++i)
    y[i] = 0.299 * d[i * 4] + 0.587 * d[i * 4 + 1] + 0.114 * d[i * 4 + 2];
  return y;
}

double meanSsim(const Image& a, const Image& b) {
  const uint32_t width = a.width(), height = a.height();
  const uint32_t winW = std::min(kSsimWindow, width), winH = std::min(kSsimWindow, height);
  const std::vector<double> x = luminance(a), y = luminance(b);

  // The five per-pixel quantities whose window sums give means, variances, covariance.
  enum { kX, kY, kXX, kYY, kXY, kQuantities };
  auto quantity = [&](int q, size_t i) {
    switch (q) {
      case kX:
        return x[i];
      case kY:
        return y[i];
      case kXX:
        return x[i] * x[i];
      case kYY:
        return y[i] * y[i];
      default:
        return x[i] * y[i];
    }
  };

  const double n = double(winW) * winH;
  double total = 0;
  std::vector<double> columnSums[kQuantities];
  for (auto& s : columnSums) s.resize(width);
  for (uint32_t top = 0; top + winH <= height; ++top) {
    // Sums down each column over the window's rows, then across for each window.
    for (int q = 0; q < kQuantities; ++q)
      for (uint32_t col = 0; col < width; ++col) {
        double s = 0;
        for (uint32_t r = 0; r < winH; ++r) s += quantity(q, size_t(top + r) * width + col);
        columnSums[q][col] = s;
      }
    for (uint32_t left = 0; left + winW <= width; ++left) {
      double sums[kQuantities];
      for (int q = 0; q < kQuantities; ++q) {
        double s = 0;
        for (uint32_t c = 0; c < winW; ++c) s += columnSums[q][left + c];
        sums[q] = s / n;
      }
      const double muX = sums[kX], muY = sums[kY];
      const double varX = sums[kXX] - muX * muX, varY = sums[kYY] - muY * muY;
      const double covXY = sums[kXY] - muX * muY;
      total += ((2 * muX * muY + kC1) * (2 * covXY + kC2)) /
               ((muX * muX + muY * muY + kC1) * (varX + varY + kC2));
    }
  }
  const double windows = double(height - winH + 1) * double(width - winW + 1);
  return total / windows;
}

}  // namespace

ImageDifference compareImages(const Image& a, const Image& b, double threshold, bool includeAlpha) {
  if (a.width() != b.width() || a.height() != b.height())
    throw UsageError("cannot compare images of different sizes: " + std::to_string(a.width()) +
                     "x" + std::to_string(a.height()) + " and " + std::to_string(b.width()) + "x" +
                     std::to_string(b.height()) + "; render both at the same resolution");
  ImageDifference diff;
  const size_t count = size_t(a.width()) * a.height();
  if (count == 0) {
    diff.psnr = std::numeric_limits<double>::infinity();
    return diff;
  }

  const int channels = includeAlpha ? 4 : 3;
  double sumSquares = 0;
  size_t pixelsOver = 0, compared = 0;
  const std::vector<float>& da = a.data();
  const std::vector<float>& db = b.data();
  auto finite = [channels](const float* p) {
    for (int c = 0; c < channels; ++c)
      if (!std::isfinite(p[c])) return false;
    return true;
  };
  for (size_t i = 0; i < count; ++i) {
    const bool fa = finite(&da[i * 4]), fb = finite(&db[i * 4]);
    diff.nonFiniteA += !fa;
    diff.nonFiniteB += !fb;
    if (!fa || !fb) continue;
    ++compared;
    bool over = false;
    for (int c = 0; c < channels; ++c) {
      const double d = std::abs(double(da[i * 4 + c]) - double(db[i * 4 + c]));
      sumSquares += d * d;
      diff.maxAbs = std::max(diff.maxAbs, d);
      over = over || d > threshold;
    }
    if (over) ++pixelsOver;
  }
  const double nan = std::numeric_limits<double>::quiet_NaN();
  if (compared == 0) {
    diff.rmse = diff.psnr = diff.ssim = diff.maxAbs = diff.fractionOver = nan;
    return diff;
  }
  diff.rmse = std::sqrt(sumSquares / (double(compared) * channels));
  diff.psnr =
      diff.rmse > 0 ? 20.0 * std::log10(1.0 / diff.rmse) : std::numeric_limits<double>::infinity();
  diff.fractionOver = double(pixelsOver) / double(compared);
  if (diff.nonFiniteA || diff.nonFiniteB) {
    diff.ssim = nan;
    return diff;
  }
  diff.ssim = meanSsim(a, b);
  return diff;
}

}  // namespace octvol
