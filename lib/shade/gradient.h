// Gradient operators on a float grid with clamp-to-edge access.
//
// The grid is any x-fastest float array of dims (nx, ny, nz); `at(x,y,z)` clamps.
// Zucker-Hummel's 3D edge operator (3x3x3, weights 1/sqrt(d) for the 26 neighbours
// at distance d, normalised) and central differences. Both return the gradient in
// value per voxel along x, y, z (not normalised).
#pragma once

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

}  // namespace octvol
