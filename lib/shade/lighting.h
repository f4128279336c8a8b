// Phong shading with up to four directional lights, and depth cueing.
//
// The paper renders with four directional lights and depth cueing; we light each
// sample with two-sided Phong: the surface normal is N = -normalize(gradient)
// (the gradient points to higher values, the surface faces down it), and each
// light counts |N.L| and |N.H|^shininess, so the result does not depend on which
// way the gradient points (a thin shell is lit from either side). With L_i the
// unit direction towards light i, V the unit direction to the viewer and
// H_i = normalize(L_i + V):
//
//   colour = rgb * (ambient + diffuse * sum_i I_i |N.L_i|)
//          + specular * sum_i I_i |N.H_i|^shininess        (white highlights)
//   colour *= 1 - depthCue * depth
//
// The colour is not clamped; compositing and the image writer clamp. View space:
// x right, y up, and the viewer looks along +z, so a light behind the viewer has
// direction (0, 0, -1) and viewDir for a parallel projection is (0, 0, -1).
//
// shade() runs per sample (millions per frame), so it is inline, allocates
// nothing and makes no virtual call.
#pragma once

#include <algorithm>
#include <array>
#include <cmath>
#include <cstddef>
#include <glm/geometric.hpp>
#include <glm/vec3.hpp>
#include <vector>

namespace octvol {

struct DirectionalLight {
  glm::vec3 direction{0, 0, -1};  // towards the light, view space, unit length
  float intensity = 1.0f;
};

struct Lighting {
  static constexpr size_t kMaxLights = 4;

  float ambient = 0.2f, diffuse = 0.7f, specular = 0.3f, shininess = 20.0f;
  std::vector<DirectionalLight> lights;  // at most kMaxLights; shade() uses the first 4
  // Depth cueing: colour scaled by 1 - depthCue * (depth in [0,1], 0 = nearest).
  float depthCue = 0.0f;

  // The paper's setting: four directional lights around the viewer.
  static Lighting paperDefault();

  // Throws UsageError if there are more than kMaxLights lights, a light direction is
  // not unit length (within 1e-3), or a coefficient is negative or depthCue is
  // outside [0, 1]. Call once when the settings are made, not per sample.
  void validate() const;
};

// Shaded colour for base colour `rgb` at a sample whose gradient (volume units,
// already in view space) is `gradient`; `viewDir` (unit length) points from the
// sample to the viewer (view space). A gradient shorter than 1e-6 (a flat region),
// NaN (next to a NaN voxel) or too long for a float has no normal: it gives
// rgb * (ambient + diffuse), unlit as if facing the light.
// `depth` in [0,1] for depth cueing.
inline glm::vec3 shade(const Lighting& lighting, const glm::vec3& rgb, const glm::vec3& gradient,
                       const glm::vec3& viewDir, float depth) {
  const float cue = 1.0f - lighting.depthCue * depth;
  const float gradientLength2 = glm::dot(gradient, gradient);
  if (!(gradientLength2 >= 1e-12f && std::isfinite(gradientLength2)))
    return rgb * ((lighting.ambient + lighting.diffuse) * cue);

  // The sign of N does not matter below (two-sided), so skip the negation.
  const glm::vec3 normal = gradient / std::sqrt(gradientLength2);
  float diffuseSum = 0.0f, specularSum = 0.0f;
  const size_t count = std::min(lighting.lights.size(), Lighting::kMaxLights);
  for (size_t i = 0; i < count; ++i) {
    const DirectionalLight& light = lighting.lights[i];
    diffuseSum += light.intensity * std::abs(glm::dot(normal, light.direction));
    // A light straight opposite the viewer has no half-vector and no highlight.
    const glm::vec3 half = light.direction + viewDir;
    const float halfLength2 = glm::dot(half, half);
    if (halfLength2 > 1e-12f) {
      const float nDotH = std::abs(glm::dot(normal, half)) / std::sqrt(halfLength2);
      specularSum += light.intensity * std::pow(nDotH, lighting.shininess);
    }
  }
  const glm::vec3 lit = rgb * (lighting.ambient + lighting.diffuse * diffuseSum) +
                        glm::vec3(lighting.specular * specularSum);
  return lit * cue;
}

}  // namespace octvol
