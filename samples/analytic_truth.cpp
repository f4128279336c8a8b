#include "samples/analytic_truth.h"

#include <tbb/parallel_for.h>

#include <string>

#include "format/error.h"
#include "lib/image/downsample.h"
#include "lib/rc/rc_template.h"
#include "lib/render/supersample.h"
#include "lib/shade/classifier.h"
#include "lib/shade/frame_shading.h"

namespace octvol::samples {

namespace {

// Everything fixed for the frame that a ray reads.
struct TruthContext {
  const ViewGrid* grid;
  const Classifier* classify;
  const FrameShading* shading;  // null: classify only
  glm::u32vec3 dims;
  double valueScale;
  glm::dvec3 gradientScale;  // d(stored value)/d(domain) times d(domain)/d(voxel), per axis
};

// One ray, as march() composites it, with f in place of the trilinear blends.
void marchRay(const TruthContext& c, const ClipBox& box, int32_t i, int32_t j, float* out) {
  const ViewGrid& g = *c.grid;
  KInterval k = intersectRay(g, i, j, box);
  trim(g, i, j, box, k);
  const glm::vec3 origin = g.rayOrigin(i, j);
  const float depthScale = 1.0f / float(g.kFar - g.kNear);
  double r = 0, gr = 0, b = 0, a = 0;
  for (int32_t n = k.k0; n <= k.k1; ++n) {
    const glm::vec3 p = origin + float(n) * g.ez;  // the reference's sample position, bit for bit
    const double x = marschnerLobbCoord(double(p.x), c.dims.x);
    const double y = marschnerLobbCoord(double(p.y), c.dims.y);
    const double z = marschnerLobbCoord(double(p.z), c.dims.z);
    Classifier::Lookup at;
    if (!c.classify->locate(float(c.valueScale * marschnerLobb(x, y, z)), at)) continue;
    const float alpha = c.classify->alpha(at);
    if (alpha <= 0.0f) continue;
    glm::vec3 rgb = c.classify->colour(at);
    if (c.shading) {
      const glm::vec3 gradient(marschnerLobbGradient(x, y, z) * c.gradientScale);
      rgb = c.shading->apply(rgb, gradient, float(n - g.kNear) * depthScale);
    }
    const double w = (1.0 - a) * double(alpha);
    r += w * rgb.r;
    gr += w * rgb.g;
    b += w * rgb.b;
    a += w;
  }
  out[0] = float(r), out[1] = float(gr), out[2] = float(b), out[3] = float(a);
}

}  // namespace

Image renderMarschnerLobbTruth(const TruthOptions& o) {
  if (o.volume.kind != SampleKind::kMarschnerLobb)
    throw UsageError(std::string("no analytic truth for ") + sampleKindName(o.volume.kind) +
                     "; only marschner-lobb has one");
  if (o.supersample < 1 || o.supersample > 8) throw UsageError("--supersample must lie in 1..8");
  const glm::u32vec3 dims = o.volume.dims;
  const CameraSpec camera = supersampledCamera(o.camera, o.supersample);
  const glm::dvec3 spacing(1.0);
  const ViewGrid grid = makeViewGrid(camera, dims, spacing);
  const Classifier classify(o.transferFunction, camera.step);
  if (o.shading) o.lighting.validate();
  const FrameShading shading(o.lighting, grid.towardsViewer, grid.viewFromVolumeGradient,
                             grid.worldFromVolumeGradient, ShadingEvaluation::kExact);
  const double scale = o.volume.valueScale();
  const TruthContext context{
      &grid,
      &classify,
      o.shading ? &shading : nullptr,
      dims,
      scale,
      scale * glm::dvec3(marschnerLobbCoordScale(dims.x), marschnerLobbCoordScale(dims.y),
                         marschnerLobbCoordScale(dims.z))};
  const ClipBox box{glm::vec3(-0.5f), glm::vec3(dims) - 0.5f};  // as the reference's clip
  Image image(grid.width, grid.height);
  tbb::parallel_for(uint32_t(0), grid.height, [&](uint32_t j) {
    for (uint32_t i = 0; i < grid.width; ++i)
      marchRay(context, box, int32_t(i), int32_t(j), image.pixel(i, j));
  });
  return downsample(image, o.supersample);
}

}  // namespace octvol::samples
