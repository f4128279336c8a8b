#include "lib/blocks/block_order.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <glm/common.hpp>
#include <limits>
#include <sstream>

#include "format/error.h"

namespace octvol {

namespace {

// Figure 2's order for a direction with all components positive.
constexpr int kFigure2Order[8] = {0, 1, 2, 4, 3, 5, 6, 7};

int childOf(const format::BlockRecord& b, int childLog2) {
  return int((b.x >> childLog2) & 1) | int((b.y >> childLog2) & 1) << 1 |
         int((b.z >> childLog2) & 1) << 2;
}

void visit(std::span<const format::BlockRecord> blocks, size_t first, size_t last, int log2,
           int mask, std::vector<uint32_t>& out) {
  if (first == last) return;
  if (last - first == 1 && blocks[first].log2Size == log2) {
    out.push_back(uint32_t(first));
    return;
  }
  OCTVOL_CHECK(log2 > 0);
  // Child runs: depth-first order sorts the run by child index at this level.
  size_t bounds[9];
  bounds[0] = first;
  size_t at = first;
  for (int c = 0; c < 8; ++c) {
    while (at < last && childOf(blocks[at], log2 - 1) == c) ++at;
    bounds[c + 1] = at;
  }
  OCTVOL_CHECK(at == last);
  for (int k = 0; k < 8; ++k) {
    const int c = kFigure2Order[k] ^ mask;
    visit(blocks, bounds[c], bounds[c + 1], log2 - 1, mask, out);
  }
}

// Blocks covering every voxel the selection rule could call non-empty for [lo, hi]:
// a leaf qualifies when it or one of its 26 neighbours has a value in the range, or
// the range of the 27 straddles it. Conservative, from nodes only.
std::vector<format::BlockRecord> deriveFromNodes(const format::OctvFile& file, double lo,
                                                 double hi) {
  const int leafLog2 = file.header().leafLog2;
  const uint32_t leaf = 1u << leafLog2;
  const glm::u32vec3 dims = file.dims();
  const glm::ivec3 n((dims + leaf - 1u) / leaf);
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<float> mn(size_t(n.x) * n.y * n.z, inf), mx(mn.size(), -inf);
  // Paint every node that has no children over the leaves it covers.
  struct Item {
    uint32_t node;
    glm::ivec3 origin;
    int log2;
  };
  std::vector<Item> stack{{0, glm::ivec3(0), file.header().rootLog2}};
  while (!stack.empty()) {
    Item it = stack.back();
    stack.pop_back();
    const format::Node& node = file.nodes()[it.node];
    if (node.flags & format::kNodeOutside) continue;
    if (node.firstChild != format::kNoChildren && it.log2 > leafLog2) {
      const int h = 1 << (it.log2 - 1);
      for (int c = 0; c < 8; ++c)
        stack.push_back({file.child(it.node, c),
                         it.origin + glm::ivec3(c & 1, c >> 1 & 1, c >> 2 & 1) * h, it.log2 - 1});
      continue;
    }
    if (!(node.min <= node.max)) continue;  // all NaN
    const glm::ivec3 l0 = it.origin >> leafLog2;
    const glm::ivec3 l1 = glm::min(l0 + glm::ivec3(1 << std::max(0, it.log2 - leafLog2)), n);
    for (int z = l0.z; z < l1.z; ++z)
      for (int y = l0.y; y < l1.y; ++y)
        for (int x = l0.x; x < l1.x; ++x) {
          const size_t i = (size_t(z) * n.y + y) * n.x + x;
          mn[i] = std::min(mn[i], node.min);
          mx[i] = std::max(mx[i], node.max);
        }
  }
  std::vector<uint8_t> qualifies(mn.size(), 0);
  for (int z = 0; z < n.z; ++z)
    for (int y = 0; y < n.y; ++y)
      for (int x = 0; x < n.x; ++x) {
        float a = inf, b = -inf;
        for (int dz = -1; dz <= 1; ++dz)
          for (int dy = -1; dy <= 1; ++dy)
            for (int dx = -1; dx <= 1; ++dx) {
              const int xx = x + dx, yy = y + dy, zz = z + dz;
              if (xx < 0 || yy < 0 || zz < 0 || xx >= n.x || yy >= n.y || zz >= n.z) continue;
              const size_t i = (size_t(zz) * n.y + yy) * n.x + xx;
              a = std::min(a, mn[i]);
              b = std::max(b, mx[i]);
            }
        qualifies[(size_t(z) * n.y + y) * n.x + x] = a <= hi && b >= lo;
      }
  // The qualifying leaves in depth-first order, eight of them merged into their
  // parent wherever all eight qualify (up to the brick size: the renderers split
  // larger blocks again), so a dense volume gives bricks, not millions of leaves.
  std::vector<format::BlockRecord> out;
  const int maxMerge = file.header().brickLog2 - leafLog2;
  auto leafBlock = [&](const glm::ivec3& l, int k) {
    format::BlockRecord r{};
    r.x = uint32_t(l.x) * leaf;
    r.y = uint32_t(l.y) * leaf;
    r.z = uint32_t(l.z) * leaf;
    r.log2Size = uint8_t(leafLog2 + k);
    return r;
  };
  // Appends the blocks of the octant of 2^k leaves at l; true when it is one whole
  // block of that size.
  auto visitOctant = [&](auto&& self, const glm::ivec3& l, int k) -> bool {
    if (l.x >= n.x || l.y >= n.y || l.z >= n.z) return false;
    if (k == 0) {
      if (!qualifies[(size_t(l.z) * n.y + l.y) * n.x + l.x]) return false;
      out.push_back(leafBlock(l, 0));
      return true;
    }
    const int h = 1 << (k - 1);
    const size_t first = out.size();
    bool whole = true;
    for (int c = 0; c < 8; ++c)
      whole &= self(self, l + glm::ivec3(c & 1, c >> 1 & 1, c >> 2 & 1) * h, k - 1);
    if (!whole || k > maxMerge) return false;
    out.resize(first);
    out.push_back(leafBlock(l, k));
    return true;
  };
  visitOctant(visitOctant, glm::ivec3(0), file.header().rootLog2 - leafLog2);
  return out;
}

std::string nameOf(const format::SelectionRecord& s) {
  return std::string(s.name, strnlen(s.name, sizeof(s.name)));
}

}  // namespace

std::vector<uint32_t> frontToBack(std::span<const format::BlockRecord> blocks, int rootLog2,
                                  const glm::dvec3& direction) {
  const int mask =
      (direction.x < 0 ? 1 : 0) | (direction.y < 0 ? 2 : 0) | (direction.z < 0 ? 4 : 0);
  std::vector<uint32_t> out;
  out.reserve(blocks.size());
  visit(blocks, 0, blocks.size(), rootLog2, mask, out);
  OCTVOL_CHECK(out.size() == blocks.size());
  return out;
}

ChosenSelection chooseSelection(const format::OctvFile& file, const std::string& name, double lo,
                                double hi) {
  ChosenSelection c;
  if (!name.empty()) {
    const format::SelectionRecord* s = file.findSelection(name);
    if (!s) {
      std::string have;
      for (const auto& r : file.selections()) have += (have.empty() ? "" : ", ") + nameOf(r);
      throw UsageError("--selection " + name + ": " + file.path() + " has no such selection" +
                       (have.empty() ? " (it has none)" : " (it has: " + have + ")"));
    }
    auto b = file.blocks(*s);
    c.blocks.assign(b.begin(), b.end());
    c.name = name;
    std::ostringstream os;
    os << "selection " << name << " [" << s->lo << ", " << s->hi << "]";
    c.coversSupport = !(s->lo > lo || s->hi < hi);
    if (!c.coversSupport)
      os << " does not cover the transfer function's support [" << lo << ", " << hi
         << "]: parts it leaves out are not rendered";
    c.note = os.str();
    return c;
  }
  const format::SelectionRecord* best = nullptr;
  for (const auto& s : file.selections())
    if (s.lo <= lo && s.hi >= hi && (!best || s.coveredVoxels < best->coveredVoxels)) best = &s;
  std::ostringstream os;
  if (best) {
    auto b = file.blocks(*best);
    c.blocks.assign(b.begin(), b.end());
    c.name = nameOf(*best);
    os << "selection " << c.name << " [" << best->lo << ", " << best->hi << "] covers the transfer "
       << "function's support [" << lo << ", " << hi << "]";
  } else {
    c.blocks = deriveFromNodes(file, lo, hi);
    c.name = "derived";
    c.derived = true;
    os << "no stored selection covers the transfer function's support [" << lo << ", " << hi
       << "]: derived " << c.blocks.size() << " blocks of " << (1 << file.header().leafLog2)
       << "^3 to " << (1 << std::max(file.header().brickLog2, file.header().leafLog2))
       << "^3 from the min/max nodes (store one with octbuild --range " << lo << ":" << hi << ")";
  }
  c.note = os.str();
  return c;
}

}  // namespace octvol
