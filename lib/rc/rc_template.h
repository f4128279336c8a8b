// Which samples of the view grid fall in a block: by template (paper Section 3.3) or
// by ray/box intersection (the brute-force twin).
//
// A block of edge s has the same shape in view space wherever it sits, so one
// template per size lists, for each pixel of a rectangle, the interval of sample
// indices k inside the block. Blocks differ by a displacement in grid units whose
// fractional part (within +-0.5 pixel and +-0.5 step) shifts which samples they
// hold; the template is therefore built on the *extended* sample block, grown per
// axis by half the grid's cell extent (0.5 (|ex| + |ey| + |ez|) in volume units, a
// little more for float rounding), which holds the block at every such shift. Pasting
// translates the template by the integer displacement and trims each interval with
// the exact in-box test, so both paths end with exactly the samples whose positions
// lie in the block's half-open box: none is taken twice at a shared face, none lost.
// The depth offset needs no growth of the box: it moves samples along the ray only,
// so each interval is widened by half a step at both ends instead (a template's
// pixel rectangle then does not depend on the step, however long).
//
// Size. A template covers only the part of its rectangle that some block of its
// size shows in the image (the frame passes that window), so it never holds more
// than the image shows of it; a frame where even that would exceed the image's
// pixel count (blocks larger than the image, at high zoom) builds no template for
// that size, and its blocks intersect rays directly, taking the same samples.
//
// Pixels near the template's rim are hit by some offsets and missed by others; a
// block that misses such a pixel would have its whole pasted interval scanned by the
// trim. The template therefore marks the pixels hit at every offset (those whose ray
// meets the block shrunk by the same margin) as certain; elsewhere pasting falls back
// to one ray/box intersection. For small blocks at low zoom most of the footprint is
// rim, which is why templates gain little there on current CPUs.
#pragma once

#include <cstdint>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <optional>
#include <span>
#include <vector>

#include "format/layout.h"
#include "lib/blocks/clip_box.h"
#include "lib/rc/ray_box.h"
#include "lib/view/camera.h"

namespace octvol {

class RcTemplate {
 public:
  struct Entry {
    KInterval span;        // samples of the extended block along this pixel's ray
    bool certain = false;  // the block is hit here whatever its offset
  };
  // The template of blocks of edge 2^log2Size, over the pixels of `window` (relative
  // to the block's integer displacement) that lie in fullRect(grid, log2Size).
  RcTemplate(const ViewGrid& grid, int log2Size, const PixelRect& window);
  // Every pixel any offset of such a block may cover, relative to its displacement,
  // clamped to +-kFarPixel (so a huge zoom gives a huge rectangle, not an overflow).
  static PixelRect fullRect(const ViewGrid& grid, int log2Size);
  // Entries a template over `window` would hold (64-bit: windows may be huge).
  static uint64_t entries(const PixelRect& window);
  int log2Size() const { return log2_; }
  // Pixel rectangle relative to the block's integer displacement.
  const PixelRect& rect() const { return rect_; }
  // Memory held by the entries (the paper's template storage).
  size_t bytes() const { return entries_.size() * sizeof(Entry); }
  const Entry& at(int ti, int tj) const {
    return entries_[size_t(tj - rect_.lo.y) * size_t(rect_.hi.x - rect_.lo.x + 1) +
                    size_t(ti - rect_.lo.x)];
  }

 private:
  int log2_;
  PixelRect rect_;
  std::vector<Entry> entries_;
};

// The integer grid displacement (pixel i, pixel j, sample k) of a block's box corner;
// nullopt where it lies beyond +-kFarPixel on some axis (a template cannot be
// placed there: such a block is intersected directly).
std::optional<glm::ivec3> placeBlock(const ViewGrid& grid, const format::BlockRecord& b);

}  // namespace octvol
