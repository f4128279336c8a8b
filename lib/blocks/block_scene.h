// What every renderer projects: the blocks of one run, over one brick cache.
//
// A BlockScene chooses the stored selection (or derives blocks from the min/max
// nodes), clips it to the subvolume, splits every block larger than a brick into
// brick-sized octants (so each block reads one padded brick), and sorts the blocks
// front to back for a view (block_order.h). The full-volume reference is the same
// scene with one block per brick covering the whole volume: no selection, no
// transparency flags, the same data path and the same samples.
//
// Ownership: the scene owns its cache; the file must outlive the scene.
#pragma once

#include <glm/vec3.hpp>
#include <optional>
#include <string>
#include <vector>

#include "format/layout.h"
#include "format/reader.h"
#include "lib/blocks/block_partition.h"
#include "lib/blocks/brick_cache.h"
#include "lib/blocks/clip_box.h"
#include "lib/shade/classifier.h"
#include "lib/shade/gradient.h"

namespace octvol {

struct BlockSceneSetup {
  // Every brick of the volume as one block, for the reference (no selection, no
  // transparency flags); otherwise the selection below.
  bool wholeVolume = false;
  std::string selection;  // empty: the one covering [supportLo, supportHi]
  double supportLo = 0, supportHi = -1;
  // Values that classify to alpha 0 beyond the support's ends (BrickCacheSetup).
  float zeroBelow = -std::numeric_limits<float>::infinity();
  float zeroAbove = std::numeric_limits<float>::infinity();
  std::optional<glm::ivec3> subvolumeLo, subvolumeHi;  // voxels, lo inclusive, hi exclusive
  GradientOperator gradient = GradientOperator::kZuckerHummel;
  uint64_t memoryBudget = 0;  // bytes; 0: defaultMemoryBudget()
  // Set: the scene is cut into share->count parts (block_partition.h) and keeps only
  // the blocks of part share->index (its cache then loads only their bricks).
  std::optional<BlockShare> share;
};

// The scene of a renderer's setup (RenderSetup, TmSetup: any struct with these
// fields), rendering its transfer function from a selection.
template <class RendererSetup>
BlockSceneSetup sceneSetupFor(const RendererSetup& s) {
  BlockSceneSetup bs;
  bs.selection = s.selection;
  bs.supportLo = s.transferFunction.supportLo();
  bs.supportHi = s.transferFunction.supportHi();
  const Classifier unitStep(s.transferFunction, 1.0);
  bs.zeroBelow = unitStep.zeroBelow();
  bs.zeroAbove = unitStep.zeroAbove();
  bs.subvolumeLo = s.subvolumeLo;
  bs.subvolumeHi = s.subvolumeHi;
  bs.gradient = s.gradient;
  bs.memoryBudget = s.memoryBudget;
  return bs;
}

class BlockScene {
 public:
  // Throws UsageError (no such selection, subvolume outside the volume, the
  // reference's per-brick lists beyond the memory budget) and FormatError (a
  // damaged selection).
  BlockScene(const format::OctvFile& file, const BlockSceneSetup& setup);

  // Depth-first order, each inside one brick.
  const std::vector<format::BlockRecord>& blocks() const { return blocks_; }
  uint32_t brickOf(size_t block) const { return bricks_[block]; }
  // The reference's scene only: every voxel that block `block`'s samples read (its
  // brick and the neighbours its apron comes from) is a fill brick's, so each of
  // its samples is exactly the background value. False in any other scene.
  bool backgroundOnly(size_t block) const { return !background_.empty() && background_[block]; }
  // Indices into blocks() in front-to-back order for the rays of `rays`.
  std::vector<uint32_t> frontToBack(const RaySource& rays) const;
  // The distinct bricks of `blocks` (indices into blocks()), first use first.
  std::vector<uint32_t> bricksOf(const std::vector<uint32_t>& blocks) const;

  const ClipBox& clip() const { return clip_; }
  // The parts the scene was cut into (BlockSceneSetup::share); null when not cut.
  const BlockPartition* partition() const { return partition_.get(); }
  const std::string& note() const { return note_; }
  // False when the selection leaves out part of the transfer function's support.
  bool coversSupport() const { return coversSupport_; }
  // Blocks as the selection (or derivation) gave them, before splitting.
  size_t selectedBlocks() const { return selected_; }
  BrickCache& cache() const { return *cache_; }
  const format::OctvFile& file() const { return file_; }

 private:
  const format::OctvFile& file_;
  ClipBox clip_;
  std::vector<format::BlockRecord> blocks_;
  std::vector<uint32_t> bricks_;
  std::vector<bool> background_;  // the reference's scene: backgroundOnly()
  std::string note_;
  bool coversSupport_ = true;
  size_t selected_ = 0;
  int rootLog2_ = 0;
  std::unique_ptr<BrickCache> cache_;
  std::unique_ptr<BlockPartition> partition_;
};

}  // namespace octvol
