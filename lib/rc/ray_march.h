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
#if defined(__SSE2__)
#include <emmintrin.h>
#endif

#include "lib/blocks/brick_cache.h"
#include "lib/shade/classifier.h"
#include "lib/shade/frame_shading.h"
#include "lib/shade/label_classifier.h"
#include "lib/view/camera.h"
#include "lib/view/clip_planes.h"

namespace octvol {

// Reads one pinned padded brick of voxel type T. Positions passed to cell() must lie
// in the brick's half-open box [origin - 0.5, origin + B - 0.5).
template <class T>
struct BrickSampler {
  const T* values = nullptr;
  const uint64_t* transparent = nullptr;  // null: no cell known to be transparent
  const uint64_t* inRegion = nullptr;     // per cell: its region is all transparent
  const std::atomic<const int16_t*>* tiles = nullptr;
  const BrickCache::Pin* pin = nullptr;  // makes gradient tiles on first use
  const GradientTiling* tiling = nullptr;
  glm::ivec3 cellOrigin{0};  // volume index of the low corner of cell 0
  size_t vsy = 0, vsz = 0, gsy = 0, gsz = 0;
  float gradientUnit = 1;

  BrickSampler(const BrickCache::Pin& p, const BrickCache& cache)
      : pin(&p), tiling(&cache.tiling()), gradientUnit(cache.gradientUnit()) {
    const PaddedBrick& b = p.brick();
    values = static_cast<const T*>(b.values);
    transparent = b.transparent;
    inRegion = b.cellInTransparentRegion;
    tiles = b.tiles;
    cellOrigin = b.origin - 1;
    vsy = size_t(b.valueStride());
    vsz = vsy * vsy;
    gsy = size_t(b.cellStride());
    gsz = gsy * gsy;
  }

  struct Cell {
    glm::ivec3 l;  // the low corner, in cells (0 .. B on each axis)
    size_t v;      // the low corner in the values (stride vsy)
    glm::vec3 t;   // offsets inside the cell
  };
  [[gnu::always_inline]] Cell cell(const glm::vec3& p) const {
    const glm::vec3 fl = glm::floor(p);
    const glm::ivec3 l = glm::ivec3(fl) - cellOrigin;
    // Values carry one voxel more of apron on each side than cells.
    const size_t v = size_t(l.z + 1) * vsz + size_t(l.y + 1) * vsy + size_t(l.x + 1);
    return {l, v, p - fl};
  }
  [[gnu::always_inline]] bool transparentCell(const Cell& c) const {
    if (!transparent) return false;
    const size_t g = size_t(c.l.z) * gsz + size_t(c.l.y) * gsy + size_t(c.l.x);
    return transparent[g >> 6] >> (g & 63) & 1;
  }
  // With transparentCell(c): whether every cell of c's region is transparent too.
  [[gnu::always_inline]] bool transparentRegion(const Cell& c) const {
    const size_t g = size_t(c.l.z) * gsz + size_t(c.l.y) * gsy + size_t(c.l.x);
    return inRegion[g >> 6] >> (g & 63) & 1;
  }
  // The low corner of c's region, in volume positions (cell l spans positions
  // [cellOrigin + l, cellOrigin + l + 1) on each axis).
  [[gnu::always_inline]] glm::vec3 regionLo(const Cell& c) const {
    constexpr int K = PaddedBrick::kRegionCells;
    return glm::vec3(cellOrigin + c.l / K * K);
  }
  // The value of the corner nearest the sample (the upper one at a tie): a label
  // map's id there.
  [[gnu::always_inline]] float nearest(const Cell& c) const {
    const size_t off =
        (c.t.z >= 0.5f ? vsz : 0) + (c.t.y >= 0.5f ? vsy : 0) + (c.t.x >= 0.5f ? 1 : 0);
    return float(values[c.v + off]);
  }
  // Trilinear blend of the corners' values: x first, then y, then z.
  [[gnu::always_inline]] float value(const Cell& c) const {
    auto lerp = [](float a, float b, float w) { return a + w * (b - a); };
    const T* d = values + c.v;
    auto v = [&](size_t off) { return float(d[off]); };
    const size_t y = vsy, z = vsz;
    const float v0 = lerp(lerp(v(0), v(1), c.t.x), lerp(v(y), v(y + 1), c.t.x), c.t.y);
    const float v1 = lerp(lerp(v(z), v(z + 1), c.t.x), lerp(v(z + y), v(z + y + 1), c.t.x), c.t.y);
    return lerp(v0, v1, c.t.z);
  }
  // The same blend of the corners' gradients, in value per voxel. A cell's corners
  // all lie in its gradient tile.
  [[gnu::always_inline]] glm::vec3 gradient(const Cell& c) const {
    const GradientTiling& g = *tiling;
    const uint8_t tx = g.tileOf[size_t(c.l.x)], ty = g.tileOf[size_t(c.l.y)],
                  tz = g.tileOf[size_t(c.l.z)];
    const uint32_t index = (uint32_t(tz) * uint32_t(g.perAxis) + ty) * uint32_t(g.perAxis) + tx;
    const int16_t* tile = tiles[index].load(std::memory_order_acquire);
    if (!tile) tile = pin->gradientTile(index);  // the first visible sample in it
    const size_t sy = size_t(g.voxels[tx]), sz = sy * size_t(g.voxels[ty]);
    const int16_t* d = tile + (size_t(g.localOf[size_t(c.l.z)]) * sz +
                               size_t(g.localOf[size_t(c.l.y)]) * sy + g.localOf[size_t(c.l.x)]) *
                                  3;
#if defined(__SSE2__)
    // The three components of a corner in one vector (the fourth lane reads the next
    // voxel's x, or the tile's padding, and is dropped): the same a + w (b - a) in
    // each lane as the scalar blend below, so the same bits.
    auto q = [&](size_t off) {
      const __m128i v = _mm_loadl_epi64(reinterpret_cast<const __m128i*>(d + off * 3));
      return _mm_cvtepi32_ps(_mm_srai_epi32(_mm_unpacklo_epi16(v, v), 16));
    };
    auto lerp = [](__m128 a, __m128 b, __m128 w) {
      return _mm_add_ps(a, _mm_mul_ps(w, _mm_sub_ps(b, a)));
    };
    const __m128 wx = _mm_set1_ps(c.t.x), wy = _mm_set1_ps(c.t.y), wz = _mm_set1_ps(c.t.z);
    const __m128 g0 = lerp(lerp(q(0), q(1), wx), lerp(q(sy), q(sy + 1), wx), wy);
    const __m128 g1 = lerp(lerp(q(sz), q(sz + 1), wx), lerp(q(sz + sy), q(sz + sy + 1), wx), wy);
    alignas(16) float out[4];
    _mm_store_ps(out, _mm_mul_ps(lerp(g0, g1, wz), _mm_set1_ps(gradientUnit)));
    return glm::vec3(out[0], out[1], out[2]);
#else
    auto lerp = [](const glm::vec3& a, const glm::vec3& b, float w) { return a + w * (b - a); };
    auto q = [&](size_t off) {
      const int16_t* e = d + off * 3;
      return glm::vec3(float(e[0]), float(e[1]), float(e[2]));
    };
    const glm::vec3 g0 = lerp(lerp(q(0), q(1), c.t.x), lerp(q(sy), q(sy + 1), c.t.x), c.t.y);
    const glm::vec3 g1 =
        lerp(lerp(q(sz), q(sz + 1), c.t.x), lerp(q(sz + sy), q(sz + sy + 1), c.t.x), c.t.y);
    return lerp(g0, g1, c.t.z) * gradientUnit;
#endif
  }
};

// Skipping transparent regions along a ray of step `dir`: how many steps after the
// sample at `p` surely lie in the box [lo, lo + K) that holds p. Exact arithmetic
// would allow every step before the exit; a margin of half a step plus 0.01 voxel
// keeps the float positions of the samples skipped inside.
struct RaySkip {
  RaySkip() = default;
  explicit RaySkip(const glm::vec3& dir) {
    for (int a = 0; a < 3; ++a) inverse[a] = dir[a] != 0.0f ? 1.0f / dir[a] : 0.0f;
    margin = 0.5f + 0.01f / glm::length(dir);
  }
  [[gnu::always_inline]] int32_t stepsInside(const glm::vec3& p, const glm::vec3& lo) const {
    constexpr float K = float(PaddedBrick::kRegionCells);
    float t = 1e30f;
    for (int a = 0; a < 3; ++a) {
      if (inverse[a] > 0.0f) t = std::min(t, (lo[a] + K - p[a]) * inverse[a]);
      if (inverse[a] < 0.0f) t = std::min(t, (lo[a] - p[a]) * inverse[a]);
    }
    return int32_t(std::max(t - margin, 0.0f));
  }
  glm::vec3 inverse{0.0f};
  float margin = 1e30f;  // default-made: never skip
};

// Everything fixed for one frame that the sample loop reads.
struct FrameContext {
  const ViewGrid* grid = nullptr;
  const Classifier* classify = nullptr;
  const FrameShading* shading = nullptr;    // null: classify only
  const RayClip* clip = nullptr;            // null: no clipping planes
  const LabelClassifier* labels = nullptr;  // a label map: classify by nearest id instead
  bool mip = false;
  float opaque =
      2.0f;  // a ray stops once its opacity reaches this (above 1: never; renderer.cpp's kOpaque)

  // Skipping transparent regions along a parallel grid's rays (a perspective ray
  // makes its own RaySkip per ray).
  void prepareSkips() { skip = RaySkip(grid->ez); }
  RaySkip skip;
};

// A pixel being composited front to back (premultiplied colour). For MIP, `a` holds
// the running maximum value and `r` whether any sample was taken.
struct PixelAccum {
  float r = 0, g = 0, b = 0, a = 0;
};

// Takes samples k0..k1 of pixel (i, j) from `f` and composites them into px.
// Returns the number of samples taken.
// Always inlined (as everything it calls per sample): GCC's inliner otherwise leaves
// the per-sample calls out of line once the tile loop around it grows (20% slower).
template <class Sampler>
[[gnu::always_inline]] inline uint32_t march(const FrameContext& ctx, const Sampler& f, int32_t i,
                                             int32_t j, int32_t k0, int32_t k1, PixelAccum& px) {
  const ViewGrid& g = *ctx.grid;
  const GridRay ray = g.ray(i, j);
  if (ctx.clip) ctx.clip->narrow(ray, k0, k1);
  const glm::vec3 origin = ray.origin, dir = ray.dir;
  uint32_t taken = 0;
  if (ctx.mip) {
    for (int32_t k = k0; k <= k1; ++k) {
      const float value = f.value(f.cell(origin + float(k) * dir));
      if (px.r == 0 || value > px.a) px.a = value;
      px.r = 1;
      ++taken;
    }
    return taken;
  }
  const float depthScale = 1.0f / float(g.kFar - g.kNear);
  const RaySkip skip = g.perspective ? RaySkip(dir) : ctx.skip;
  int32_t clear = 0;  // transparent samples in a row
  for (int32_t k = k0; k <= k1; ++k) {
    if (px.a >= ctx.opaque) break;
    const glm::vec3 p = origin + float(k) * dir;
    const auto cell = f.cell(p);
    ++taken;
    // A cell known to be transparent gives alpha 0 whatever the weights: skipping
    // it changes no pixel (the reference, which has no such flags, takes it). In a
    // region of such cells, so do the samples after it up to the region's far side;
    // a ray looks for one only from its second transparent sample in a row (a surface
    // ray's short gaps cost more to measure than they save).
    if (f.transparentCell(cell)) {
      if (++clear >= 2 && f.transparentRegion(cell)) {
        k += skip.stepsInside(p, f.regionLo(cell));
        clear = 0;
      }
      continue;
    }
    clear = 0;
    float alpha;
    glm::vec3 rgb;
    if (ctx.labels) {
      const glm::vec4& c = ctx.labels->at(f.nearest(cell));
      alpha = c.a;
      if (alpha <= 0.0f) continue;
      rgb = glm::vec3(c);
    } else {
      Classifier::Lookup at;
      if (!ctx.classify->locate(f.value(cell), at)) continue;
      alpha = ctx.classify->alpha(at);
      if (alpha <= 0.0f) continue;  // transparent: no colour, no gradient needed
      rgb = ctx.classify->colour(at);
    }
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
