// Writes a .octv file: bricks as they are compressed, then the tables, atomically.
//
// Order of use: construct (creates the temporary beside the target and the HDF5
// datasets), putBrick() for every brick that is not pure background (in any order,
// from one thread), finish() with the tables, commit(). Until commit() returns, the
// target path is untouched; a Writer destroyed before commit() removes its
// temporary. SPEC.md describes what lands where.
#pragma once

#include <functional>
#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "format/brick_codec.h"
#include "format/layout.h"
#include "format/value_histogram.h"

namespace octvol::format {

// What the writer needs to lay out the file before the first brick.
struct VolumeLayout {
  glm::u32vec3 dims{0};
  VoxelType type = VoxelType::kUInt8;
  glm::dvec3 spacing{1.0};
  double sclSlope = 1.0;
  double sclInter = 0.0;
  double background = 0.0;  // the HDF5 fill value
  int brickLog2 = 5;
  int leafLog2 = 3;
  int rootLog2 = 5;
  int zstdLevel = 3;
  // For the levels after the first (format 1.2): how each was made from the one before.
  Reduction reduction = Reduction::kMean;
  // Where level 0 lies in the world (format 1.3): world = affine * (i, j, k, 1), RAS+.
  // Unset: the input stated no orientation, and diag(spacing) is stored, not oriented.
  // The writer refuses (FormatError) one that is not finite and invertible.
  std::optional<glm::dmat4> affine;
  SpaceUnit spaceUnit = SpaceUnit::kUnknown;
  // What the voxels are (format 1.4), level 0's for every level. A label map needs an
  // integer voxel type: the writer refuses float32 labels (FormatError).
  ContentKind content = ContentKind::kIntensity;

  glm::u32vec3 brickGrid() const;
  uint64_t brickCount() const;
  size_t brickBytes() const;  // brickSize^3 * voxel size
};

// A table too large to hold whole: its record count, and a function that hands its
// records over in file order, in consecutive pieces. The writer calls produce() once,
// with a sink that takes each piece (the pieces total `count` records).
struct StreamedTable {
  using Sink = std::function<void(const void* records, uint64_t count)>;
  uint64_t count = 0;
  std::function<void(const Sink&)> produce;

  explicit operator bool() const { return bool(produce); }
};

// Everything known only once every voxel has been seen (for a coarser level, only
// nodes, selections and blocks count). Nodes and blocks come either whole (the
// vectors) or streamed (streamedNodes, streamedBlocks set, the vector then empty);
// the file's bytes are the same either way.
struct Tables {
  std::vector<Node> nodes;
  StreamedTable streamedNodes;
  std::vector<SelectionRecord> selections;
  std::vector<BlockRecord> blocks;
  StreamedTable streamedBlocks;
  double valueMin = 0.0;
  double valueMax = 0.0;
  uint64_t nanVoxels = 0;
  std::string provenanceJson;  // UTF-8 JSON object: tool, version, revision, command line
  // Level 0's value histogram (format 1.4; ignored for coarser levels). Unset, the file
  // says it has none. Set, it must be the histogram of valueMin, valueMax, nanVoxels
  // and the level's dims (histogramProblem()); the writer refuses another (FormatError).
  std::optional<ValueHistogram> histogram;
};

class Writer {
 public:
  // Throws IoError if `path` exists and !overwrite, FormatError if HDF5 refuses.
  Writer(const std::string& path, const VolumeLayout& layout, bool overwrite);
  // A file with a resolution pyramid: levels[0] is the volume, levels[k] its level k
  // (dims ceil(levels[0].dims / 2^k), its own rootLog2; every other field as level 0's).
  Writer(const std::string& path, const std::vector<VolumeLayout>& levels, bool overwrite);
  ~Writer();
  Writer(const Writer&) = delete;
  Writer& operator=(const Writer&) = delete;

  // Stores one brick's frame; `constant` marks a brick whose voxels are all one
  // value other than the background. Bricks never put are fill bricks.
  void putBrick(const glm::u32vec3& brick, const CompressedBrick& frame, bool constant) {
    putBrick(0, brick, frame, constant);
  }
  void putBrick(int level, const glm::u32vec3& brick, const CompressedBrick& frame, bool constant);
  // Writes the brick index and the tables, closes the HDF5 file, writes the header.
  void finish(const Tables& tables) { finish(std::vector<Tables>{tables}); }
  // One Tables per level, level 0 first.
  void finish(const std::vector<Tables>& levels);
  // Makes the file appear at the target path (atomic rename).
  void commit();

  uint64_t storedBricks() const;  // of every level
  // Temporaries of the target left by dead processes, removed on construction.
  const std::vector<std::string>& staleTemporariesRemoved() const;
  uint64_t fileBytes() const;  // valid after finish()

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace octvol::format
