// Ground truth for the Marschner-Lobb volume: the analytic function rendered the way
// octrender's reference raycaster renders its voxels, without the voxels.
//
// Design: every choice but the data is octrender's, so that what remains between the
// two images is reconstruction (trilinear values, Zucker-Hummel gradients) and
// quantization (uint8) error. The truth marches exactly octrender's ViewGrid for a
// volume of the given dims and spacing 1 (same pixels, same sample positions), over
// the same box [-0.5, dims - 0.5) and the same k range per ray; classifies with the
// same Classifier (table and alpha correction for the step) and a transfer function
// over the same stored-value scale; and shades with the same FrameShading, by the
// formula (octrender's default, a table over normals, adds its own small error). The
// differences are the point: the value at a sample is valueScale * f(map(p)) in
// double, not a blend of rounded voxels, and the gradient is f's exact gradient
// carried into voxel units by the chain rule (d map / dv = 2 / (n - 1) per axis,
// times valueScale). Rays composite front to back with no early termination.
// Supersampling renders N*W x N*H with the same camera and box-filters down, as
// octrender render --supersample does.
#pragma once

#include "lib/image/image.h"
#include "lib/shade/lighting.h"
#include "lib/shade/transfer_function.h"
#include "lib/view/camera.h"
#include "samples/generators.h"

namespace octvol::samples {

struct TruthOptions {
  SampleSpec volume = defaultSpec(SampleKind::kMarschnerLobb);  // dims and type it stands for
  TransferFunction transferFunction;  // over stored values (see storedValueRange())
  CameraSpec camera;
  Lighting lighting = Lighting::paperDefault();
  bool shading = true;
  int supersample = 1;  // 1..8
};

// Renders the truth. Throws UsageError for a volume kind other than Marschner-Lobb,
// a supersampling factor outside 1..8, or a camera makeViewGrid refuses.
Image renderMarschnerLobbTruth(const TruthOptions& options);

}  // namespace octvol::samples
