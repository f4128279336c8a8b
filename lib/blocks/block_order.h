// Which blocks a frame projects, and in what order (paper Section 3.2).
//
// Blocks of a selection are stored in octree depth-first order, so the blocks
// inside any octant are one contiguous run. Sorting for a view is then a
// view-dependent traversal of those runs: split a run into its 8 child runs and
// visit the children in the order the signs of the viewing direction give
// (Figure 2: 0,1,2,4,3,5,6,7 for a direction with all components positive, with
// each index XOR-ed by the mask of negative components). No comparison sort.
// Rays out of one eye (perspective) take the same traversal with the mask chosen
// per octant: a bit set where the eye lies beyond the octant's middle on that axis.
// Every ray then crosses each splitting plane from the eye's side, so each octant
// still precedes those behind it.
#pragma once

#include <glm/vec3.hpp>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "format/layout.h"
#include "format/reader.h"
#include "lib/view/camera.h"

namespace octvol {

// Where a frame's rays come from, in volume coordinates (voxel centres at integers):
// all along `direction` (a parallel view), or out of `eye` (perspective).
struct RaySource {
  glm::dvec3 direction{0, 0, 1};
  std::optional<glm::dvec3> eye;

  // Whether the rays meet the side below the plane x[axis] = at before the side above.
  bool lowFirst(int axis, double at) const {
    return eye ? (*eye)[axis] < at : direction[axis] >= 0;
  }
};

// The rays of `grid`: along its ez, or out of its eye.
RaySource raysOf(const ViewGrid& grid);

// Indices into `blocks` in front-to-back order for rays from `rays`. `rootLog2` is
// the octree's root size; blocks must be in depth-first order (as stored).
std::vector<uint32_t> frontToBack(std::span<const format::BlockRecord> blocks, int rootLog2,
                                  const RaySource& rays);

// The selection a frame renders from: the stored one named, or the stored one whose
// range covers [lo, hi] with the fewest covered voxels, or (none covering) blocks of
// leaf size derived from the min/max nodes. `note` says which and why.
struct ChosenSelection {
  std::vector<format::BlockRecord> blocks;  // depth-first order
  std::string name;
  bool derived = false;
  // False when a --selection forced by name leaves out part of the transfer function's
  // support: voxels there are not rendered, and the note says so.
  bool coversSupport = true;
  std::string note;
};
// Throws UsageError when `name` is given and no selection has it (listing those that exist).
ChosenSelection chooseSelection(const format::OctvFile& file, const std::string& name, double lo,
                                double hi);

}  // namespace octvol
