// Reads a .octv file through one read-only memory mapping.
//
// open() checks the directory (magic, version, checksum, size, that every table
// lies inside the file and is aligned), from format 1.1 on each table's checksum, and
// that the nodes form one breadth-first tree, and from 1.2 .. 1.4 the extensions (levels,
// world, values); the tables are then used in place.
// blocks() checks a selection's blocks when asked for them, and a brick is checked
// and decompressed only when readBrick() asks for it. No HDF5 call is made. The OctvFile owns the
// mapping; every span and pointer it returns stays valid as long as the OctvFile lives, even if the
// path is replaced meanwhile. All const members are thread-safe.
#pragma once

#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>
#include <memory>
#include <optional>
#include <span>
#include <string>
#include <string_view>
#include <vector>

#include "format/layout.h"
#include "format/mapped_file.h"
#include "format/value_histogram.h"

namespace octvol::format {

// Where a level's voxels lie in the world (format 1.3; earlier files: diag(spacing),
// not oriented, unit unknown).
struct World {
  glm::dmat4 affine{1.0};  // world = affine * (i, j, k, 1) for voxel centre (i, j, k), RAS+
  bool oriented = false;   // the input stated an orientation (WorldExtension::oriented)
  SpaceUnit unit = SpaceUnit::kUnknown;
};

class OctvFile {
 public:
  // Throws IoError (cannot open or map) or FormatError (not ours, damaged, truncated,
  // or of a major version this build does not read).
  static std::unique_ptr<OctvFile> open(const std::string& path);

  // For a level of the pyramid (level() > 0), the header of level 0 with the level's
  // dims, brick grid, root size, tables, and spacing (2^level times level 0's).
  const FileHeader& header() const { return header_; }
  const std::string& path() const { return map_->path(); }
  uint64_t fileBytes() const { return map_->size(); }

  // The resolution pyramid (format 1.2; files before it have one level). levelOf(0)
  // is this file; levelOf(k) is level k seen as a volume of its own: every member
  // below reads that level's dims, nodes, bricks and selections. Levels are checked
  // at open() as level 0 is, and live as long as this OctvFile.
  int levelCount() const { return int(levels_.size()) + 1; }
  const OctvFile& levelOf(int k) const;
  int level() const { return level_; }  // which level this is
  glm::u32vec3 levelZeroDims() const { return levelZeroDims_; }
  // How level k was made from level k-1 (k >= 1).
  Reduction reduction(int k) const;

  glm::u32vec3 dims() const { return {header_.dims[0], header_.dims[1], header_.dims[2]}; }
  VoxelType voxelType() const { return VoxelType(header_.voxelType); }
  uint32_t brickSize() const { return 1u << header_.brickLog2; }
  glm::u32vec3 brickGrid() const;
  size_t brickBytes() const;  // one decompressed brick

  std::span<const Node> nodes() const { return nodes_; }
  std::span<const BrickRef> bricks() const { return bricks_; }
  std::span<const SelectionRecord> selections() const { return selections_; }
  // The blocks of one selection; throws FormatError if its range is out of the table or
  // a block breaks SPEC.md's rules (aligned, inside the volume, depth-first, disjoint).
  std::span<const BlockRecord> blocks(const SelectionRecord& s) const;
  std::string_view provenance() const { return provenance_; }
  // This level's index-to-world map: level 0's, composed with where this level's voxel
  // centres lie in level 0 (2^k v + (2^k - 1) / 2 per axis).
  World world() const;
  // What the voxels are (format 1.4; earlier files: intensities). Every level is of
  // level 0's kind.
  ContentKind content() const { return content_; }
  bool labels() const { return content_ == ContentKind::kLabels; }
  // Level 0's value histogram (format 1.4): its counts are a view into the mapping.
  // Every level returns level 0's (levels are views of one volume). nullopt for files
  // before 1.4 and for files written without one.
  const std::optional<Histogram>& histogram() const { return histogram_; }
  // The value below which `fraction` (0..1) of level 0's voxels that are neither NaN
  // nor Inf lie, read from the histogram (Histogram::percentile: interpolated within
  // a bin, so within one bin width of the exact value, and exact for an integer volume
  // whose values span at most 2048 integers). nullopt when the file has no histogram
  // or every voxel is NaN.
  std::optional<double> valuePercentile(double fraction) const;
  // nullptr when no selection has that name.
  const SelectionRecord* findSelection(std::string_view name) const;

  uint64_t brickIndex(const glm::u32vec3& brick) const;
  // Throws FormatError if the file was found shorter than when it was opened (another
  // program truncated it while it was mapped; see MappedFile). Every level shares it.
  void checkIntact() const;
  // Decompresses brick i into dst (brickBytes() bytes). A fill brick is filled with
  // the background without touching the file. Throws FormatError naming the brick
  // when its checksum, size or frame is wrong, or the file was cut short.
  void readBrick(uint64_t i, void* dst) const;
  // Lets the mapped pages of brick i's frame leave the resident set (a reader that
  // keeps decompressed bricks of its own, like the renderers' cache, needs them no
  // more). Harmless for any later read.
  void releaseBrick(uint64_t i) const;
  // The same for the tables (open() does it after checking them; a reader that has
  // walked a large table once, as deriving blocks from the nodes does, may again).
  void releaseTables() const;

  // Index of child c (0..7) of node i, or kNoChildren; throws FormatError when the
  // stored index points backwards or past the table (so no traversal can loop).
  uint32_t child(uint32_t i, int c) const;

 private:
  explicit OctvFile(const std::string& path);
  // Level `record.level` of `parent`, its tables checked as open() checks level 0's.
  OctvFile(const OctvFile& parent, const LevelRecord& record, const glm::u32vec3& finerDims);
  void validate();
  void validateLevels();
  void validateWorld();
  void validateValues();
  void validateTables(const char* prefix);
  void validateNodes() const;
  template <class T>
  std::span<const T> table(const TableRef& ref, const char* name) const;

  std::shared_ptr<const MappedFile> map_;
  FileHeader header_{};
  int level_ = 0;
  glm::u32vec3 levelZeroDims_{0};
  std::vector<std::unique_ptr<OctvFile>> levels_;  // levels 1, 2, ...
  std::vector<Reduction> reductions_;
  std::span<const Node> nodes_;
  std::span<const BrickRef> bricks_;
  std::span<const SelectionRecord> selections_;
  std::span<const BlockRecord> blocks_;
  std::string_view provenance_;
  World world_;  // level 0's
  ContentKind content_ = ContentKind::kIntensity;
  std::optional<Histogram> histogram_;  // level 0's
  TableRef histogramTable_{};
};

// Voxels inside the volume for brick `brick` (the rest of the brick is padding).
glm::u32vec3 brickExtent(const OctvFile& f, const glm::u32vec3& brick);

}  // namespace octvol::format
