#include "lib/blocks/block_order.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <glm/common.hpp>
#include <glm/vector_relational.hpp>
#include <limits>
#include <sstream>
#include <utility>

#include "format/error.h"
#include "format/value_scaling.h"

namespace octvol {

namespace {

// Figure 2's order for a direction with all components positive.
constexpr int kFigure2Order[8] = {0, 1, 2, 4, 3, 5, 6, 7};

int childOf(const format::BlockRecord& b, int childLog2) {
  return int((b.x >> childLog2) & 1) | int((b.y >> childLog2) & 1) << 1 |
         int((b.z >> childLog2) & 1) << 2;
}

// The Figure 2 mask for the octant of edge 2^log2 holding block b: a bit per axis
// whose high half the rays meet first. The halves meet at the octant's low corner
// plus half an edge, in voxel indices: half a voxel less in volume coordinates.
int childMask(const RaySource& rays, const format::BlockRecord& b, int log2) {
  const uint32_t edge = uint32_t(1) << log2, below = ~(edge - 1);
  const glm::dvec3 middle =
      glm::dvec3(b.x & below, b.y & below, b.z & below) + double(edge / 2) - 0.5;
  int mask = 0;
  for (int a = 0; a < 3; ++a)
    if (!rays.lowFirst(a, middle[a])) mask |= 1 << a;
  return mask;
}

void visit(std::span<const format::BlockRecord> blocks, size_t first, size_t last, int log2,
           const RaySource& rays, int mask, std::vector<uint32_t>& out) {
  if (first == last) return;
  if (last - first == 1 && blocks[first].log2Size == log2) {
    out.push_back(uint32_t(first));
    return;
  }
  OCTVOL_CHECK(log2 > 0);
  if (rays.eye) mask = childMask(rays, blocks[first], log2);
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
    visit(blocks, bounds[c], bounds[c + 1], log2 - 1, rays, mask, out);
  }
}

// Blocks covering every voxel the selection rule could call non-empty for [lo, hi]:
// a leaf qualifies when it or one of its 26 neighbours has a value in the range, or
// the range of the 27 straddles it. Conservative, from nodes only. A leaf's range is
// that of the node without children (or of leaf size) covering it.
//
// Memory and time follow the tree and the blocks found, not the volume: an octant is
// skipped whole when the nodes around it (it and one leaf more on each side) hold no
// value meeting the range in their min/max, taken whole when it lies in one node
// whose range meets it, and split otherwise (a 137 G-voxel volume of one value costs
// one node visit, not a per-leaf grid of gigabytes).
class NodeDerivation {
 public:
  NodeDerivation(const format::OctvFile& file, double lo, double hi)
      : file_(file), lo_(lo), hi_(hi), leafLog2_(file.header().leafLog2) {
    const uint32_t leaf = 1u << leafLog2_;
    const glm::u32vec3 dims = file.dims();
    n_ = glm::ivec3((dims + leaf - 1u) / leaf);
    maxMerge_ = file.header().brickLog2 - leafLog2_;
    rootK_ = std::max(0, file.header().rootLog2 - leafLog2_);
  }

  std::vector<format::BlockRecord> run() {
    if (!file_.nodes().empty()) visit(glm::ivec3(0), rootK_, 0, false);
    return std::move(out_);
  }

 private:
  struct Range {
    float a = std::numeric_limits<float>::infinity(), b = -std::numeric_limits<float>::infinity();
    void add(const format::Node& node) {
      if (!(node.min <= node.max)) return;  // all NaN (or outside): no value
      a = std::min(a, node.min);
      b = std::max(b, node.max);
    }
  };
  // Whether `node` (covering 2^k leaves a side) is read as a whole: no children, or
  // of leaf size.
  bool terminal(uint32_t node, int k) const {
    return k == 0 || file_.nodes()[node].firstChild == format::kNoChildren;
  }
  // The min/max of the leaves of [elo, ehi) (leaf indices, clipped to the grid) that
  // the subtree of `node` at `origin` (2^k leaves a side) covers.
  void query(uint32_t node, const glm::ivec3& origin, int k, const glm::ivec3& elo,
             const glm::ivec3& ehi, Range& r) const {
    const glm::ivec3 end = origin + (1 << k);
    if (glm::any(glm::lessThanEqual(end, elo)) || glm::any(glm::greaterThanEqual(origin, ehi)))
      return;
    const format::Node& nd = file_.nodes()[node];
    if (nd.flags & format::kNodeOutside) return;
    const bool inside =
        glm::all(glm::greaterThanEqual(origin, elo)) && glm::all(glm::lessThanEqual(end, ehi));
    if (terminal(node, k) || inside) {
      r.add(nd);  // an inner node's min and max are its subtree's
      return;
    }
    const int h = 1 << (k - 1);
    for (int c = 0; c < 8; ++c)
      query(file_.child(node, c), origin + glm::ivec3(c & 1, c >> 1 & 1, c >> 2 & 1) * h, k - 1,
            elo, ehi, r);
  }
  format::BlockRecord block(const glm::ivec3& l, int k) const {
    format::BlockRecord r{};
    r.x = uint32_t(l.x) << leafLog2_;
    r.y = uint32_t(l.y) << leafLog2_;
    r.z = uint32_t(l.z) << leafLog2_;
    r.log2Size = uint8_t(leafLog2_ + k);
    return r;
  }
  // Every leaf of the octant qualifies: its blocks of at most 2^maxMerge leaves, in
  // depth-first order; true when it is one block.
  bool whole(const glm::ivec3& l, int k) {
    if (k == 0 || k <= maxMerge_) {
      out_.push_back(block(l, k));
      return true;
    }
    const int h = 1 << (k - 1);
    for (int c = 0; c < 8; ++c) whole(l + glm::ivec3(c & 1, c >> 1 & 1, c >> 2 & 1) * h, k - 1);
    return false;
  }
  // Appends the blocks of the octant of 2^k leaves at l, whose node is `node` (or,
  // with `inTerminal`, the node without children holding it); true when it is one
  // whole block of that size.
  bool visit(const glm::ivec3& l, int k, uint32_t node, bool inTerminal) {
    if (glm::any(glm::greaterThanEqual(l, n_))) return false;
    const glm::ivec3 size(1 << k);
    Range around;
    query(0, glm::ivec3(0), rootK_, glm::max(l - 1, glm::ivec3(0)), glm::min(l + size + 1, n_),
          around);
    if (!(around.a <= hi_ && around.b >= lo_)) return false;  // no leaf of it qualifies
    if (k == 0) {
      out_.push_back(block(l, 0));
      return true;
    }
    const format::Node& nd = file_.nodes()[node];
    const bool term = inTerminal || terminal(node, k);
    if (term && !(nd.flags & format::kNodeOutside) && nd.min <= hi_ && nd.max >= lo_ &&
        glm::all(glm::lessThanEqual(l + size, n_)))
      return whole(l, k);  // each leaf's own range meets [lo, hi]
    const int h = 1 << (k - 1);
    const size_t first = out_.size();
    bool all = true;
    for (int c = 0; c < 8; ++c)
      all &= visit(l + glm::ivec3(c & 1, c >> 1 & 1, c >> 2 & 1) * h, k - 1,
                   term ? node : file_.child(node, c), term);
    if (!all || k > maxMerge_) return false;
    out_.resize(first);
    out_.push_back(block(l, k));
    return true;
  }

  const format::OctvFile& file_;
  const double lo_, hi_;
  const int leafLog2_;
  glm::ivec3 n_;
  int maxMerge_ = 0, rootK_ = 0;
  std::vector<format::BlockRecord> out_;
};

std::vector<format::BlockRecord> deriveFromNodes(const format::OctvFile& file, double lo,
                                                 double hi) {
  return NodeDerivation(file, lo, hi).run();
}

std::string nameOf(const format::SelectionRecord& s) {
  return std::string(s.name, strnlen(s.name, sizeof(s.name)));
}

}  // namespace

RaySource raysOf(const ViewGrid& grid) {
  RaySource rays{glm::dvec3(grid.ez), std::nullopt};
  if (grid.perspective) rays.eye = grid.eyeD;
  return rays;
}

std::vector<uint32_t> frontToBack(std::span<const format::BlockRecord> blocks, int rootLog2,
                                  const RaySource& rays) {
  int mask = 0;  // a parallel view's, the same for every octant
  for (int a = 0; a < 3; ++a)
    if (!rays.lowFirst(a, 0)) mask |= 1 << a;
  std::vector<uint32_t> out;
  out.reserve(blocks.size());
  visit(blocks, 0, blocks.size(), rootLog2, rays, mask, out);
  OCTVOL_CHECK(out.size() == blocks.size());
  return out;
}

namespace {

// "[a, b]": the stored range [lo, hi] in the file's real units, as --range and
// transfer functions give them.
std::string realRange(const format::OctvFile& file, double lo, double hi) {
  const auto [a, b] = format::valueScaling(file.header()).realRange(lo, hi);
  std::ostringstream os;
  os << "[" << a << ", " << b << "]";
  return os.str();
}

}  // namespace

// Whether the stored selection [s.lo, s.hi] holds every sample valued in [lo, hi]. For
// integer voxels it holds (ceil(s.lo) - 1, floor(s.hi) + 1): a sample between two
// integers n and n + 1 blends a voxel at most n with one at least n + 1, and when the
// selection starts at n + 1 that voxel is in it or above it (the neighbourhood then
// straddles the range: region_selector.h); so is the end. Float voxels hold [s.lo, s.hi].
bool selectionCovers(const format::SelectionRecord& s, bool integral, double lo, double hi) {
  if (!integral) return s.lo <= lo && s.hi >= hi;
  return std::ceil(double(s.lo)) - 1 < lo && std::floor(double(s.hi)) + 1 > hi;
}

// The narrowest integer range whose selection covers [lo, hi] by that rule.
std::pair<double, double> integralCover(double lo, double hi) {
  return {std::ceil(lo + 1) - 1, std::floor(hi - 1) + 1};
}

ChosenSelection chooseSelection(const format::OctvFile& file, const std::string& name, double lo,
                                double hi) {
  ChosenSelection c;
  const bool integral = file.voxelType() != format::VoxelType::kFloat32;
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
    os << "selection " << name << " " << realRange(file, s->lo, s->hi);
    c.coversSupport = selectionCovers(*s, integral, lo, hi);
    if (!c.coversSupport)
      os << " does not cover the transfer function's support " << realRange(file, lo, hi)
         << ": parts it leaves out are not rendered";
    c.note = os.str();
    return c;
  }
  const format::SelectionRecord* best = nullptr;
  for (const auto& s : file.selections())
    if (selectionCovers(s, integral, lo, hi) && (!best || s.coveredVoxels < best->coveredVoxels))
      best = &s;
  std::ostringstream os;
  if (best) {
    auto b = file.blocks(*best);
    c.blocks.assign(b.begin(), b.end());
    c.name = nameOf(*best);
    os << "selection " << c.name << " " << realRange(file, best->lo, best->hi)
       << " covers the transfer function's support " << realRange(file, lo, hi);
  } else {
    c.blocks = deriveFromNodes(file, lo, hi);
    c.name = "derived";
    c.derived = true;
    os << "no stored selection covers the transfer function's support " << realRange(file, lo, hi)
       << ": derived " << c.blocks.size() << " blocks of " << (1 << file.header().leafLog2)
       << "^3 to " << (1 << std::max(file.header().brickLog2, file.header().leafLog2))
       << "^3 from the min/max nodes (store one with octbuild --range ";
    const auto [a, b] = integral ? integralCover(lo, hi) : std::pair<double, double>{lo, hi};
    const auto [realA, realB] = format::valueScaling(file.header()).realRange(a, b);
    os << realA << ":" << realB << ")";
  }
  c.note = os.str();
  return c;
}

}  // namespace octvol
