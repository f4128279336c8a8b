#include "lib/blocks/block_partition.h"

#include <algorithm>
#include <cmath>

#include "format/error.h"

namespace octvol {

namespace {

// Voxels of `b` inside `clip` (its sample box's volume).
double clippedVoxels(const format::BlockRecord& b, const ClipBox& clip) {
  const ClipBox box = blockBox(b, clip);
  double v = 1;
  for (int a = 0; a < 3; ++a) v *= std::max(0.0, double(box.hi[a]) - double(box.lo[a]));
  return v;
}

}  // namespace

BlockPartition::BlockPartition(std::span<const format::BlockRecord> blocks, const ClipBox& clip,
                               int brickLog2, const glm::ivec3& grid, int parts)
    : brickLog2_(brickLog2) {
  OCTVOL_CHECK(parts >= 1);
  // One item per brick holding blocks, with their summed cost.
  std::vector<Item> items;
  items.reserve(blocks.size());
  for (const format::BlockRecord& b : blocks) {
    const glm::ivec3 brick = glm::ivec3(int(b.x), int(b.y), int(b.z)) >> brickLog2;
    const double c = clippedVoxels(b, clip) + kBlockCost;
    if (!items.empty() && items.back().brick == brick)
      items.back().cost += c;  // blocks of a brick are consecutive in depth-first order
    else
      items.push_back({brick, c});
  }
  boxes_.resize(size_t(parts));
  costs_.assign(size_t(parts), 0.0);
  nodes_.reserve(size_t(2 * parts));
  build({glm::ivec3(0), grid}, items, 0, items.size(), 0, parts);
}

int BlockPartition::build(const BrickBox& box, std::vector<Item>& items, size_t first, size_t last,
                          int part, int parts) {
  const int id = int(nodes_.size());
  nodes_.push_back({});
  double total = 0;
  for (size_t i = first; i < last; ++i) total += items[i].cost;
  if (parts == 1) {
    nodes_[size_t(id)].part = part;
    boxes_[size_t(part)] = box;
    costs_[size_t(part)] = total;
    return id;
  }
  const int lowParts = parts / 2;
  const double want = total * double(lowParts) / double(parts);
  // The cut (axis, plane) whose low side's cost is nearest the low side's share;
  // among equals, the longest axis, then the plane nearest that share of the box.
  int axis = -1, plane = 0;
  double bestMiss = 0, bestLength = 0, bestOff = 0;
  for (int a = 0; a < 3; ++a) {
    const int length = box.hi[a] - box.lo[a];
    if (length < 2) continue;
    std::vector<double> slice(size_t(length), 0.0);
    for (size_t i = first; i < last; ++i)
      slice[size_t(items[i].brick[a] - box.lo[a])] += items[i].cost;
    double below = 0;
    const double spatial = double(length) * lowParts / parts;
    for (int c = 1; c < length; ++c) {
      below += slice[size_t(c - 1)];
      const double miss = std::abs(below - want), off = std::abs(double(c) - spatial);
      const bool better =
          axis < 0 || miss < bestMiss ||
          (miss == bestMiss && (length > bestLength || (length == bestLength && off < bestOff)));
      if (better)
        axis = a, plane = box.lo[a] + c, bestMiss = miss, bestLength = length, bestOff = off;
    }
  }
  BrickBox lowBox = box, highBox = box;
  size_t middle = last;
  if (axis >= 0) {
    lowBox.hi[axis] = plane;
    highBox.lo[axis] = plane;
    middle = size_t(std::partition(items.begin() + std::ptrdiff_t(first),
                                   items.begin() + std::ptrdiff_t(last),
                                   [&](const Item& it) { return it.brick[axis] < plane; }) -
                    items.begin());
  } else {
    // One brick: it cannot be cut; the high side's parts are empty.
    axis = 0;
    plane = box.hi.x;
    highBox.lo = highBox.hi = box.hi;
  }
  nodes_[size_t(id)].axis = axis;
  nodes_[size_t(id)].plane = plane;
  const int low = build(lowBox, items, first, middle, part, lowParts);
  const int high = build(highBox, items, middle, last, part + lowParts, parts - lowParts);
  nodes_[size_t(id)].low = low;
  nodes_[size_t(id)].high = high;
  return id;
}

int BlockPartition::partOf(const glm::ivec3& brick) const {
  int n = 0;
  while (nodes_[size_t(n)].axis >= 0) {
    const Node& node = nodes_[size_t(n)];
    n = brick[node.axis] < node.plane ? node.low : node.high;
  }
  return nodes_[size_t(n)].part;
}

std::vector<int> BlockPartition::frontToBack(const RaySource& rays) const {
  std::vector<int> out;
  out.reserve(boxes_.size());
  order(0, rays, out);
  return out;
}

void BlockPartition::order(int n, const RaySource& rays, std::vector<int>& out) const {
  const Node& node = nodes_[size_t(n)];
  if (node.axis < 0) {
    out.push_back(node.part);
    return;
  }
  // The cut between bricks plane - 1 and plane, in volume coordinates (blockBox()'s).
  const double at = double(int64_t(node.plane) << brickLog2_) - 0.5;
  const bool lowFirst = rays.lowFirst(node.axis, at);
  order(lowFirst ? node.low : node.high, rays, out);
  order(lowFirst ? node.high : node.low, rays, out);
}

}  // namespace octvol
