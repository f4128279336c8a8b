#include "lib/octree/node_table.h"

#include <cmath>
#include <limits>

#include "format/error.h"

namespace octvol {

namespace {

// One level of the min/max pyramid; level 0 is the leaf grid.
struct Level {
  glm::u32vec3 dims;
  std::vector<LeafRange> cells;
  const LeafRange* at(uint32_t x, uint32_t y, uint32_t z) const {
    if (x >= dims.x || y >= dims.y || z >= dims.z) return nullptr;  // outside the volume
    return &cells[x + size_t(dims.x) * (y + size_t(dims.y) * z)];
  }
};

format::Node makeNode(const LeafRange* r) {
  format::Node n{};
  n.firstChild = format::kNoChildren;
  if (!r) {
    n.min = std::numeric_limits<float>::infinity();
    n.max = -std::numeric_limits<float>::infinity();
    n.flags = format::kNodeOutside;
    return n;
  }
  n.min = r->hasValue() ? r->min : std::numeric_limits<float>::quiet_NaN();
  n.max = r->hasValue() ? r->max : std::numeric_limits<float>::quiet_NaN();
  if (r->nan) n.flags |= format::kNodeHasNaN;
  if (r->nan == 2) n.flags |= format::kNodeAllNaN;
  if (r->nan == 0 && r->min == r->max) n.flags |= format::kNodeHomogeneous;
  return n;
}

}  // namespace

std::vector<format::Node> buildNodeTable(const LeafGrid& leaves, int rootLog2) {
  const int depth = rootLog2 - leaves.leafLog2();  // levels below the root
  OCTVOL_CHECK(depth >= 0);

  // Min/max pyramid, bottom-up: level k has cells of 2^(leafLog2 + k) voxels.
  std::vector<Level> levels(size_t(depth) + 1);
  levels[0].dims = leaves.dims();
  levels[0].cells.reserve(size_t(leaves.dims().x) * leaves.dims().y * leaves.dims().z);
  for (uint32_t z = 0; z < leaves.dims().z; ++z)
    for (uint32_t y = 0; y < leaves.dims().y; ++y)
      for (uint32_t x = 0; x < leaves.dims().x; ++x) levels[0].cells.push_back(leaves.at(x, y, z));
  for (int k = 1; k <= depth; ++k) {
    const Level& fine = levels[size_t(k) - 1];
    Level& coarse = levels[size_t(k)];
    coarse.dims = (fine.dims + glm::u32vec3(1)) / 2u;
    coarse.cells.assign(size_t(coarse.dims.x) * coarse.dims.y * coarse.dims.z, LeafRange{});
    for (uint32_t z = 0; z < coarse.dims.z; ++z)
      for (uint32_t y = 0; y < coarse.dims.y; ++y)
        for (uint32_t x = 0; x < coarse.dims.x; ++x) {
          LeafRange r;
          bool first = true;
          for (int c = 0; c < 8; ++c) {
            const LeafRange* f =
                fine.at(2 * x + (c & 1), 2 * y + (c >> 1 & 1), 2 * z + (c >> 2 & 1));
            if (!f) continue;
            if (first)
              r = *f, first = false;
            else
              r.merge(*f);
          }
          coarse.cells[x + size_t(coarse.dims.x) * (y + size_t(coarse.dims.y) * z)] = r;
        }
  }
  OCTVOL_CHECK(levels[size_t(depth)].dims == glm::u32vec3(1));

  // Breadth-first layout, top-down; keys[i] says where node i sits in the pyramid.
  struct Key {
    int level;
    glm::u32vec3 cell;
  };
  std::vector<format::Node> nodes;
  std::vector<Key> keys;
  nodes.push_back(makeNode(levels[size_t(depth)].at(0, 0, 0)));
  keys.push_back({depth, glm::u32vec3(0)});
  for (size_t i = 0; i < nodes.size(); ++i) {
    const Key key = keys[i];
    const format::Node n = nodes[i];
    const bool split =
        key.level > 0 &&
        !(n.flags & (format::kNodeOutside | format::kNodeHomogeneous | format::kNodeAllNaN));
    if (!split) continue;
    if (nodes.size() + 8 >= format::kNoChildren)
      throw Error("the octree needs more than 2^32 nodes; use larger bricks");
    nodes[i].firstChild = uint32_t(nodes.size());
    const Level& fine = levels[size_t(key.level) - 1];
    for (int c = 0; c < 8; ++c) {
      glm::u32vec3 cell = key.cell * 2u + glm::u32vec3(c & 1, c >> 1 & 1, c >> 2 & 1);
      nodes.push_back(makeNode(fine.at(cell.x, cell.y, cell.z)));
      keys.push_back({key.level - 1, cell});
    }
  }
  return nodes;
}

}  // namespace octvol
