// Supersampling: N times the pixels over the same view, box-filtered back down
// (downsample() in lib/image/downsample.h). makeViewGrid shrinks the pixel by N for a
// camera N times as wide and high, so the N x N sub-pixel centres of an output pixel
// average to its centre; the pan, in pixels, grows by N to stay the same shift.
#pragma once

#include "lib/view/camera.h"

namespace octvol {

// `camera` with width, height and pan times `factor` (>= 1).
CameraSpec supersampledCamera(const CameraSpec& camera, int factor);

}  // namespace octvol
