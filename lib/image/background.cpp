#include "lib/image/background.h"

#include "lib/image/image.h"

namespace octvol {

void compositeOver(Image& image, const Background& background) {
  if (background.transparent) return;
  std::vector<float>& d = image.data();
  const float r = background.rgb[0], g = background.rgb[1], b = background.rgb[2];
  for (size_t i = 0; i < d.size(); i += 4) {
    const float behind = 1.0f - d[i + 3];
    d[i] += behind * r;
    d[i + 1] += behind * g;
    d[i + 2] += behind * b;
    d[i + 3] = 1.0f;
  }
}

Image compositedOver(const Image& image, const Background& background) {
  Image copy = image;
  compositeOver(copy, background);
  return copy;
}

}  // namespace octvol
