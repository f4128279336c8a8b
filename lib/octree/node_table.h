// Folding the leaf grid into the sparse min/max octree of the file (paper Section 2).
//
// The root covers a cube of 2^rootLog2 voxels with its low corner at voxel (0,0,0);
// the volume need not fill it. Nodes are laid out breadth-first, and the eight
// children of a node are stored together (Figure 1), child c covering the octant at
// ((c & 1), (c >> 1) & 1, (c >> 2) & 1) halves. Only nodes whose subtree holds more
// than one value get children: homogeneous, all-NaN and outside nodes are leaves of
// the sparse tree, so a homogeneous subtree costs one node and no voxel payload.
// Breadth-first order puts every child after its parent, which the reader checks so
// that no traversal of a damaged file can loop.
#pragma once

#include <vector>

#include "format/layout.h"
#include "lib/octree/leaf_grid.h"

namespace octvol {

std::vector<format::Node> buildNodeTable(const LeafGrid& leaves, int rootLog2);

}  // namespace octvol
