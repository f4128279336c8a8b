// Folding the leaves into the sparse min/max octree of the file (paper Section 2),
// one slab at a time, in memory that does not grow with the volume.
//
// The root covers a cube of 2^rootLog2 voxels with its low corner at voxel (0,0,0);
// the volume need not fill it. Nodes are laid out breadth-first, and the eight
// children of a node are stored together (Figure 1), child c covering the octant at
// ((c & 1), (c >> 1) & 1, (c >> 2) & 1) halves. Only nodes whose subtree holds more
// than one value get children: homogeneous, all-NaN and outside nodes are leaves of
// the sparse tree, so a homogeneous subtree costs one node and no voxel payload.
// Breadth-first order puts every child after its parent, which the reader checks so
// that no traversal of a damaged file can loop.
//
// How it streams. Call the octree level whose cells are as thick as a slab the slab
// level. A node below it exists exactly when its parent is split, and a parent is
// split only if every ancestor is (a subtree holding two values, or a NaN beside a
// value, makes every cube around it do the same), so each slab settles its own
// subtrees: for every split slab-level cell, its nodes below, level by level, go to
// a scratch file (the cell's "subtree"), and every slab-level cell's value range to
// another. Only the levels above the slab level stay in memory: 12 bytes per
// (2 x slab)^3 voxels, 48 KiB per GiB of input with 32-voxel slabs. At the end the
// breadth-first table is handed out level by level: the levels above from memory,
// the slab level from its ranges in the order of their split parents, and each
// level below by reading the split cells' subtrees in that same order. A node's
// first child is the start of the next level plus 8 times the number of split nodes
// before it on its own level.
#pragma once

#include <array>
#include <memory>
#include <string>
#include <vector>

#include "format/layout.h"
#include "format/spool.h"
#include "format/writer.h"
#include "lib/octree/leaf_grid.h"

namespace octvol {

class NodeTableBuilder {
 public:
  // slabLog2: thickness of the slabs addSlab() takes (leafLog2 <= slabLog2 <=
  // rootLog2, and at most 4 octree levels per slab). Scratch files go in `scratchFolder`.
  NodeTableBuilder(const glm::u32vec3& volumeDims, int leafLog2, int rootLog2, int slabLog2,
                   const std::string& scratchFolder);

  // The leaves of the slab that starts at slice z0 (a multiple of the slab
  // thickness), slabs in order, every one once.
  void addSlab(const LeafGrid& leaves, uint32_t z0);

  // Once every slab is in: the table (produce() may run once), and its root.
  format::StreamedTable table();
  const format::Node& root() const { return root_; }

 private:
  // A slab-level cell: its value range (LeafRange's fields) and where its subtree
  // lies in subtrees_ (records 0 for a cell that is not split).
  struct CellRecord {
    float min, max;
    uint32_t nan, pad;
    uint64_t subtree;       // first record of the subtree in subtrees_
    uint64_t subtreeNodes;  // its records, the header included
  };
  struct SubtreeRef {
    uint64_t first, count;
  };
  struct Level {
    glm::u32vec3 dims{0};
    std::vector<LeafRange> cells;
    std::vector<uint8_t> filled;  // 1 where some child has been merged in
  };

  void foldCoarse();
  void emitSlabLevel(const format::StreamedTable::Sink& sink);
  void emitBelow(int level, const format::StreamedTable::Sink& sink);

  glm::u32vec3 dims_;
  int leafLog2_, depth_, slabLevel_;
  glm::u32vec3 slabCells_;    // slab-level cells per axis
  std::vector<Level> above_;  // above_[k]: level slabLevel_ + 1 + k
  format::Spool cells_;       // CellRecord per slab-level cell, x fastest
  format::Spool subtrees_;    // format::Node records; a header record first
  format::Spool splitCells_;  // SubtreeRef of the split slab-level cells, in table order
  std::array<uint64_t, 4> belowCount_{};  // nodes per level below the slab level
  // The levels above the slab level, breadth-first, and the index of each split node
  // of the level just above the slab level with the cell it covers.
  std::vector<format::Node> aboveNodes_;
  std::vector<glm::u32vec3> splitAboveCells_;
  uint64_t slabLevelCount_ = 0;
  uint64_t total_ = 0;
  format::Node root_{};
  bool finished_ = false;
};

}  // namespace octvol
