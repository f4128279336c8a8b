// Scenes, views and image checks shared by the renderer tests (rc, tm and the
// FailureCases suite), so that a bound measured on one scene means the same scene
// everywhere it is quoted.
#pragma once

#include <cstdint>
#include <glm/vec3.hpp>
#include <string>
#include <vector>

#include "lib/image/image.h"
#include "lib/rc/renderer.h"
#include "lib/view/camera.h"
#include "lib/volume/volume_source.h"

namespace octvol::test {

// Soft spherical blobs at seeded random places, with empty space between: surfaces
// at every orientation. Each blob's value rises linearly from its rim to `top`,
// reached `1 / slope` of the way in (so a larger slope gives a steeper, thinner
// shell). Radii are minRadius + up to 0.3 of the volume's smallest side.
struct BlobShape {
  int count = 5;
  double minRadius = 4;
  double slope = 1.3;
  double top = 255;
};
std::vector<uint8_t> blobs(const glm::u32vec3& dims, uint64_t seed, const BlobShape& shape = {});

// A smooth wave filling the whole volume (values about 40..240): every block face
// lies inside visible material.
std::vector<uint8_t> wave(const glm::u32vec3& dims);

// The scene the sort-last tests cut into parts: seeded blobs in 64x56x60 voxels,
// bricks of 16^3 (4x4x4 of them: room for 8 parts), one selection vis=40:255, and
// `levels` pyramid levels (0: auto). Built at `path`.
void buildPartsScene(const std::string& path, int levels);

// The views that templates and texture slicing find hard, square images of `size`:
// all six axis-aligned directions and some with one zero component, 45-degree
// diagonals, directions 1e-7..1e-5 off an axis, zoom x8 and x1/8, two fixed oblique
// views, then `randomViews` seeded random directions at zooms 0.7..2.2.
std::vector<CameraSpec> hardViews(uint32_t size, int randomViews = 0);

// The oblique world the world-space tests draw in: voxels spaced (0.9, 1.1, 1.3),
// turned by obliqueRotation() (0.5 rad about (1, 2, 3)) and moved. setObliqueWorld()
// gives it to an input; obliqueTurnedBack() is a world camera (with a direction) in
// that input's index axes, which shows what the world camera shows.
glm::dmat3 obliqueRotation();
void setObliqueWorld(VolumeInfo& info);
CameraSpec obliqueTurnedBack(CameraSpec world);

// Rewrites the spacing in a built file's header, and the header's checksum: a
// test-only shortcut to an anisotropic volume.
void setSpacing(const std::string& octvPath, const glm::dvec3& spacing);

// "direction (x,y,z) zoom z pan (x,y) step s WxH", for failure messages.
std::string describe(const CameraSpec& camera);

// Same size and the same float bits in every channel.
bool identical(const Image& a, const Image& b);
// The largest per-channel absolute difference (the images must be the same size).
float maxDifference(const Image& a, const Image& b);
// Opaque noise (colour from randomBytes(seed), alpha 1): an image no codec compresses,
// about 4 bytes a pixel as PNG.
Image opaqueNoise(uint32_t width, uint32_t height, uint64_t seed);

// A raycaster setup of method `m` with the surface preset over 0..255.
RenderSetup surfaceSetup(RcMethod m);

}  // namespace octvol::test
