// Box-filter downsampling of an RGBA float image, for supersampled renders.
//
// A supersampled frame is rendered at N times the width and height with the same
// camera, so that the N x N sub-pixel centres of an output pixel average to its
// centre; averaging their premultiplied RGBA (a box filter) then gives the pixel's
// mean over its area, which is what an anti-aliased ground truth wants.
#pragma once

#include "lib/image/image.h"

namespace octvol {

// Each output pixel is the mean of a factor x factor block of input pixels, summed in
// double in row-major order (so the result is the same on every run). factor 1
// returns a copy. Throws UsageError unless factor >= 1 and the width and height are
// multiples of factor.
Image downsample(const Image& image, int factor);

}  // namespace octvol
