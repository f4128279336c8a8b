// Gradient operators on a float grid with clamp-to-edge access.
//
// The grid is any x-fastest float array of dims (nx, ny, nz); `at(x,y,z)` clamps
// each index to [0, dims-1], so the volume continues its edge values outward.
//
// Two operators, both giving the gradient in value per voxel along x, y, z (not
// normalised):
// - kCentralDifference: ((f(x+1) - f(x-1)) / 2, ...), 6 neighbours.
// - kZuckerHummel: the paper's 3D edge operator. For the x component, each of the
//   9 pairs f(x+1, y+dy, z+dz) - f(x-1, y+dy, z+dz) (dy, dz in {-1, 0, 1}) is
//   weighted by dx/|d|, the x part of the unit vector to that neighbour: 1 for the
//   face pair, 1/sqrt(2) for the 4 edge pairs, 1/sqrt(3) for the 4 corner pairs.
//   The sum is divided by 2 * (1 + 4/sqrt(2) + 4/sqrt(3)) so that a linear ramp
//   f = a*x + b*y + c*z gives exactly (a, b, c). y and z likewise. Averaging over
//   the 3x3 cross-section smooths noise that central differences pass through.
//
// At the edge the clamp makes the difference one-sided but still halved: at x = 0
// of the ramp f = a*x, central differences give (f(1) - f(0)) / 2 = a/2, and so
// does Zucker-Hummel. Shading uses only the gradient's direction, which the clamp
// keeps right for a ramp along one axis.
//
// A neighbourhood holding NaN or Inf (or differences overflowing a float) gives the
// zero gradient: no direction, so shading uses its flat term and stays finite.
//
// FloatGridView does not own `data`; the array must outlive the view.
#pragma once

#include <algorithm>
#include <cstddef>
#include <cstdint>
#include <glm/vec3.hpp>

namespace octvol {

enum class GradientOperator { kZuckerHummel, kCentralDifference };

struct FloatGridView {
  const float* data = nullptr;
  glm::ivec3 dims{0};
  float at(int x, int y, int z) const;  // clamped
};

glm::vec3 gradientAt(const FloatGridView& grid, int x, int y, int z, GradientOperator op);

// The same operator where all 26 neighbours of `centre` exist in an x-fastest array
// with the given strides (no clamping; equal to gradientAt() on such voxels).
glm::vec3 gradientAtInterior(const float* centre, ptrdiff_t strideY, ptrdiff_t strideZ,
                             GradientOperator op);

// The operator at every voxel of a box of n.x x n.y x n.z values (x fastest) at
// once, as sums of shifted differences (separable passes the compiler vectorizes,
// many times faster than gradientAtInterior() per voxel). Output arrays have the
// box's layout; only voxels 1 .. n-2 on every axis are meaningful (the others read
// across rows). Equal to gradientAtInterior() up to float rounding of the sums'
// order, and the same bits for the same neighbourhood wherever it sits in a box;
// non-finite results are the zero gradient, as there.
void gradientsOfBox(const float* values, const glm::ivec3& n, GradientOperator op, float* gx,
                    float* gy, float* gz);

// Inline: the gradient operators call it 6 to 54 times per sample.
inline float FloatGridView::at(int x, int y, int z) const {
  x = std::clamp(x, 0, dims.x - 1);
  y = std::clamp(y, 0, dims.y - 1);
  z = std::clamp(z, 0, dims.z - 1);
  const size_t nx = static_cast<size_t>(dims.x), ny = static_cast<size_t>(dims.y);
  return data[static_cast<size_t>(x) + nx * (static_cast<size_t>(y) + ny * static_cast<size_t>(z))];
}

}  // namespace octvol
