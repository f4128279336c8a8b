// Which pixels, at which sample depths, a block's samples may reach under perspective:
// the polygons texture mapping draws for it there.
//
// Out of one eye a block's samples k lie on spheres about the eye, which no plane
// polygon holds. Each block is drawn instead as one rectangle per depth k at grid
// z = k, covering every pixel whose ray's sample k may lie in the block; the shader
// reads each fragment's sample from the frame's rays (ViewGrid::ray) and keeps only
// the block's own (gl_backend.h), so the cover may be generous but never short.
//
// Two covers, the same fragments kept (tm and tm-brute must draw the same image):
//   kFootprint  every k the block's bounding sphere reaches, each over the block's
//               whole footprint (boxFootprint): simple, and the twin to check against;
//   kSlabs      every k whose sphere meets the block, each over the footprint of the
//               block's part that sphere can reach: a pixel of the footprint sees
//               sample k at planar depth t_k / |w| (t_k its distance from the eye, w
//               its ray with forward component 1), so within the footprint those
//               samples lie between the planes z = t_k / |w|max and t_k / |w|min, and
//               the box cut by that slab is a convex polytope whose vertices (corners
//               inside, edges crossing either plane) bound the pixels.
// Everything here is in double precision.
#pragma once

#include <glm/mat3x3.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>

#include "lib/blocks/clip_box.h"
#include "lib/tm/zplane_template.h"
#include "lib/view/camera.h"

namespace octvol {

enum class EyeCoverKind { kFootprint, kSlabs };

class EyeCover {
 public:
  // `grid` must be a perspective grid, and outlive the cover.
  explicit EyeCover(const ViewGrid& grid);
  // Appends the rectangles of `box` (volume coordinates), back to front (decreasing k).
  void cover(const ClipBox& box, EyeCoverKind kind, TmPolygons& out) const;

 private:
  const ViewGrid& grid_;
  glm::dmat3 worldFromVolume_;
  glm::dvec2 axisPixel_;  // where the view axis meets the image (pixel coordinates)
};

}  // namespace octvol
