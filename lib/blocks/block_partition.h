// Parts of a scene for sort-last parallel rendering: each of N processes renders
// the blocks of one part into an image of its own, and the images are composited
// in the view's front-to-back order of the parts (lib/mpi/).
//
// Design. Compositing partial images per pixel gives the one-process image only if
// every ray meets each part in one interval of its samples and the parts follow one
// order along every ray. Convex parts cut from a k-d tree give both under a
// parallel projection: a ray meets a box in one segment, and at each split the side
// the rays enter first is the one the viewing direction's sign along the split axis
// names, the same for every ray; under perspective it is the side holding the eye,
// which every ray out of the eye enters first. The cuts lie on brick boundaries (voxel c B, so
// the sample boundary c B - 0.5 that blockBox() puts between blocks): no block
// straddles a cut, so each sample stays with exactly the block (and part) that
// takes it in one process, and each part reads only its own bricks (and its
// aprons). A cut is placed where it splits the parts' cost in proportion to the
// processes on each side: the cost of a block is its clipped voxels plus a fixed
// charge per block (its projection and brick bookkeeping), so the share is by the
// selection's blocks and voxels, not by space; empty space costs nothing.
//
// A tree over a box of one brick cannot be cut: its second side (and every part in
// it) is then an empty box and renders nothing, as does a part whose box holds no
// block. Every process builds the same tree from the same scene.
#pragma once

#include <glm/vec3.hpp>
#include <span>
#include <vector>

#include "format/layout.h"
#include "lib/blocks/block_order.h"
#include "lib/blocks/clip_box.h"

namespace octvol {

// One of `count` parts of a scene.
struct BlockShare {
  int index = 0;
  int count = 1;
};

// A box of whole bricks, [lo, hi) in brick coordinates (empty when lo >= hi on an axis).
struct BrickBox {
  glm::ivec3 lo{0}, hi{0};
  bool contains(const glm::ivec3& b) const {
    return b.x >= lo.x && b.y >= lo.y && b.z >= lo.z && b.x < hi.x && b.y < hi.y && b.z < hi.z;
  }
  bool empty() const { return !(lo.x < hi.x && lo.y < hi.y && lo.z < hi.z); }
};

class BlockPartition {
 public:
  // The cost a block adds beside its voxels: one 8^3 leaf's worth.
  static constexpr double kBlockCost = 512;

  // Cuts the brick grid `grid` into `parts` (>= 1) boxes balancing the cost of
  // `blocks` (each inside one brick of edge 2^brickLog2), clipped to `clip`.
  BlockPartition(std::span<const format::BlockRecord> blocks, const ClipBox& clip, int brickLog2,
                 const glm::ivec3& grid, int parts);

  int parts() const { return int(boxes_.size()); }
  const BrickBox& box(int part) const { return boxes_[size_t(part)]; }
  // The cost of the blocks in each part (see above).
  double cost(int part) const { return costs_[size_t(part)]; }
  // The part holding brick `brick` (every brick of the grid is in exactly one).
  int partOf(const glm::ivec3& brick) const;
  // The parts in the order the rays of `rays` meet them.
  std::vector<int> frontToBack(const RaySource& rays) const;

 private:
  struct Node {
    int axis = -1;  // -1: a leaf
    int plane = 0;  // bricks below it on `axis` go to `low`
    int low = -1, high = -1;
    int part = -1;  // a leaf's part
  };
  struct Item {
    glm::ivec3 brick;
    double cost;
  };
  int build(const BrickBox& box, std::vector<Item>& items, size_t first, size_t last, int part,
            int parts);
  void order(int node, const RaySource& rays, std::vector<int>& out) const;

  int brickLog2_ = 0;
  std::vector<Node> nodes_;  // nodes_[0] is the root
  std::vector<BrickBox> boxes_;
  std::vector<double> costs_;
};

}  // namespace octvol
