// The Phong model of lighting.h prepared for one frame: lights moved into gradient
// space, half vectors normalised once, x^shininess from a table, and by default the
// highlights read from a table over the sphere of normals. One definition for every
// path, so the same gradient shades to the same bits wherever it is taken.
//
// Design: the specular sum, sum_i I_i |N.H_i|^shininess, depends only on the
// normal's direction and costs four dot products and four power-table reads per
// sample, so by default a frame tabulates it over the sphere once and a sample reads
// it back, as VolPack and VTK shade (their tables are read nearest-entry; this one
// bilinearly). The diffuse sum stays exact: |N.L| has a crease along N.L = 0 that a
// bilinear table rounds off by up to half a cell times its slope (measured 7e-3 of
// the lit colour with 128 x 128 nodes, for 4% more speed), while the highlight is
// smooth (its crease, at N.H = 0, is flat for shininess > 1), so the table's error
// there is second order in the cell size. The table is an octahedral map over view
// space, so the highlights of lights near the viewer fall near its pole, where the
// map is finest: a direction divided by its L1 norm lies on the octahedron
// |x|+|y|+|z| = 1, and (x, y) on it is a point of the diamond |x|+|y| <= 1 for the
// upper half. The lighting is two-sided, so a normal with z < 0 is turned over onto
// the upper half. Nodes sit on a square grid over [-1, 1]^2 with an odd count per
// side, so the map's creases (x = 0, y = 0) are grid lines and no cell straddles
// one; the nodes just outside the diamond hold the map continued below the equator
// (z = 1 - |x| - |y| < 0), so cells across the equator interpolate the sphere's
// values smoothly and the fold needs no border of copies. The error the table adds
// is measured in tests/shade/frame_shading_test.cpp (at most 2.6e-4 of the lit
// colour with the paper's lights). The exact evaluation stays behind a flag.
#pragma once

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>
#include <optional>
#include <vector>

#include "lib/shade/lighting.h"

namespace octvol {

// How FrameShading evaluates the two sums of the Phong model per sample.
enum class ShadingEvaluation {
  kTable,  // highlights read from the frame's table over normals (the default)
  kExact,  // everything computed from the sample's normal
};

// Per-frame constants of the Phong model of lib/shade/lighting.h, with the
// half vectors normalised once and x^shininess read from a table: the same formula
// as shade(), evaluated faster, and the same for every path. Owns its tables; the
// object is built once per frame and read by every thread.
class FrameShading {
 public:
  // `viewFromGradient` takes a volume-space gradient to view space; it is a
  // rotation times `worldFromGradient` (the inverse transpose of the index-to-world
  // map: diag(1 / spacing) for axis-aligned data), so lights are moved into gradient
  // space once and a sample needs only the gradient's length in world units, which
  // `worldFromGradient` gives (by three products where it is diagonal). kTable builds
  // the frame's table of highlights here (in parallel, a fraction of a millisecond).
  FrameShading(const Lighting& lighting, const glm::vec3& towardsViewer,
               const glm::mat3& viewFromGradient, const glm::mat3& worldFromGradient,
               ShadingEvaluation evaluation = ShadingEvaluation::kTable);
  // Always inlined: it runs once per visible sample, inside the march loop.
  [[gnu::always_inline]] glm::vec3 apply(const glm::vec3& rgb, const glm::vec3& gradient,
                                         float depth) const {
    const float cue = 1.0f - depthCue_ * depth;
    const glm::vec3 world =
        worldFromGradient_ ? *worldFromGradient_ * gradient : gradient * inverseSpacing_;
    const float len2 = glm::dot(world, world);
    // Flat, or NaN next to a NaN voxel, or overflowing: no normal (as in shade()).
    if (!(len2 >= 1e-12f && std::isfinite(len2))) return rgb * ((ambient_ + diffuse_) * cue);
    const float inv = 1.0f / std::sqrt(len2);
    float d = 0, sp = 0;
    for (int i = 0; i < count_; ++i)
      d += intensity_[i] * std::abs(glm::dot(gradient, light_[i]) * inv);
    if (table_.empty()) {
      for (int i = 0; i < count_; ++i)
        if (hasHalf_[i]) sp += intensity_[i] * power(std::abs(glm::dot(gradient, half_[i]) * inv));
    } else {
      sp = lookUp(viewFromGradient_ * gradient);
    }
    return (rgb * (ambient_ + diffuse_ * d) + glm::vec3(specular_ * sp)) * cue;
  }
  ShadingEvaluation evaluation() const {
    return table_.empty() ? ShadingEvaluation::kExact : ShadingEvaluation::kTable;
  }

  // Nodes per side of the table of highlights (odd: a node line on each crease), and
  // its bytes.
  static constexpr int kTableSize = 129;
  static constexpr size_t kTableBytes = size_t(kTableSize) * kTableSize * sizeof(float);

 private:
  static constexpr int kPowerEntries = 2048;
  [[gnu::always_inline]] float power(float x) const {
    if (!(x > 0.0f)) return powerTable_[0];  // also NaN, from dot products that overflowed
    const float f = std::min(x, 1.0f) * float(kPowerEntries);
    const int i = std::min(int(f), kPowerEntries - 1);
    return powerTable_[size_t(i)] +
           (f - float(i)) * (powerTable_[size_t(i) + 1] - powerTable_[size_t(i)]);
  }
  // The specular sum at the view-space normal direction `view` (finite, not zero),
  // read bilinearly from the table.
  [[gnu::always_inline]] float lookUp(const glm::vec3& view) const {
    constexpr int n = kTableSize;
    constexpr float scale = 0.5f * float(n - 1), last = float(n - 1);
    // Onto the octahedron, the lower half turned over (the sign of z flips the
    // normal), then onto the node grid [0, n - 1]^2 (clamped, as rounding may step
    // a hair outside).
    const float l1 = std::abs(view.x) + std::abs(view.y) + std::abs(view.z);
    const float s = (view.z < 0.0f ? -scale : scale) / l1;
    const float fu = std::clamp(view.x * s + scale, 0.0f, last);
    const float fv = std::clamp(view.y * s + scale, 0.0f, last);
    const int iu = std::min(int(fu), n - 2), iv = std::min(int(fv), n - 2);
    const float tu = fu - float(iu), tv = fv - float(iv);
    const float* e = &table_[size_t(iv) * n + size_t(iu)];
    const float a = e[0] + tu * (e[1] - e[0]), b = e[n] + tu * (e[n + 1] - e[n]);
    return a + tv * (b - a);
  }
  // Fills table_ from the unit half vectors in view space.
  void buildTable(const glm::vec3* viewHalf);

  int count_ = 0;
  glm::vec3 light_[4], half_[4];  // in gradient space: M^T L, M^T H
  float intensity_[4] = {};
  bool hasHalf_[4] = {};
  glm::vec3 inverseSpacing_{1.0f};              // a diagonal worldFromGradient
  std::optional<glm::mat3> worldFromGradient_;  // any other (oblique or permuted data)
  glm::mat3 viewFromGradient_{1.0f};
  float ambient_ = 0, diffuse_ = 0, specular_ = 0, depthCue_ = 0;
  std::vector<float> powerTable_;
  // kTable: the specular sum per node, row y, column x; empty for kExact.
  std::vector<float> table_;
};

}  // namespace octvol
