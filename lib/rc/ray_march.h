// The per-sample work every raycasting path shares: fetch, classify, shade, composite.
//
// One definition, used by the templated, brute-force and reference paths alike, so
// that the same sample (i, j, k) gives the same bits whichever path took it. Every
// path reads corner data from the same padded bricks (brick_cache.h): the 8 corners
// of a sample's cell always lie in the brick that owns the sample, in the file's own
// voxel type, and a brick's gradients are quantized once per voxel.
#pragma once

#include <cmath>
#include <cstdint>
#include <glm/common.hpp>
#include <glm/vec3.hpp>

#include "lib/blocks/brick_cache.h"
#include "lib/shade/classifier.h"
#include "lib/shade/frame_shading.h"
#include "lib/view/camera.h"

namespace octvol {

// Reads one pinned padded brick of voxel type T. Positions passed to cell() must lie
// in the brick's half-open box [origin - 0.5, origin + B - 0.5).
template <class T>
struct BrickSampler {
  const T* values = nullptr;
  const uint64_t* transparent = nullptr;  // null: no cell known to be transparent
  const BrickCache::Pin* pin = nullptr;   // gives the gradients on first use
  mutable const int16_t* gradients = nullptr;
  glm::ivec3 cellOrigin{0};  // volume index of the low corner of cell 0
  size_t vsy = 0, vsz = 0, gsy = 0, gsz = 0;
  float gradientUnit = 1;

  BrickSampler(const BrickCache::Pin& p, float unit) : pin(&p), gradientUnit(unit) {
    const PaddedBrick& b = p.brick();
    values = static_cast<const T*>(b.values);
    transparent = b.transparent;
    cellOrigin = b.origin - 1;
    vsy = size_t(b.valueStride());
    vsz = vsy * vsy;
    gsy = size_t(b.cellStride());
    gsz = gsy * gsy;
  }

  struct Cell {
    size_t v, g;  // low corner in the values (stride vsy) and cells (stride gsy)
    glm::vec3 t;  // offsets inside the cell
  };
  Cell cell(const glm::vec3& p) const {
    const glm::vec3 fl = glm::floor(p);
    const glm::ivec3 l = glm::ivec3(fl) - cellOrigin;
    const size_t g = size_t(l.z) * gsz + size_t(l.y) * gsy + size_t(l.x);
    // Values carry one voxel more of apron on each side than cells.
    const size_t v = size_t(l.z + 1) * vsz + size_t(l.y + 1) * vsy + size_t(l.x + 1);
    return {v, g, p - fl};
  }
  bool transparentCell(const Cell& c) const {
    return transparent && (transparent[c.g >> 6] >> (c.g & 63) & 1);
  }
  // Trilinear blend of the corners' values: x first, then y, then z.
  float value(const Cell& c) const {
    auto lerp = [](float a, float b, float w) { return a + w * (b - a); };
    const T* d = values + c.v;
    auto v = [&](size_t off) { return float(d[off]); };
    const size_t y = vsy, z = vsz;
    const float v0 = lerp(lerp(v(0), v(1), c.t.x), lerp(v(y), v(y + 1), c.t.x), c.t.y);
    const float v1 = lerp(lerp(v(z), v(z + 1), c.t.x), lerp(v(z + y), v(z + y + 1), c.t.x), c.t.y);
    return lerp(v0, v1, c.t.z);
  }
  // The same blend of the corners' gradients, in value per voxel.
  glm::vec3 gradient(const Cell& c) const {
    if (!gradients) gradients = pin->gradients();
    auto lerp = [](const glm::vec3& a, const glm::vec3& b, float w) { return a + w * (b - a); };
    auto g = [&](size_t off) {
      const int16_t* q = gradients + (c.g + off) * 3;
      return glm::vec3(float(q[0]), float(q[1]), float(q[2]));
    };
    const size_t y = gsy, z = gsz;
    const glm::vec3 g0 = lerp(lerp(g(0), g(1), c.t.x), lerp(g(y), g(y + 1), c.t.x), c.t.y);
    const glm::vec3 g1 =
        lerp(lerp(g(z), g(z + 1), c.t.x), lerp(g(z + y), g(z + y + 1), c.t.x), c.t.y);
    return lerp(g0, g1, c.t.z) * gradientUnit;
  }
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
template <class Sampler>
inline uint32_t march(const FrameContext& ctx, const Sampler& f, int32_t i, int32_t j, int32_t k0,
                      int32_t k1, PixelAccum& px) {
  const ViewGrid& g = *ctx.grid;
  const glm::vec3 origin = g.rayOrigin(i, j);
  uint32_t taken = 0;
  if (ctx.mip) {
    for (int32_t k = k0; k <= k1; ++k) {
      const float value = f.value(f.cell(origin + float(k) * g.ez));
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
    if (f.transparentCell(cell)) continue;
    Classifier::Lookup at;
    if (!ctx.classify->locate(f.value(cell), at)) continue;
    const float alpha = ctx.classify->alpha(at);
    if (alpha <= 0.0f) continue;  // transparent: no colour, no gradient needed
    glm::vec3 rgb = ctx.classify->colour(at);
    if (ctx.shading)
      rgb = ctx.shading->apply(rgb, f.gradient(cell), float(k - g.kNear) * depthScale);
    const float w = (1.0f - px.a) * alpha;
    px.r += w * rgb.r;
    px.g += w * rgb.g;
    px.b += w * rgb.b;
    px.a += w;
  }
  return taken;
}

}  // namespace octvol
