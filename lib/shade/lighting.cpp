// The paper's lighting preset and the check on user-made lighting settings.
#include "lib/shade/lighting.h"

#include <cmath>
#include <glm/trigonometric.hpp>
#include <string>

#include "format/error.h"

namespace octvol {

Lighting Lighting::paperDefault() {
  Lighting lighting;
  lighting.ambient = 0.15f;
  lighting.diffuse = 0.7f;
  lighting.specular = 0.25f;
  lighting.shininess = 24.0f;
  lighting.depthCue = 0.0f;

  // A key light from behind the viewer, and three fill lights tilted 40 degrees off
  // the viewing axis towards upper left, upper right and below, so surfaces seen
  // edge-on still get some light and shape reads from the shading.
  lighting.lights.push_back({glm::vec3(0.0f, 0.0f, -1.0f), 0.6f});
  const float tilt = glm::radians(40.0f);
  const float side = std::sin(tilt), back = -std::cos(tilt);
  const float diagonal = side / std::sqrt(2.0f);
  lighting.lights.push_back({glm::vec3(-diagonal, diagonal, back), 0.25f});  // upper left
  lighting.lights.push_back({glm::vec3(diagonal, diagonal, back), 0.25f});   // upper right
  lighting.lights.push_back({glm::vec3(0.0f, -side, back), 0.25f});          // below
  return lighting;
}

void Lighting::validate() const {
  if (lights.size() > kMaxLights) {
    throw UsageError("lighting has " + std::to_string(lights.size()) +
                     " lights (expected at most " + std::to_string(kMaxLights) + "; remove some)");
  }
  for (size_t i = 0; i < lights.size(); ++i) {
    const float length = glm::length(lights[i].direction);
    if (!(std::abs(length - 1.0f) <= 1e-3f)) {
      throw UsageError("light " + std::to_string(i) + " has a direction of length " +
                       std::to_string(length) + " (expected unit length; normalise it)");
    }
    if (!(lights[i].intensity >= 0.0f)) {
      throw UsageError("light " + std::to_string(i) + " has intensity " +
                       std::to_string(lights[i].intensity) + " (expected 0 or more)");
    }
  }
  if (!(ambient >= 0.0f && diffuse >= 0.0f && specular >= 0.0f && shininess >= 0.0f)) {
    throw UsageError("lighting coefficients ambient " + std::to_string(ambient) + ", diffuse " +
                     std::to_string(diffuse) + ", specular " + std::to_string(specular) +
                     ", shininess " + std::to_string(shininess) + " (expected all 0 or more)");
  }
  if (!(depthCue >= 0.0f && depthCue <= 1.0f)) {
    throw UsageError("--depth-cue " + std::to_string(depthCue) +
                     " is outside [0, 1] (expected 0 for "
                     "none up to 1 for black at the far end)");
  }
}

}  // namespace octvol
