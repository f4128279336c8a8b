// The only place octvol talks to OpenGL: an OSMesa context rendering offscreen into
// a float framebuffer, the slicing shaders, and texture residency under a budget.
//
// Residency: each block has a colour texture (classified, premultiplied RGBA, or its
// values for classification in the shader) and, once a shaded frame needs it, a
// gradient texture. Binding a block that is not resident uploads it, first evicting
// least-recently-used blocks until the budget holds it (a block bigger than the
// budget is still drawn, alone). Textures are deleted on eviction rather than reused,
// so an upload never waits for draws that still read the evicted texture.
//
// No GL type appears here, so nothing outside lib/tm/ includes GL headers.
#pragma once

#include <cstdint>
#include <glm/mat3x3.hpp>
#include <glm/vec3.hpp>
#include <memory>
#include <vector>

#include "lib/image/image.h"
#include "lib/shade/lighting.h"
#include "lib/tm/texture_format.h"

namespace octvol {

// Host data of one block's textures, x fastest. Colour: 4 channels of 8 or 16 bits,
// or one 32-bit float value (TextureFormat); gradient: 4 half floats (x, y, z, 0),
// scaled by the frame's gradientScale. Must stay valid while the block is drawn.
struct TextureSource {
  glm::ivec3 dims{0};
  const void* colour = nullptr;
  const uint16_t* gradient = nullptr;  // null: not available
  uint32_t generation = 0;             // a new generation replaces resident colour data
  glm::vec3 volumeLo{0};  // volume position of texel 0's low corner (perspective frames)
};

struct SliceUniforms {
  uint32_t width = 0, height = 0;
  glm::vec3 base{0}, ex{0}, ey{0}, ez{0};  // ViewGrid's, for the ownership test
  bool ownership = true;
  bool shading = false;
  Lighting lighting;
  glm::vec3 towardsViewer{0, 0, -1};
  glm::mat3 viewFromGradient{1.0f};  // texture gradient to view space
  float flatLimit = 0;               // |view gradient|^2 below this: no normal
  float kNear = 0, kFar = 1;
  // Clipping planes in volume coordinates (RayClip::volumePlanes()), at most 6: a
  // fragment is drawn where dot(xyz, p) + w >= 0 for each.
  std::vector<glm::vec4> clip;
  // A perspective frame: ray (i, j) of the raycaster's grid (ViewGrid::ray), as two
  // planes of 3 floats per pixel, rows from the top: every pixel's origin, then every
  // pixel's dir. Each fragment then reads its texture at
  // sample k = the polygon's plane of its pixel's ray, not where the polygon lies,
  // and always makes the ownership test. Null: a parallel frame.
  const std::vector<float>* rays = nullptr;
};

struct GlCounters {
  uint64_t binds = 0, uploads = 0, evictions = 0;
  double uploadSeconds = 0;
};

class GlBackend {
 public:
  // Creates the context (llvmpipe with `threads` rasterizer threads; 0: Mesa's
  // default). `nearestColour`: colour textures are read nearest-texel (a label map's
  // colours, never blended between labels), gradients still linearly. Throws
  // std::runtime_error when OSMesa or the shaders fail.
  GlBackend(TextureFormat format, uint64_t budgetBytes, int threads, bool nearestColour = false);
  ~GlBackend();

  // Makes this backend's context current, sizes and clears the framebuffer and sets
  // the per-frame uniforms. Every call after it, to read(), belongs to the frame.
  void beginFrame(const SliceUniforms& u);
  // For TextureFormat::kValue: the classification table, 4 floats (r, g, b, alpha
  // for one step) an entry, and Classifier's lo, scale and last (see lib/shade/classifier.h).
  void setClassification(const std::vector<float>& rgba, float lo, float scale, float last);
  // The frame's polygons: vertices of 6 floats (grid x, y, z; texture s, t, r) and
  // triangle-fan indices with 0xffffffff between polygons.
  void setGeometry(const std::vector<float>& vertices, const std::vector<uint32_t>& indices);
  // Draws indices [first, first + count) with block `id`'s textures, keeping only
  // samples in [boxLo, boxHi).
  void drawBlock(uint32_t id, const TextureSource& src, const glm::vec3& boxLo,
                 const glm::vec3& boxHi, uint32_t first, uint32_t count);
  // Waits for the GL to finish the frame.
  void finish();
  void read(Image& image);

  const GlCounters& counters() const;
  void resetCounters();
  uint64_t residentBytes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace octvol
