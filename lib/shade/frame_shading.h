// The Phong model of lighting.h prepared for one frame: lights moved into gradient
// space, half vectors normalised once, x^shininess from a table. One definition for
// every path, so the same gradient shades to the same bits wherever it is taken.
#pragma once

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>
#include <vector>

#include "lib/shade/lighting.h"

namespace octvol {

// Per-frame constants of the Phong model of lib/shade/lighting.h, with the
// half vectors normalised once and x^shininess read from a table: the same formula
// as shade(), evaluated faster, and the same for every path.
class FrameShading {
 public:
  // `viewFromGradient` takes a volume-space gradient to view space; it is a
  // rotation times diag(1 / spacing), so lights are moved into gradient space once
  // and a sample needs only the gradient's length in world units.
  FrameShading(const Lighting& lighting, const glm::vec3& towardsViewer,
               const glm::mat3& viewFromGradient, const glm::vec3& inverseSpacing);
  // Always inlined: it runs once per visible sample, inside the march loop.
  [[gnu::always_inline]] glm::vec3 apply(const glm::vec3& rgb, const glm::vec3& gradient,
                                         float depth) const {
    const float cue = 1.0f - depthCue_ * depth;
    const glm::vec3 world = gradient * inverseSpacing_;
    const float len2 = glm::dot(world, world);
    // Flat, or NaN next to a NaN voxel, or overflowing: no normal (as in shade()).
    if (!(len2 >= 1e-12f && std::isfinite(len2))) return rgb * ((ambient_ + diffuse_) * cue);
    const float inv = 1.0f / std::sqrt(len2);
    float d = 0, sp = 0;
    for (int i = 0; i < count_; ++i) {
      d += intensity_[i] * std::abs(glm::dot(gradient, light_[i]) * inv);
      if (hasHalf_[i]) sp += intensity_[i] * power(std::abs(glm::dot(gradient, half_[i]) * inv));
    }
    return (rgb * (ambient_ + diffuse_ * d) + glm::vec3(specular_ * sp)) * cue;
  }

 private:
  static constexpr int kPowerEntries = 2048;
  [[gnu::always_inline]] float power(float x) const {
    if (!(x > 0.0f)) return powerTable_[0];  // also NaN, from dot products that overflowed
    const float f = std::min(x, 1.0f) * float(kPowerEntries);
    const int i = std::min(int(f), kPowerEntries - 1);
    return powerTable_[size_t(i)] +
           (f - float(i)) * (powerTable_[size_t(i) + 1] - powerTable_[size_t(i)]);
  }
  int count_ = 0;
  glm::vec3 light_[4], half_[4];  // in gradient space: M^T L, M^T H
  float intensity_[4] = {};
  bool hasHalf_[4] = {};
  glm::vec3 inverseSpacing_{1.0f};
  float ambient_ = 0, diffuse_ = 0, specular_ = 0, depthCue_ = 0;
  std::vector<float> powerTable_;
};

}  // namespace octvol
