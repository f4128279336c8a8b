// Phong shading with up to four directional lights, and depth cueing.
#pragma once

#include <array>
#include <vector>

#include <glm/vec3.hpp>

namespace octvol {

struct DirectionalLight {
  glm::vec3 direction{0, 0, -1};  // towards the light, view space, unit length
  float intensity = 1.0f;
};

struct Lighting {
  float ambient = 0.2f, diffuse = 0.7f, specular = 0.3f, shininess = 20.0f;
  std::vector<DirectionalLight> lights;  // at most 4
  // Depth cueing: colour scaled by 1 - depthCue * (depth in [0,1], 0 = nearest).
  float depthCue = 0.0f;

  // The paper's setting: four directional lights around the viewer.
  static Lighting paperDefault();
};

// Shaded colour for base colour `rgb` at a sample whose gradient (volume units,
// already in view space) is `gradient`; `viewDir` points from the sample to the
// viewer (view space). A zero gradient gives ambient + diffuse as if facing the
// viewer. `depth` in [0,1] for depth cueing.
glm::vec3 shade(const Lighting& lighting, const glm::vec3& rgb, const glm::vec3& gradient,
                const glm::vec3& viewDir, float depth);

}  // namespace octvol
