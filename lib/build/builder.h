// octbuild's one library call: stream a volume into a .octv file.
//
// The volume is read once, in z-slabs as thick as the larger of a brick and the
// largest block (32 voxels by default), plus one slice of halo on each side for the
// selection rule. Per slab, in parallel over bricks or regions: summarise leaves
// (octree creation), select blocks for every range, compress the bricks that are
// not pure background; then write the frames in order. The next slab is read
// meanwhile on a second thread. Memory is bounded by a few slabs plus 12 bytes per
// 8^3 leaf, whatever the volume size. The output appears
// at the target path only when complete (format::Writer writes atomically).
#pragma once

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "format/layout.h"
#include "lib/select/block_ratios.h"
#include "lib/select/range_spec.h"
#include "lib/volume/volume_source.h"

namespace octvol {

// What to do with float voxels that are not finite: NaN, +Inf and -Inf alike (an Inf
// would otherwise make the value range infinite and every preset empty).
enum class NanPolicy {
  kReject,  // a float volume holding NaN or Inf is an input error
  kEmpty,   // store them losslessly; empty for every range, ignored by min/max and by
            // the coarser levels' reductions; counted in nanVoxels
};

struct BuildOptions {
  std::vector<RangeSpec> ranges;  // none: one selection "all", see effectiveRanges()
  BlockRatios ratios = BlockRatios::paperDefault();
  int brickLog2 = 5;  // bricks (HDF5 chunks) of 32^3 voxels
  int zstdLevel = 3;
  double background = 0.0;  // the fill value: bricks of only this are not stored
  // Levels of the resolution pyramid, level 0 (the volume) included; 0: until the
  // coarsest fits in one brick (autoLevelCount). 1: no pyramid.
  int levels = 0;
  format::Reduction reduction = format::Reduction::kMean;
  NanPolicy nan = NanPolicy::kReject;
  bool overwrite = false;
  std::string commandLine;  // recorded in the file's provenance
  // Called after each slab with the fraction of the input done, in [0, 1].
  std::function<void(double)> progress;
};

struct PhaseSeconds {
  // Each pass summed over every level; reduce: making the coarser levels' voxels.
  double read = 0, octree = 0, select = 0, compress = 0, write = 0, reduce = 0, total = 0;
};

struct SelectionSummary {
  std::string name;
  double lo = 0, hi = 0;
  std::array<uint64_t, format::kRatioSlots> blocksPerLog2{};
  uint64_t blocks = 0, nonEmptyVoxels = 0, coveredVoxels = 0;
};

struct LevelSummary {
  glm::u32vec3 dims{0};
  uint64_t bricks = 0, storedBricks = 0, nodes = 0;
  std::vector<SelectionSummary> selections;
};

struct BuildReport {
  PhaseSeconds seconds;
  uint64_t inputBytes = 0;  // voxel bytes (without any header)
  uint64_t fileBytes = 0;
  uint64_t bricks = 0, storedBricks = 0, nodes = 0, nanVoxels = 0;  // nanVoxels: NaN and Inf
  double valueMin = 0, valueMax = 0;
  std::vector<SelectionSummary> selections;  // of level 0
  std::vector<LevelSummary> levels;          // level 0 first
  // Temporaries of the output left by killed builds, found and removed (format::AtomicOutput).
  std::vector<std::string> staleTemporariesRemoved;
};

// Throws InputError (bad volume, or NaN/Inf under kReject), UsageError (options), IoError.
BuildReport buildOctreeVolume(VolumeSource& source, const std::string& outPath,
                              const BuildOptions& options);

// The ranges used for `options` on a volume of `type`: options.ranges, or when none
// is given one selection "all" of every value above the background (below it, when
// the background is the largest value the type holds).
std::vector<RangeSpec> effectiveRanges(const BuildOptions& options, format::VoxelType type);

}  // namespace octvol
