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
#include <glm/common.hpp>
#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>
#include <type_traits>
#include <vector>

#include "lib/rc/block_cache.h"
#include "lib/shade/lighting.h"
#include "lib/shade/transfer_function.h"
#include "lib/view/camera.h"

namespace octvol {

// Classification for one view: a lookup table over the transfer function's
// support, alpha corrected for the step (1 - (1 - a)^step).
class Classifier {
 public:
  Classifier(const TransferFunction& tf, double step, int entries = 1024);

  // Where v falls in the table; false outside the support (alpha 0 there).
  struct Lookup {
    int i;
    float t;
  };
  bool locate(float v, Lookup& at) const {
    const float x = (v - lo_) * scale_;
    if (!(x >= 0.0f) || x > last_) return false;
    at.i = std::min(int(x), int(last_) - 1);
    at.t = x - float(at.i);
    return true;
  }
  // Alpha for one step, from a table of its own (4 bytes an entry), so that
  // transparent samples never touch the colours.
  float alpha(const Lookup& at) const {
    const float a = alpha_[size_t(at.i)], b = alpha_[size_t(at.i) + 1];
    return a + at.t * (b - a);
  }
  glm::vec3 colour(const Lookup& at) const {
    const glm::vec3& a = rgb_[size_t(at.i)];
    const glm::vec3& b = rgb_[size_t(at.i) + 1];
    return a + at.t * (b - a);
  }

  // The table itself, for a renderer that classifies elsewhere (TM's shader): entry
  // x = (v - lo()) * scale() is visible for 0 <= x <= last(); last() < 0 means nothing is.
  float lo() const { return lo_; }
  float scale() const { return scale_; }
  float last() const { return last_; }
  const std::vector<float>& alphaTable() const { return alpha_; }
  const std::vector<glm::vec3>& colourTable() const { return rgb_; }

 private:
  float lo_ = 0, scale_ = 0, last_ = 0;
  std::vector<float> alpha_;
  std::vector<glm::vec3> rgb_;
};

// The cell holding p in a block's arrays: its low corner's index and the strides to
// the other 7 (the apron holds clamped voxels, so all 8 are inside), and p's offsets
// inside the cell. Both fetches give the same weights and corner data for the same p.
struct BlockCell {
  size_t base, sy, sz;
  glm::vec3 t;
  size_t corner(int n) const { return base + size_t(n & 1) + (n & 2 ? sy : 0) + (n & 4 ? sz : 0); }
  size_t low() const { return base; }
};

struct BlockFetch {
  const VoxelArrays* a;
  BlockCell cell(const glm::vec3& p) const {
    const glm::vec3 fl = glm::floor(p);
    const glm::ivec3 l = glm::ivec3(fl) - a->origin;
    const size_t sy = size_t(a->dims.x), sz = sy * size_t(a->dims.y);
    return {size_t(l.z) * sz + size_t(l.y) * sy + size_t(l.x), sy, sz, p - fl};
  }
};

// The same for the whole volume, with each corner clamped to it.
struct VolumeCell {
  size_t x[2], y[2], z[2];
  glm::vec3 t;
  size_t corner(int n) const { return z[n >> 2 & 1] + y[n >> 1 & 1] + x[n & 1]; }
};

struct VolumeFetch {
  const VoxelArrays* a;
  VolumeCell cell(const glm::vec3& p) const {
    const glm::vec3 fl = glm::floor(p);
    const glm::ivec3 c(fl);
    const glm::ivec3 hi = a->dims - 1;
    const glm::ivec3 c0 = glm::clamp(c, glm::ivec3(0), hi),
                     c1 = glm::clamp(c + 1, glm::ivec3(0), hi);
    const size_t sy = size_t(a->dims.x), sz = sy * size_t(a->dims.y);
    return {{size_t(c0.x), size_t(c1.x)},
            {size_t(c0.y) * sy, size_t(c1.y) * sy},
            {size_t(c0.z) * sz, size_t(c1.z) * sz},
            p - fl};
  }
};

// Trilinear blend of the corners' values, then (only when asked) of their
// gradients, with the same weights; x first, then y, then z.
template <class Cell>
inline float trilinearValue(const VoxelSample* d, const Cell& c) {
  auto lerp = [](float a, float b, float w) { return a + w * (b - a); };
  auto v = [&](int n) { return d[c.corner(n)].value; };
  const float v0 = lerp(lerp(v(0), v(1), c.t.x), lerp(v(2), v(3), c.t.x), c.t.y);
  const float v1 = lerp(lerp(v(4), v(5), c.t.x), lerp(v(6), v(7), c.t.x), c.t.y);
  return lerp(v0, v1, c.t.z);
}

template <class Cell>
inline glm::vec3 trilinearGradient(const VoxelSample* d, const Cell& c) {
  auto lerp = [](const glm::vec3& a, const glm::vec3& b, float w) { return a + w * (b - a); };
  auto g = [&](int n) { return d[c.corner(n)].gradient; };
  const glm::vec3 g0 = lerp(lerp(g(0), g(1), c.t.x), lerp(g(2), g(3), c.t.x), c.t.y);
  const glm::vec3 g1 = lerp(lerp(g(4), g(5), c.t.x), lerp(g(6), g(7), c.t.x), c.t.y);
  return lerp(g0, g1, c.t.z);
}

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
  glm::vec3 apply(const glm::vec3& rgb, const glm::vec3& gradient, float depth) const {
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
  float power(float x) const {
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

// Everything fixed for one frame that the sample loop reads.
struct FrameContext {
  const ViewGrid* grid = nullptr;
  const Classifier* classify = nullptr;
  const FrameShading* shading = nullptr;  // null: classify only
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
  const glm::vec3 origin = g.rayOrigin(i, j);
  uint32_t taken = 0;
  if (ctx.mip) {
    for (int32_t k = k0; k <= k1; ++k) {
      const float value = trilinearValue(f.a->voxels, f.cell(origin + float(k) * g.ez));
      if (px.r == 0 || value > px.a) px.a = value;
      px.r = 1;
      ++taken;
    }
    return taken;
  }
  const float depthScale = 1.0f / float(g.kFar - g.kNear);
  for (int32_t k = k0; k <= k1; ++k) {
    if (px.a >= ctx.opaque) break;
    const auto cell = f.cell(origin + float(k) * g.ez);
    ++taken;
    // A cell known to be transparent gives alpha 0 whatever the weights: skipping
    // it changes no pixel (the reference, which has no such flags, takes it).
    if constexpr (std::is_same_v<Fetch, BlockFetch>)
      if (f.a->transparentCell[cell.low()]) continue;
    Classifier::Lookup at;
    if (!ctx.classify->locate(trilinearValue(f.a->voxels, cell), at)) continue;
    const float alpha = ctx.classify->alpha(at);
    if (alpha <= 0.0f) continue;  // transparent: no colour, no gradient needed
    glm::vec3 rgb = ctx.classify->colour(at);
    if (ctx.shading)
      rgb = ctx.shading->apply(rgb, trilinearGradient(f.a->voxels, cell),
                               float(k - g.kNear) * depthScale);
    const float w = (1.0f - px.a) * alpha;
    px.r += w * rgb.r;
    px.g += w * rgb.g;
    px.b += w * rgb.b;
    px.a += w;
  }
  return taken;
}

}  // namespace octvol
