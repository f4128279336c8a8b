#include "lib/shade/frame_shading.h"

#include <glm/matrix.hpp>

namespace octvol {

FrameShading::FrameShading(const Lighting& l, const glm::vec3& towardsViewer,
                           const glm::mat3& viewFromGradient, const glm::vec3& inverseSpacing)
    : inverseSpacing_(inverseSpacing),
      ambient_(l.ambient),
      diffuse_(l.diffuse),
      specular_(l.specular),
      depthCue_(l.depthCue) {
  // n . L with n = M g / |M g|: since M = R diag(1/spacing), |M g| = |g / spacing|
  // and (M g) . L = g . (M^T L).
  const glm::mat3 mt = glm::transpose(viewFromGradient);
  count_ = int(std::min(l.lights.size(), Lighting::kMaxLights));
  for (int i = 0; i < count_; ++i) {
    const glm::vec3 dir = l.lights[size_t(i)].direction;
    light_[i] = mt * dir;
    intensity_[i] = l.lights[size_t(i)].intensity;
    const glm::vec3 h = dir + towardsViewer;
    hasHalf_[i] = glm::dot(h, h) > 1e-12f;
    half_[i] = hasHalf_[i] ? mt * glm::normalize(h) : glm::vec3(0);
  }
  powerTable_.resize(kPowerEntries + 1);
  for (int i = 0; i <= kPowerEntries; ++i)
    powerTable_[size_t(i)] = float(std::pow(double(i) / kPowerEntries, double(l.shininess)));
}

}  // namespace octvol
