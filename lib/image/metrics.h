// Error metrics between two images of the same size, over the RGBA channels (or RGB).
#pragma once

#include <cmath>

#include "lib/image/image.h"

namespace octvol {

struct ImageDifference {
  double rmse = 0;          // root mean square error over all channels used
  double psnr = 0;          // 20 log10(1 / rmse), in dB; +inf when identical
  double ssim = 1;          // mean SSIM of luminance, Wang et al. 2004, 8x8 uniform windows
  double maxAbs = 0;        // largest per-channel absolute difference
  double fractionOver = 0;  // share of pixels with some channel differing by > threshold
  // Pixels with a NaN or infinite value in a channel compared, in each image. They are
  // left out of every figure above (which then cover the pixels finite in both; NaN
  // when there are none); SSIM is NaN when there are any.
  uint64_t nonFiniteA = 0, nonFiniteB = 0;
  // Same values everywhere, every one a number.
  bool identical() const { return nonFiniteA == 0 && nonFiniteB == 0 && rmse == 0; }
};

// Throws UsageError if sizes differ. `threshold` is used for fractionOver. includeAlpha
// picks RGBA or RGB for rmse, psnr, maxAbs and fractionOver; SSIM always uses the
// luminance 0.299 R + 0.587 G + 0.114 B of the premultiplied colour (see metrics.cpp).
// PSNR as reports record it: 999 for identical pixels (JSON has no infinity), NaN
// (JSON null) when no pixel was compared, else the PSNR itself.
inline double reportedPsnr(double psnr) { return std::isinf(psnr) ? 999.0 : psnr; }

ImageDifference compareImages(const Image& a, const Image& b, double threshold = 1.0 / 255.0,
                              bool includeAlpha = true);

}  // namespace octvol
