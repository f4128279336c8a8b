// The per-sample work every rendering path shares: fetch, classify, shade, composite.
//
// One definition, used by the templated, brute-force and reference paths alike, so
// that the same sample (i, j, k) gives the same bits whichever path took it. The
// only difference between paths is where corner data come from: a block's arrays
// (no clamping needed, the apron holds clamped voxels) or the whole volume's (with
// clamping), and both hold the same numbers.
#pragma once

#include <array>
#include <cmath>
#include <vector>

#include <glm/common.hpp>
#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>

#include "lib/rc/block_cache.h"
#include "lib/shade/lighting.h"
#include "lib/shade/transfer_function.h"
#include "lib/view/camera.h"

namespace octvol {

// Classification for one view: a lookup table over the transfer function's
// support, alpha corrected for the step (1 - (1 - a)^step).
class Classifier {
 public:
  Classifier(const TransferFunction& tf, double step, int entries = 4096);
  // rgb not premultiplied, alpha for one step; alpha 0 outside the support.
  std::array<float, 4> operator()(float v) const {
    const float x = (v - lo_) * scale_;
    if (!(x >= 0.0f) || x > last_) return {0, 0, 0, 0};
    const int i = std::min(int(x), int(last_) - 1);
    const float t = x - float(i);
    const std::array<float, 4>& a = table_[size_t(i)];
    const std::array<float, 4>& b = table_[size_t(i) + 1];
    return {a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1]), a[2] + t * (b[2] - a[2]),
            a[3] + t * (b[3] - a[3])};
  }

 private:
  float lo_ = 0, scale_ = 0, last_ = 0;
  std::vector<std::array<float, 4>> table_;
};

// Corner data from a block's arrays (indices are always inside).
struct BlockFetch {
  const VoxelArrays* a;
  size_t index(const glm::ivec3& c) const {
    const glm::ivec3 l = c - a->origin;
    return (size_t(l.z) * size_t(a->dims.y) + size_t(l.y)) * size_t(a->dims.x) + size_t(l.x);
  }
};

// Corner data from the whole volume (indices clamped to it).
struct VolumeFetch {
  const VoxelArrays* a;
  size_t index(glm::ivec3 c) const {
    c = glm::clamp(c, glm::ivec3(0), a->dims - 1);
    return (size_t(c.z) * size_t(a->dims.y) + size_t(c.y)) * size_t(a->dims.x) + size_t(c.x);
  }
};

// Trilinear value and gradient at p; x first, then y, then z.
template <class Fetch>
inline void interpolate(const Fetch& f, const glm::vec3& p, float& value, glm::vec3& gradient) {
  const glm::vec3 fl = glm::floor(p);
  const glm::ivec3 c(fl);
  const glm::vec3 t = p - fl;
  float v[8];
  glm::vec3 g[8];
  for (int n = 0; n < 8; ++n) {
    const size_t i = f.index(c + glm::ivec3(n & 1, n >> 1 & 1, n >> 2 & 1));
    v[n] = f.a->values[i];
    g[n] = f.a->gradients[i];
  }
  auto lerp = [](auto a, auto b, float w) { return a + w * (b - a); };
  const float v0 = lerp(lerp(v[0], v[1], t.x), lerp(v[2], v[3], t.x), t.y);
  const float v1 = lerp(lerp(v[4], v[5], t.x), lerp(v[6], v[7], t.x), t.y);
  value = lerp(v0, v1, t.z);
  const glm::vec3 g0 = lerp(lerp(g[0], g[1], t.x), lerp(g[2], g[3], t.x), t.y);
  const glm::vec3 g1 = lerp(lerp(g[4], g[5], t.x), lerp(g[6], g[7], t.x), t.y);
  gradient = lerp(g0, g1, t.z);
}

// Everything fixed for one frame that the sample loop reads.
struct FrameContext {
  const ViewGrid* grid = nullptr;
  const Classifier* classify = nullptr;
  const Lighting* lighting = nullptr;
  bool shading = true;
  bool mip = false;
  float opaque = 0.99f;  // a ray stops once its opacity reaches this (1 disables)
};

// A pixel being composited front to back (premultiplied colour). For MIP, `a` holds
// the running maximum value and `r` whether any sample was taken.
struct PixelAccum {
  float r = 0, g = 0, b = 0, a = 0;
};

// Takes samples k0..k1 of pixel (i, j) from `f` and composites them into px.
// Returns the number of samples taken.
template <class Fetch>
inline uint32_t march(const FrameContext& ctx, const Fetch& f, int32_t i, int32_t j, int32_t k0,
                      int32_t k1, PixelAccum& px) {
  const ViewGrid& g = *ctx.grid;
  uint32_t taken = 0;
  if (ctx.mip) {
    for (int32_t k = k0; k <= k1; ++k) {
      float value;
      glm::vec3 grad;
      interpolate(f, g.volumeFromGrid(i, j, k), value, grad);
      if (px.r == 0 || value > px.a) px.a = value;
      px.r = 1;
      ++taken;
    }
    return taken;
  }
  const float depthScale = 1.0f / float(g.kFar - g.kNear);
  for (int32_t k = k0; k <= k1; ++k) {
    if (px.a >= ctx.opaque) break;
    float value;
    glm::vec3 grad;
    interpolate(f, g.volumeFromGrid(i, j, k), value, grad);
    ++taken;
    const std::array<float, 4> c = (*ctx.classify)(value);
    if (c[3] <= 0.0f) continue;
    glm::vec3 rgb(c[0], c[1], c[2]);
    if (ctx.shading)
      rgb = shade(*ctx.lighting, rgb, g.viewFromVolumeGradient * grad, g.towardsViewer,
                  float(k - g.kNear) * depthScale);
    const float w = (1.0f - px.a) * c[3];
    px.r += w * rgb.r;
    px.g += w * rgb.g;
    px.b += w * rgb.b;
    px.a += w;
  }
  return taken;
}

}  // namespace octvol
