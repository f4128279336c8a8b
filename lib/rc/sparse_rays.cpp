#include "lib/rc/sparse_rays.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_reduce.h>

#include <algorithm>
#include <cmath>

#include "format/error.h"

namespace octvol {

uint64_t blendSparseRays(const Image& sparse, double pixels, float refine, uint32_t width,
                         uint32_t height, Image& image, std::vector<uint8_t>& mask) {
  OCTVOL_CHECK(pixels > 1 && sparse.width() >= 2 && sparse.height() >= 2);
  OCTVOL_CHECK(double(sparse.width() - 1) * pixels >= double(width - 1) &&
               double(sparse.height() - 1) * pixels >= double(height - 1));
  if (image.width() != width || image.height() != height) image = Image(width, height);
  mask.assign(size_t(width) * height, 0);
  // Where pixel n falls among the rays, per axis: the ray before it, the one after
  // (the same ray for a pixel on a ray: it agrees with itself), the weight of after.
  struct At {
    uint32_t ray, next;
    float t;
  };
  auto axis = [&](uint32_t side, uint32_t rays) {
    std::vector<At> at(side);
    for (uint32_t n = 0; n < side; ++n) {
      const double u = double(n) / pixels;
      const uint32_t r = std::min(uint32_t(u), rays - 1);
      const float t = float(u - double(r));
      at[n] = {r, t > 0 ? r + 1 : r, t};
    }
    return at;
  };
  const std::vector<At> ax = axis(width, sparse.width()), ay = axis(height, sparse.height());
  return tbb::parallel_reduce(
      tbb::blocked_range<uint32_t>(0, height), uint64_t(0),
      [&](const tbb::blocked_range<uint32_t>& rows, uint64_t marked) {
        for (uint32_t j = rows.begin(); j != rows.end(); ++j) {
          const At y = ay[j];
          for (uint32_t i = 0; i < width; ++i) {
            const At x = ax[i];
            const float* p00 = sparse.pixel(x.ray, y.ray);
            const float* p10 = sparse.pixel(x.next, y.ray);
            const float* p01 = sparse.pixel(x.ray, y.next);
            const float* p11 = sparse.pixel(x.next, y.next);
            float* out = image.pixel(i, j);
            bool disagree = false;
            for (int c = 0; c < 4; ++c) {
              const float lo = std::min({p00[c], p10[c], p01[c], p11[c]});
              const float hi = std::max({p00[c], p10[c], p01[c], p11[c]});
              // NaN never agrees (min and max would skip it): the pixel casts its own ray.
              disagree |= !(hi - lo <= refine) || std::isnan(p00[c] + p10[c] + p01[c] + p11[c]);
              const float top = p00[c] + x.t * (p10[c] - p00[c]);
              const float bottom = p01[c] + x.t * (p11[c] - p01[c]);
              out[c] = top + y.t * (bottom - top);
            }
            if (disagree) {
              mask[size_t(j) * width + i] = 1;
              ++marked;
            }
          }
        }
        return marked;
      },
      [](uint64_t a, uint64_t b) { return a + b; });
}

}  // namespace octvol
