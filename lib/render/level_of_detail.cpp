#include "lib/render/level_of_detail.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "format/error.h"
#include "lib/blocks/clip_box.h"

namespace octvol {

LodChoice chooseLevel(const format::OctvFile& file, const CameraSpec& camera,
                      const LodRequest& request) {
  const int levels = file.levelCount();
  if (request.level && (*request.level < 0 || *request.level >= levels))
    throw UsageError("--lod " + std::to_string(*request.level) + ": " + file.path() +
                     (levels == 1 ? " has level 0 only (build it with octbuild --levels auto)"
                                  : " has levels 0.." + std::to_string(levels - 1)));
  if (!(request.bias > 0) || !std::isfinite(request.bias))
    throw UsageError("--lod-bias must be a positive number of pixels");
  const format::FileHeader& h = file.header();
  const glm::dvec3 spacing(h.spacing[0], h.spacing[1], h.spacing[2]);
  const ViewGrid grid = makeViewGrid(camera, file.dims(), spacing);
  // pixelsPerVoxel is the smallest side's; a voxel is no larger than its longest.
  const double longest = grid.pixelsPerVoxel * std::max({spacing.x, spacing.y, spacing.z}) /
                         std::min({spacing.x, spacing.y, spacing.z});
  LodChoice c;
  if (request.level) {
    c.level = *request.level;
  } else {
    while (c.level + 1 < levels && longest * double(uint64_t(2) << c.level) <= request.bias)
      ++c.level;
  }
  c.voxelPixels = longest * double(uint64_t(1) << c.level);
  return c;
}

RenderSetup setupForLevel(const format::OctvFile& file, const RenderSetup& setup, int level) {
  RenderSetup s = setup;
  if (level == 0 || !s.subvolumeLo) return s;
  subvolumeClip(file.dims(), setup.subvolumeLo, setup.subvolumeHi);  // throws as level 0 would
  const int scale = 1 << level;
  const auto floorDiv = [scale](int v) { return v >= 0 ? v / scale : -((-v + scale - 1) / scale); };
  const auto ceilDiv = [&](int v) { return -floorDiv(-v); };
  for (int a = 0; a < 3; ++a) {
    (*s.subvolumeLo)[a] = floorDiv((*setup.subvolumeLo)[a]);
    (*s.subvolumeHi)[a] = ceilDiv((*setup.subvolumeHi)[a]);
  }
  return s;
}

}  // namespace octvol
