#include "lib/render/supersample.h"

namespace octvol {

CameraSpec supersampledCamera(const CameraSpec& camera, int factor) {
  CameraSpec large = camera;
  large.width *= uint32_t(factor);
  large.height *= uint32_t(factor);
  large.pan *= double(factor);
  return large;
}

}  // namespace octvol
