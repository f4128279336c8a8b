#include "lib/shade/frame_shading.h"

#include <tbb/blocked_range.h>
#include <tbb/parallel_for.h>

#include <glm/matrix.hpp>

namespace octvol {

FrameShading::FrameShading(const Lighting& l, const glm::vec3& towardsViewer,
                           const glm::mat3& viewFromGradient, const glm::mat3& worldFromGradient,
                           ShadingEvaluation evaluation)
    : viewFromGradient_(viewFromGradient),
      ambient_(l.ambient),
      diffuse_(l.diffuse),
      specular_(l.specular),
      depthCue_(l.depthCue) {
  const glm::mat3& w = worldFromGradient;
  if (w[0][1] == 0 && w[0][2] == 0 && w[1][0] == 0 && w[1][2] == 0 && w[2][0] == 0 && w[2][1] == 0)
    inverseSpacing_ = glm::vec3(w[0][0], w[1][1], w[2][2]);
  else
    worldFromGradient_ = w;
  // n . L with n = M g / |M g|: since M = R W (a rotation after worldFromGradient),
  // |M g| = |W g| and (M g) . L = g . (M^T L).
  const glm::mat3 mt = glm::transpose(viewFromGradient);
  count_ = int(std::min(l.lights.size(), Lighting::kMaxLights));
  glm::vec3 viewHalf[4];
  for (int i = 0; i < count_; ++i) {
    const glm::vec3 dir = l.lights[size_t(i)].direction;
    light_[i] = mt * dir;
    intensity_[i] = l.lights[size_t(i)].intensity;
    const glm::vec3 h = dir + towardsViewer;
    hasHalf_[i] = glm::dot(h, h) > 1e-12f;
    viewHalf[i] = hasHalf_[i] ? glm::normalize(h) : glm::vec3(0);
    half_[i] = mt * viewHalf[i];
  }
  powerTable_.resize(kPowerEntries + 1);
  for (int i = 0; i <= kPowerEntries; ++i)
    powerTable_[size_t(i)] = float(std::pow(double(i) / kPowerEntries, double(l.shininess)));
  if (evaluation == ShadingEvaluation::kTable) buildTable(viewHalf);
}

void FrameShading::buildTable(const glm::vec3* viewHalf) {
  // The table is indexed by the normal in view space, so the half vectors are taken
  // there, and the highlights of lights near the viewer lie near its pole.
  glm::vec3 half[4];
  float intensity[4];
  int count = 0;
  for (int i = 0; i < count_; ++i)
    if (hasHalf_[i]) {
      half[count] = viewHalf[i];
      intensity[count++] = intensity_[i];
    }
  constexpr int n = kTableSize;
  constexpr float scale = 0.5f * float(n - 1);
  // lookUp() reads the nodes of the cells that meet the diamond |x| + |y| <= 1: all
  // lie within two node steps of it (in L1). The others (the square's corners) stay 0.
  constexpr float reach = 1.0f + 2.0f / scale;
  table_.assign(size_t(n) * n, 0.0f);
  tbb::parallel_for(tbb::blocked_range<int>(0, n, 8), [&](const tbb::blocked_range<int>& rows) {
    for (int iv = rows.begin(); iv < rows.end(); ++iv) {
      const float y = float(iv) / scale - 1.0f;
      const float rest = reach - std::abs(y);  // |x| up to this is read
      const int first = std::max(0, int(std::floor((1.0f - rest) * scale)));
      const int end = std::min(n, int(std::ceil((1.0f + rest) * scale)) + 1);
      float* row = &table_[size_t(iv) * n];
      for (int iu = first; iu < end; ++iu) {
        // The inverse of lookUp()'s map, continued below the equator outside the
        // diamond (z < 0), where two-sided lighting reads the same values.
        const float x = float(iu) / scale - 1.0f;
        const glm::vec3 normal = glm::normalize(glm::vec3(x, y, 1.0f - std::abs(x) - std::abs(y)));
        float sp = 0;
        for (int i = 0; i < count; ++i)
          sp += intensity[i] * power(std::abs(glm::dot(normal, half[i])));
        row[iu] = sp;
      }
    }
  });
}

}  // namespace octvol
