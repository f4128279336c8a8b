#include "lib/rc/sample_grid.h"

#include <algorithm>
#include <glm/geometric.hpp>
#include <glm/matrix.hpp>

namespace octvol {

Classifier::Classifier(const TransferFunction& tf, double step, int entries) {
  if (!(tf.supportLo() <= tf.supportHi()) || entries < 2) {
    last_ = -1;  // nothing is ever visible
    return;
  }
  const double lo = tf.supportLo(), hi = tf.supportHi();
  const double span = hi > lo ? hi - lo : 1.0;
  const auto table = tf.table(lo, lo + span, entries);
  alpha_.resize(table.size());
  rgb_.resize(table.size());
  for (size_t i = 0; i < table.size(); ++i) {
    alpha_[i] = float(1.0 - std::pow(1.0 - double(std::clamp(table[i][3], 0.0f, 1.0f)), step));
    rgb_[i] = glm::vec3(table[i][0], table[i][1], table[i][2]);
  }
  lo_ = float(lo);
  scale_ = float(double(entries - 1) / span);
  last_ = float(entries - 1);
}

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
