// octrender's raycaster: one frame = blocks sorted for the view, templates (or
// intersections) giving each block's samples, and one shared sample loop.
//
// Three paths take exactly the same samples (see ray_march.h):
//   kTemplate   paste one template per block size, trim at the block's faces;
//   kBrute      intersect every block's box with every ray it may cover;
//   kReference  march every ray through the whole volume, no octree.
// The frame is cut into 32x32-pixel tiles rendered in parallel; each tile walks the
// blocks that reach it front to back, and every pixel composites its samples in the
// same order whatever the thread count, so the image is the same on any number of
// threads. A ray stops once opaque, and a tile stops walking blocks once all its
// pixels are opaque (the block-level early termination the paper lacked).
//
// A Renderer owns its BlockScene and so its brick cache: a frame prefetches the
// bricks of the blocks whose footprint meets the image (as many as the budget
// holds), tiles load any others as they reach them, and later frames reuse what is
// resident. The image does not depend on the budget. The OctvFile must outlive the
// Renderer.
#pragma once

#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "format/reader.h"
#include "lib/blocks/block_partition.h"
#include "lib/blocks/brick_cache.h"
#include "lib/image/image.h"
#include "lib/shade/color_table.h"
#include "lib/shade/gradient.h"
#include "lib/shade/lighting.h"
#include "lib/shade/transfer_function.h"
#include "lib/util/work_counter.h"
#include "lib/view/camera.h"
#include "lib/view/clip_planes.h"

namespace octvol {

enum class RcMethod { kTemplate, kBrute, kReference };

const char* rcMethodName(RcMethod m);

// What stays fixed across the frames of one run.
struct RenderSetup {
  RcMethod method = RcMethod::kTemplate;
  TransferFunction transferFunction;
  std::string selection;  // empty: pick by the transfer function's support
  GradientOperator gradient = GradientOperator::kZuckerHummel;
  // Only blocks meeting this box (voxel indices, inclusive lo, exclusive hi) are
  // projected, and samples outside it are not taken. Default: the whole volume.
  std::optional<glm::ivec3> subvolumeLo, subvolumeHi;
  // Bytes the brick cache may hold (decompressed bricks and what is derived from
  // them); 0: the default share of physical memory. The reference's per-brick lists,
  // which cannot stream, are refused beyond it (or beyond 64 MiB, if larger) before
  // they are allocated.
  uint64_t memoryBudget = 0;
  // Sort-last parallel rendering (lib/mpi/): draw only part share->index of the
  // scene cut into share->count parts (lib/blocks/block_partition.h). The image is
  // then a partial one, to be composited with the other parts' in the order
  // Renderer::partition() gives: premultiplied RGBA of this part's samples, and for
  // MIP the raw maximum as (1 where a sample was taken else 0, 0, 0, the maximum
  // value), combined by maximum and coloured by classifyMaximum().
  std::optional<BlockShare> share;
  // A label map's colours (lib/shade/label_classifier.h): each sample takes its
  // nearest voxel's id; transferFunction is then LabelClassifier::support(). Not
  // with MIP.
  std::optional<ColorTable> labels;
  // The axes the camera is given in: the file's world (RAS+) or its stored axes.
  CameraSpace space = CameraSpace::kWorld;
};

// A MIP pixel's colour (premultiplied RGBA into out[0..3]): the transfer function at
// the maximum `value` where a sample was taken (`taken` > 0), else transparent.
void classifyMaximum(const TransferFunction& tf, float taken, float value, float* out);

// How many rays a frame casts. Where pixels are smaller than the data's voxels, one
// ray per pixel models more than the data holds: rays `spacing` pixels apart, with
// each pixel blended bilinearly from the four rays around it, give nearly the same
// picture. Where those four rays disagree by more than `refine` (any channel of the
// premultiplied RGBA), the pixel casts its own ray, exactly the ray a frame at
// spacing 1 casts there: silhouettes and fine edges keep full resolution. A feature
// narrower than the spacing that no sparse ray meets is missed, as it is by any
// renderer sampling at that density; spacing 0 keeps rays at least as dense as the
// data's voxels (a ray meets every voxel's trilinear support).
struct RayDensity {
  double spacing = 1;  // pixels between rays; 1: one per pixel; 0: the data's voxel (>= 1)
  float refine = 32.0f / 255.0f;  // see the README for why 32

  // Throws UsageError for a negative or non-finite spacing or refine.
  void validate() const;
  // The spacing a frame on `grid` uses (spacing, or for 0 the projected voxel size).
  double pixels(const ViewGrid& grid) const;
};

// What may change per frame.
struct FrameOptions {
  CameraSpec camera;
  Lighting lighting = Lighting::paperDefault();
  bool shading = true;
  // Shade each sample by the Phong formula itself instead of reading its highlights
  // from the frame's table over normals (lib/shade/frame_shading.h): frames 9-13%
  // slower, colours within 3e-4 with the paper's lights. Every raycasting path
  // shades the same way either way.
  bool exactShading = false;
  bool mip = false;              // maximum intensity projection instead of compositing
  bool earlyTermination = true;  // per ray and per tile
  RayDensity rays;
  // Clipping planes in the camera's space (lib/view/clip_planes.h), at most kMaxClipPlanes.
  std::vector<ClipPlane> clip;
  static constexpr size_t kMaxClipPlanes = octvol::kMaxClipPlanes;
};

// The paper's Table 1 split, and what else a frame did. Phase times are summed over
// threads (CPU seconds); wall is the frame's elapsed time.
struct FrameStats {
  double wallSeconds = 0;
  double templateSeconds = 0;    // building templates (kTemplate)
  double shadingSeconds = 0;     // preparing the lighting: the power and normal tables
  double projectionSeconds = 0;  // pasting or intersecting: each block's per-pixel intervals
  double samplingSeconds = 0;    // resampling, shading, compositing
  uint64_t blocksProjected = 0;  // block-tile pairs walked
  uint64_t blocksSkipped = 0;    // block-tile pairs skipped because the tile was opaque
  uint64_t samples = 0;
  uint64_t templateBytes = 0;  // RcTemplate entries built this frame (kTemplate)
  // Rays: the pixels between them (RayDensity::pixels), how many the sparse grid
  // cast, and how many pixels cast their own (every pixel at spacing 1).
  double raySpacing = 1;
  uint64_t sparseRays = 0, pixelRays = 0;
  double blendSeconds = 0;  // pixels blended from the sparse rays (part of wall)
  int threads = 0;
  // The brick cache during this frame: the prefetch's wall time (part of wall),
  // and what the cache did (CacheStats::since: loads, evictions, gradient tiles,
  // raw bricks decompressed, loading and gradient time summed over threads) with
  // the bytes resident after the frame.
  double prefetchSeconds = 0;
  CacheStats cache;
};

struct SetupStats {
  double openSeconds = 0;              // choosing the selection
  CacheStats cache;                    // the brick cache so far (budget, resident, loads)
  std::string selectionNote;           // which selection, and why
  bool selectionCoversSupport = true;  // false: a forced --selection leaves voxels out
  uint64_t blocks = 0;                 // blocks of the selection meeting the subvolume
  uint64_t projectedBlocks = 0;        // the same, split to brick size: what frames project
};

class Renderer {
 public:
  // Chooses the selection and makes the block scene (nothing is loaded yet).
  // Throws UsageError.
  Renderer(const format::OctvFile& file, RenderSetup setup);
  ~Renderer();
  // A frame loads bricks into the renderer's cache, so it is not const.
  Image render(const FrameOptions& frame, FrameStats* stats = nullptr);
  // Renders into `image`, reusing its memory when the size matches (a turntable
  // then allocates nothing per frame). Not to be called concurrently on one Renderer.
  // With `progress`, the frame counts its tiles there as they are done (every pass's:
  // a sparse frame's rays and the pixels cast again), the total set first; the image
  // is the same with or without.
  void render(const FrameOptions& frame, Image& image, FrameStats* stats = nullptr,
              WorkCounter* progress = nullptr);
  const SetupStats& setupStats() const { return setupStats_; }
  // The parts of RenderSetup::share (null without one).
  const BlockPartition* partition() const;
  // With a share: the parts in the order the rays of a frame with `camera` meet them.
  std::vector<int> partOrder(const CameraSpec& camera) const;
  // The padded bricks of every projected block, without gradients: what the cache
  // holds once a turntable has seen them all. One pass over the blocks.
  uint64_t sceneBytes() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
  SetupStats setupStats_;  // cache figures grow as frames load bricks
};

}  // namespace octvol
