#include "lib/image/downsample.h"

#include <string>

#include "format/error.h"

namespace octvol {

Image downsample(const Image& image, int factor) {
  if (factor < 1)
    throw UsageError("cannot downsample by " + std::to_string(factor) +
                     ": the factor must be 1 or more");
  const uint32_t f = uint32_t(factor);
  if (image.width() % f != 0 || image.height() % f != 0)
    throw UsageError("cannot downsample a " + std::to_string(image.width()) + "x" +
                     std::to_string(image.height()) + " image by " + std::to_string(factor) +
                     ": width and height must be multiples of the factor");
  if (f == 1) return image;
  Image out(image.width() / f, image.height() / f);
  const double weight = 1.0 / double(f * f);
  for (uint32_t y = 0; y < out.height(); ++y)
    for (uint32_t x = 0; x < out.width(); ++x) {
      double sum[4] = {0, 0, 0, 0};
      for (uint32_t sy = 0; sy < f; ++sy)
        for (uint32_t sx = 0; sx < f; ++sx) {
          const float* p = image.pixel(x * f + sx, y * f + sy);
          for (int c = 0; c < 4; ++c) sum[c] += double(p[c]);
        }
      float* q = out.pixel(x, y);
      for (int c = 0; c < 4; ++c) q[c] = float(sum[c] * weight);
    }
  return out;
}

}  // namespace octvol
