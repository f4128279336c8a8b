// Rays against boxes: which samples of a pixel lie in a half-open box, and which
// pixels a box may cover. The brute-force twin of the templates (rc_template.h)
// computes every block's intervals this way, the templates use it at their rim, and
// the reference uses it for its brick-sized blocks.
#pragma once

#include <cstdint>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "lib/blocks/clip_box.h"
#include "lib/view/camera.h"

namespace octvol {

struct KInterval {
  int32_t k0 = 0, k1 = -1;  // inclusive; empty when k0 > k1
  bool empty() const { return k0 > k1; }
};

// Shrinks [k0, k1] from both ends to the samples of pixel (i, j) inside `box`. The
// samples inside a box form one run along a ray, so this gives exactly that run
// when [k0, k1] contains it.
inline void trim(const ViewGrid& g, int32_t i, int32_t j, const ClipBox& box, KInterval& s) {
  const GridRay r = g.ray(i, j);
  while (s.k0 <= s.k1 && !box.contains(r.origin + float(s.k0) * r.dir)) ++s.k0;
  while (s.k1 >= s.k0 && !box.contains(r.origin + float(s.k1) * r.dir)) --s.k1;
}

struct PixelRect {
  glm::ivec2 lo{0}, hi{-1};  // inclusive
  bool empty() const { return lo.x > hi.x || lo.y > hi.y; }
};

// The parameter interval [t0, t1] of the ray a + t d inside the closed box [lo, hi];
// false when it misses. Double precision.
bool slab(const glm::dvec3& a, const glm::dvec3& d, const glm::dvec3& lo, const glm::dvec3& hi,
          double& t0, double& t1);

// Pixel coordinates are clamped to +-kFarPixel before they become integers: far
// beyond any image (16384 a side), and sums of two such stay inside int.
constexpr int kFarPixel = 1 << 29;

// Corner c of the box [lo, hi]: bit 0 takes hi.x, bit 1 hi.y, bit 2 hi.z.
inline glm::dvec3 boxCorner(const glm::dvec3& lo, const glm::dvec3& hi, int c) {
  return glm::dvec3((c & 1) ? hi.x : lo.x, (c & 2) ? hi.y : lo.y, (c & 4) ? hi.z : lo.z);
}

// Pixel rectangle of the box [lo, hi] in grid coordinates relative to `origin`, one
// pixel wider on every side (not clipped to the image; clamped to +-kFarPixel).
PixelRect projectBox(const ViewGrid& g, const glm::dvec3& origin, const glm::dvec3& lo,
                     const glm::dvec3& hi);

// Float rounding of sample positions is far below this, in volume units.
constexpr double kSlack = 1e-2;

// Brute force: the pixels `box` may cover (clipped to the image), and for one pixel
// a k interval containing every sample of it inside `box` (trim it afterwards).
// Under perspective the footprint bounds the corners' projections, or is the whole
// image when a corner lies at or behind the eye's plane; the interval keeps to
// [kNear, kFar] (no sample behind the eye).
PixelRect boxFootprint(const ViewGrid& grid, const ClipBox& box);
KInterval intersectRay(const ViewGrid& grid, int32_t i, int32_t j, const ClipBox& box);

}  // namespace octvol
