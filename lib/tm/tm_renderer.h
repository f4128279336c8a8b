// octrender's texture mapper (paper Section 3.4): blocks sorted back to front, each
// drawn as the Z-plane polygons of its template (or of plane/box intersections) with
// its classified subvolume as a 3D texture, through OSMesa (no display needed).
//
// A frame: sort the blocks back to front by the view-dependent traversal; build one
// template per block size; paste each block's polygons; then for each block bind its
// texture (uploading it if it is not resident, evicting the least recently used
// ones past the texture-memory budget) and draw its polygons with premultiplied
// "over" blending. Differences from the paper, all measured by the tests:
//   - each texture holds the block's voxels and a border of its neighbours' (from
//     the block's padded brick, brick_cache.h), so linear filtering at a face sees what the
//     interior would: no seams;
//   - a fragment shader keeps only the samples inside the block's half-open box, so a
//     sample on a face shared by two blocks is drawn once (see zplane_template.h);
//   - the polygon planes are the raycaster's sample planes and fragments sit at pixel
//     centres, so TM samples the positions RC samples; what remains is
//     classification before interpolation (TM) against after (RC), and
//     TextureFormat::kValue removes that too (the shader classifies, see
//     texture_format.h).
//
// Threads: the GL work runs on the calling thread; Mesa's llvmpipe rasterizes with
// `threads` threads (its image does not depend on how many). A TmRenderer owns its
// GL context; it must be used from one thread at a time. A block's texture is made
// from its padded brick (through the scene's brick cache) when a frame first draws
// it; the host copies of the textures are kept for later frames, outside the
// cache's budget. The OctvFile must outlive the TmRenderer.
#pragma once

#include <cstdint>
#include <memory>
#include <optional>
#include <string>

#include "format/reader.h"
#include "lib/image/image.h"
#include "lib/rc/renderer.h"
#include "lib/shade/gradient.h"
#include "lib/shade/transfer_function.h"
#include "lib/tm/texture_format.h"
#include "lib/util/work_counter.h"

namespace octvol {

enum class TmMethod { kTemplate, kBrute };

const char* tmMethodName(TmMethod m);

struct TmSetup {
  TmMethod method = TmMethod::kTemplate;
  TransferFunction transferFunction;
  std::string selection;  // empty: pick by the transfer function's support
  GradientOperator gradient = GradientOperator::kZuckerHummel;
  std::optional<glm::ivec3> subvolumeLo, subvolumeHi;  // as RenderSetup
  uint64_t memoryBudget = 0;                           // as RenderSetup
  CameraSpace space = CameraSpace::kWorld;             // as RenderSetup
  // A label map's colours (as RenderSetup): textures hold each voxel's label colour,
  // read nearest-texel. Not with TextureFormat::kValue.
  std::optional<ColorTable> labels;
  // Budget for resident textures in bytes; 0: unlimited.
  uint64_t textureMemory = 0;
  TextureFormat textureFormat = TextureFormat::kRgba8;
  int threads = 0;  // llvmpipe rasterizer threads; 0: Mesa's default (every core)
  // For studying what the paper's seams come from (tests, evaluation): without
  // borders a texture holds only its block's voxels (clamped at its faces); without
  // the ownership test a sample on a shared face is drawn by both blocks.
  bool borders = true;
  bool ownership = true;
};

// The paper's Table 2 split, plus what else a frame did. Wall-clock seconds.
struct TmFrameStats {
  double wallSeconds = 0;
  double templateSeconds = 0;   // building the templates (kTemplate)
  double pastingSeconds = 0;    // each block's polygons: pasting, or intersecting (kBrute)
  double bindBlendSeconds = 0;  // binding textures, drawing and blending (GL, to glFinish)
  double uploadSeconds = 0;     // texture uploads (part of binding in the paper)
  double classifySeconds = 0;   // classifying block textures not classified yet (or a new step)
  uint64_t blocksClassified = 0;
  // The brick cache during this frame (as FrameStats): the prefetch's wall time
  // (the rest of loading is in classifySeconds) and what the cache did.
  double prefetchSeconds = 0;
  CacheStats cache;
  double readbackSeconds = 0;  // the image back from GL
  uint64_t blocksDrawn = 0;
  uint64_t polygons = 0;
  uint64_t vertices = 0;
  uint64_t binds = 0, uploads = 0, evictions = 0;
  uint64_t residentBytes = 0;  // texture memory in use after the frame
  uint64_t templateBytes = 0;  // TmTemplate subtemplates built this frame (kTemplate)
};

class TmRenderer {
 public:
  // Chooses the selection, makes the block scene and creates the GL context. Throws
  // UsageError for bad settings and std::runtime_error when OSMesa fails.
  TmRenderer(const format::OctvFile& file, TmSetup setup);
  ~TmRenderer();
  // Throws UsageError for options TM does not do (MIP). With `progress`, the frame
  // counts its blocks there: each block classified (when its texture is made) and
  // each drawn, the total set once the frame knows them; the image is the same
  // with or without.
  void render(const FrameOptions& frame, Image& image, TmFrameStats* stats = nullptr,
              WorkCounter* progress = nullptr);
  Image render(const FrameOptions& frame, TmFrameStats* stats = nullptr);
  // Extraction counts what frames have needed so far.
  const SetupStats& setupStats() const { return setupStats_; }
  // Bytes of classified texture data held on the host (what the GPU would hold
  // with an unlimited budget).
  uint64_t textureBytes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  SetupStats setupStats_;
};

}  // namespace octvol
