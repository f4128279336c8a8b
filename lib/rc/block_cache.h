// Voxel data for rendering: each block's subvolume with its apron, and the whole
// volume for the reference path, both with per-voxel gradients.
//
// Design: a sample at p blends the 8 voxels around it, and its gradient blends the
// gradients of those voxels. A block of edge s at origin o holds samples with
// p in [o - 0.5, o + s - 0.5), so it needs voxels o-1 .. o+s (edge s + 2), and their
// gradients need one voxel more (edge s + 4 read, s + 2 kept). Every stored voxel v
// holds the value and gradient of clamp(v) (clamp-to-edge), computed by the same
// operator on the same neighbours as the reference volume computes them, so a block
// and the reference return bit-identical corner data for the same sample.
//
// Extraction is on demand: a frame asks for the blocks it will project (those whose
// footprint meets the image), and only those not yet extracted are read, so a frame
// decompresses no brick the scene does not need. Bricks are decompressed once per
// request (only those the requested blocks touch) and dropped afterwards; extracted
// blocks are kept for every later frame of a run.
//
// Ownership: a BlockSet owns its arrays; the file must outlive the BlockSet (blocks
// not yet extracted are read from its mapping).
#pragma once

#include <cstdint>
#include <glm/vec3.hpp>
#include <memory>
#include <span>
#include <vector>

#include "format/layout.h"
#include "format/reader.h"
#include "lib/shade/gradient.h"

namespace octvol {

// One voxel as the sample loop reads it: value and gradient side by side, so a
// corner costs one cache access.
struct VoxelSample {
  float value;
  glm::vec3 gradient;
};
static_assert(sizeof(VoxelSample) == 16);

// Corner data of one grid (a block's, or the whole volume's): a view into storage
// its owner (BlockSet, WholeVolume) holds.
struct VoxelArrays {
  glm::ivec3 origin{0};  // volume index of element (0,0,0)
  glm::ivec3 dims{0};
  VoxelSample* voxels = nullptr;  // dims.x * dims.y * dims.z, x fastest
  // Per voxel v (same indexing), 1 when the cell with v as its low corner cannot
  // give a visible sample: all 8 corners lie outside the transfer function's
  // support, so every value interpolated in it does. Null: no such knowledge.
  uint8_t* transparentCell = nullptr;
  size_t count() const { return size_t(dims.x) * size_t(dims.y) * size_t(dims.z); }
};

// One allocation for many grids, asked to be backed by huge pages: tens of
// thousands of small blocks would otherwise cost a page fault per 4 KiB.
class VoxelStorage {
 public:
  VoxelStorage() = default;
  explicit VoxelStorage(size_t count);
  VoxelSample* data() { return data_.get(); }
  size_t bytes() const { return bytes_; }

 private:
  struct Free {
    void operator()(VoxelSample* p) const;
  };
  std::unique_ptr<VoxelSample, Free> data_;
  size_t bytes_ = 0;
};

struct ExtractStats {
  double seconds = 0;  // decompression and extraction, wall
  uint64_t bricksDecompressed = 0;
  uint64_t bytesDecompressed = 0;
  uint64_t blocks = 0;
  uint64_t bytesHeld = 0;  // values and gradients kept
};

class BlockSet {
 public:
  enum class Extraction { kNow, kOnDemand };
  // Takes the blocks in `blocks` (in their order) from `file`, marking the cells
  // that are transparent for values outside [supportLo, supportHi]; with kNow every
  // block is extracted here, with kOnDemand none until extract() asks.
  BlockSet(const format::OctvFile& file, std::span<const format::BlockRecord> blocks,
           GradientOperator op, double supportLo, double supportHi,
           Extraction when = Extraction::kNow);
  // Extracts the blocks of `indices` not extracted yet (in parallel); returns what
  // this call did. Not to be called concurrently with itself or with data().
  ExtractStats extract(std::span<const uint32_t> indices);
  size_t size() const { return blocks_.size(); }
  bool extracted(size_t i) const { return blocks_[i].voxels != nullptr; }
  const format::BlockRecord& record(size_t i) const { return records_[i]; }
  // Valid once extracted(i); stays valid as long as the BlockSet.
  const VoxelArrays& data(size_t i) const { return blocks_[i]; }
  // Everything extracted so far.
  const ExtractStats& stats() const { return stats_; }

 private:
  const format::OctvFile& file_;
  GradientOperator op_;
  float transparentLo_, transparentHi_;
  std::vector<format::BlockRecord> records_;
  std::vector<VoxelArrays> blocks_;
  // One arena per extract() call.
  std::vector<VoxelStorage> storage_;
  std::vector<std::unique_ptr<uint8_t[]>> transparent_;
  ExtractStats stats_;
};

// The whole volume as floats with gradients, for the reference raycaster.
struct WholeVolume {
  VoxelStorage storage;
  VoxelArrays arrays;
};
WholeVolume loadWholeVolume(const format::OctvFile& file, GradientOperator op, ExtractStats& stats);

}  // namespace octvol
