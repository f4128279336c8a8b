// octbuild's one library call: stream a volume into a .octv file.
//
// The volume is read once, in z-slabs as thick as the larger of a brick and the
// largest block (32 voxels by default), plus one slice of halo on each side for the
// selection rule. Per slab, in parallel over bricks or regions: summarise leaves
// (octree creation) and count level 0's value histogram (format 1.4, from the slab in
// memory: fill and constant bricks without reading them), select blocks for every
// range, then compress the bricks that are not pure background and write their frames
// in order, a group of bricks at a time. A raw or .nii input is read ahead by the
// kernel (one slab buffer); other sources are read ahead into a second buffer by a
// thread.
//
// Memory does not grow with the volume's depth: what does (the octree below the
// slab level, the block lists) goes to unnamed scratch files in the output's
// folder as it is made, and the node and block tables stream from them when the
// file is written. The bound, for an X x Y x Z volume of B-byte voxels and slab
// thickness S (32): the slab buffer(s), (S + 2) * X * Y * B once or twice, plus the
// pyramid's own slab buffers (a third of that), plus about 40 bytes per 8^3 leaf of
// one slab, plus 32 MiB of bricks being compressed, plus 64 KiB of histogram counts
// per thread; what still grows with the volume is small: 25 bytes per 32^3 brick (the
// brick index) and 12 bytes per 64^3 voxels (the octree above the slab level). The output appears
// at the target path only when complete (format::Writer writes atomically); the scratch files need
// about as much disk as the node and block tables they become.
#pragma once

#include <cstdint>
#include <functional>
#include <optional>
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
  // How a coarser level's voxel is made; unset: mean, or mode for a label map (see
  // effectiveReduction()).
  std::optional<format::Reduction> reduction;
  // The volume is a label map (format 1.4's content kind "labels"): its voxels must be
  // integers (float32 is a UsageError), its levels are reduced by mode (another
  // reduction given is a UsageError), and its default selection is "labels".
  // An input that says it holds labels (VolumeInfo::labels) is built as one too,
  // unless `intensity` (both set is a UsageError).
  bool labels = false;
  bool intensity = false;
  NanPolicy nan = NanPolicy::kReject;
  bool overwrite = false;
  std::string commandLine;  // recorded in the file's provenance
  // Called after each slab with the fraction of the input read, in [0, 1]; 1 once the
  // tables are being written.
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
// is given one selection: for a label map "labels", every label from 1 to the largest
// value the type holds (0 is the unlabelled voxels, whatever the background); else
// "all", every value above the background (below it, when the background is the
// largest value the type holds).
std::vector<RangeSpec> effectiveRanges(const BuildOptions& options, format::VoxelType type);

// The pyramid's reduction for `options`: the one given, else mode for a label map and
// mean for intensities.
format::Reduction effectiveReduction(const BuildOptions& options);

}  // namespace octvol
