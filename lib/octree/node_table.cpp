#include "lib/octree/node_table.h"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>

#include "format/error.h"

namespace octvol {

namespace {

constexpr int kMaxSlabLevels = 4;  // a subtree header holds one count per level below

// The first record of a slab-level cell's subtree: its node count per level below.
struct SubtreeHeader {
  uint32_t count[kMaxSlabLevels];
};
static_assert(sizeof(SubtreeHeader) == sizeof(format::Node));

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

// Whether a node of `level` (0: a leaf cube) gets children.
bool isSplit(const format::Node& n, int level) {
  return level > 0 &&
         !(n.flags & (format::kNodeOutside | format::kNodeHomogeneous | format::kNodeAllNaN));
}

glm::u32vec3 childOffset(int c) { return glm::u32vec3(c & 1, c >> 1 & 1, c >> 2 & 1); }

glm::u32vec3 ceilShift(const glm::u32vec3& v, int k) {
  const uint64_t s = uint64_t(1) << k;
  return glm::u32vec3(uint32_t((v.x + s - 1) >> k), uint32_t((v.y + s - 1) >> k),
                      uint32_t((v.z + s - 1) >> k));
}

bool inside(const glm::u32vec3& c, const glm::u32vec3& dims) {
  return c.x < dims.x && c.y < dims.y && c.z < dims.z;
}

// A grid of value ranges with the fold the octree uses: a cell is the merge of the
// children that lie inside the volume.
struct RangeGrid {
  glm::u32vec3 dims{0};
  std::vector<LeafRange> cells;

  size_t index(const glm::u32vec3& c) const {
    return c.x + size_t(dims.x) * (c.y + size_t(dims.y) * c.z);
  }
  const LeafRange* at(const glm::u32vec3& c) const {
    return inside(c, dims) ? &cells[index(c)] : nullptr;
  }
  // The grid one level up.
  RangeGrid coarser() const {
    RangeGrid g;
    g.dims = (dims + glm::u32vec3(1)) / 2u;
    g.cells.resize(size_t(g.dims.x) * g.dims.y * g.dims.z);
    for (uint32_t z = 0; z < g.dims.z; ++z)
      for (uint32_t y = 0; y < g.dims.y; ++y)
        for (uint32_t x = 0; x < g.dims.x; ++x) {
          LeafRange r;
          bool first = true;
          for (int c = 0; c < 8; ++c) {
            const LeafRange* f = at(glm::u32vec3(x, y, z) * 2u + childOffset(c));
            if (!f) continue;
            if (first)
              r = *f, first = false;
            else
              r.merge(*f);
          }
          g.cells[g.index({x, y, z})] = r;
        }
    return g;
  }
};

}  // namespace

NodeTableBuilder::NodeTableBuilder(const glm::u32vec3& volumeDims, int leafLog2, int rootLog2,
                                   int slabLog2, const std::string& scratchFolder)
    : dims_(volumeDims),
      leafLog2_(leafLog2),
      depth_(rootLog2 - leafLog2),
      slabLevel_(slabLog2 - leafLog2),
      cells_(scratchFolder, sizeof(CellRecord), "the octree's slab cells"),
      subtrees_(scratchFolder, sizeof(format::Node), "the octree's lower levels"),
      splitCells_(scratchFolder, sizeof(SubtreeRef), "the octree's split slab cells") {
  OCTVOL_CHECK(slabLevel_ >= 0 && slabLevel_ <= depth_ && slabLevel_ <= kMaxSlabLevels);
  const glm::u32vec3 leaves = ceilShift(dims_, leafLog2_);
  slabCells_ = ceilShift(leaves, slabLevel_);
  if (slabLevel_ < depth_) {
    above_.emplace_back();
    Level& l = above_.back();
    l.dims = ceilShift(leaves, slabLevel_ + 1);
    l.cells.resize(size_t(l.dims.x) * l.dims.y * l.dims.z);
    l.filled.assign(l.cells.size(), 0);
  }
}

void NodeTableBuilder::addSlab(const LeafGrid& leaves, uint32_t z0) {
  OCTVOL_CHECK(!finished_ && leaves.leafLog2() == leafLog2_);
  const int L = slabLevel_;
  const uint32_t cz = z0 >> (leafLog2_ + L);
  OCTVOL_CHECK(cz < slabCells_.z && leaves.firstLeafZ() == cz << L);

  // The slab's own levels 0..L, with cell coordinates local to the slab.
  std::vector<RangeGrid> local(size_t(L) + 1);
  local[0].dims = leaves.dims();
  local[0].cells.reserve(size_t(leaves.dims().x) * leaves.dims().y * leaves.dims().z);
  for (uint32_t z = 0; z < leaves.dims().z; ++z)
    for (uint32_t y = 0; y < leaves.dims().y; ++y)
      for (uint32_t x = 0; x < leaves.dims().x; ++x)
        local[0].cells.push_back(leaves.at(x, y, leaves.firstLeafZ() + z));
  for (int k = 1; k <= L; ++k) local[size_t(k)] = local[size_t(k) - 1].coarser();
  const RangeGrid& top = local[size_t(L)];
  OCTVOL_CHECK(top.dims.x == slabCells_.x && top.dims.y == slabCells_.y && top.dims.z == 1);

  std::vector<CellRecord> records(size_t(top.dims.x) * top.dims.y);
  std::vector<format::Node> subtree;
  std::vector<glm::u32vec3> splitCells, nextCells;
  for (uint32_t cy = 0; cy < top.dims.y; ++cy)
    for (uint32_t cx = 0; cx < top.dims.x; ++cx) {
      const LeafRange& r = top.cells[top.index({cx, cy, 0})];
      CellRecord& rec = records[cx + size_t(top.dims.x) * cy];
      rec = CellRecord{r.min, r.max, r.nan, 0, 0, 0};
      if (!above_.empty()) {  // fold into the level above, which spans two slabs
        Level& up = above_[0];
        const size_t i = (cx / 2) + size_t(up.dims.x) * ((cy / 2) + size_t(up.dims.y) * (cz / 2));
        if (up.filled[i])
          up.cells[i].merge(r);
        else
          up.cells[i] = r, up.filled[i] = 1;
      }
      if (!isSplit(makeNode(&r), L)) continue;
      // Breadth-first below the cell, level by level: children of the split nodes.
      SubtreeHeader header{};
      subtree.assign(1, format::Node{});
      splitCells.assign(1, glm::u32vec3(cx, cy, 0));
      for (int k = L - 1; k >= 0; --k) {
        nextCells.clear();
        const RangeGrid& grid = local[size_t(k)];
        for (const glm::u32vec3& parent : splitCells)
          for (int c = 0; c < 8; ++c) {
            const glm::u32vec3 cell = parent * 2u + childOffset(c);
            const format::Node n = makeNode(grid.at(cell));
            subtree.push_back(n);
            if (isSplit(n, k)) nextCells.push_back(cell);
          }
        header.count[k] = uint32_t(8 * splitCells.size());
        belowCount_[size_t(k)] += header.count[k];
        splitCells.swap(nextCells);
      }
      std::memcpy(&subtree[0], &header, sizeof(header));
      rec.subtree = subtrees_.count();
      rec.subtreeNodes = subtree.size();
      subtrees_.append(subtree.data(), subtree.size());
    }
  cells_.append(records.data(), records.size());
}

format::StreamedTable NodeTableBuilder::table() {
  OCTVOL_CHECK(!finished_ &&
               cells_.count() == uint64_t(slabCells_.x) * slabCells_.y * slabCells_.z);
  finished_ = true;
  foldCoarse();
  total_ = aboveNodes_.size() + slabLevelCount_;
  for (uint64_t c : belowCount_) total_ += c;
  if (total_ >= format::kNoChildren)
    throw Error("the octree needs more than 2^32 nodes; use larger bricks");
  format::StreamedTable t;
  t.count = total_;
  t.produce = [this](const format::StreamedTable::Sink& sink) {
    if (!aboveNodes_.empty()) sink(aboveNodes_.data(), aboveNodes_.size());
    emitSlabLevel(sink);
    for (int k = slabLevel_ - 1; k >= 0; --k) emitBelow(k, sink);
  };
  return t;
}

// The levels above the slab level, breadth-first as they are in the file; the split
// nodes of the lowest of them are remembered with their cells, in table order.
void NodeTableBuilder::foldCoarse() {
  if (above_.empty()) {  // the slab level is the root
    CellRecord rec;
    cells_.read(0, 1, &rec);
    const LeafRange r{rec.min, rec.max, uint8_t(rec.nan)};
    root_ = makeNode(&r);
    slabLevelCount_ = 1;
    return;
  }
  std::vector<RangeGrid> grids(size_t(depth_ - slabLevel_));  // grids[k]: level L + 1 + k
  grids[0].dims = above_[0].dims;
  grids[0].cells = std::move(above_[0].cells);
  above_.clear();
  for (size_t k = 1; k < grids.size(); ++k) grids[k] = grids[k - 1].coarser();
  OCTVOL_CHECK(grids.back().dims == glm::u32vec3(1));

  struct Key {
    int level;
    glm::u32vec3 cell;
  };
  std::vector<Key> keys;
  aboveNodes_.push_back(makeNode(grids.back().at(glm::u32vec3(0))));
  keys.push_back({depth_, glm::u32vec3(0)});
  std::vector<size_t> lowestSplit;  // indices of split nodes of level L + 1
  for (size_t i = 0; i < aboveNodes_.size(); ++i) {
    const Key key = keys[i];
    if (!isSplit(aboveNodes_[i], key.level)) continue;
    if (key.level == slabLevel_ + 1) {
      lowestSplit.push_back(i);
      splitAboveCells_.push_back(key.cell);
      continue;
    }
    aboveNodes_[i].firstChild = uint32_t(aboveNodes_.size());
    const RangeGrid& fine = grids[size_t(key.level - slabLevel_ - 2)];
    for (int c = 0; c < 8; ++c) {
      const glm::u32vec3 cell = key.cell * 2u + childOffset(c);
      aboveNodes_.push_back(makeNode(fine.at(cell)));
      keys.push_back({key.level - 1, cell});
    }
  }
  if (aboveNodes_.size() + 8 * lowestSplit.size() >= format::kNoChildren)
    throw Error("the octree needs more than 2^32 nodes; use larger bricks");
  for (size_t r = 0; r < lowestSplit.size(); ++r)
    aboveNodes_[lowestSplit[r]].firstChild = uint32_t(aboveNodes_.size() + 8 * r);
  slabLevelCount_ = 8 * lowestSplit.size();
  root_ = aboveNodes_[0];
}

// The slab level: the children of the split nodes above it, from their ranges.
void NodeTableBuilder::emitSlabLevel(const format::StreamedTable::Sink& sink) {
  const uint64_t nextLevel = aboveNodes_.size() + slabLevelCount_;
  uint64_t rank = 0;
  std::vector<format::Node> out;
  auto emit = [&](const CellRecord* rec) {
    LeafRange r;
    if (rec) r = LeafRange{rec->min, rec->max, uint8_t(rec->nan)};
    format::Node n = makeNode(rec ? &r : nullptr);
    if (isSplit(n, slabLevel_)) {
      n.firstChild = uint32_t(nextLevel + 8 * rank++);
      const SubtreeRef ref{rec->subtree, rec->subtreeNodes};
      splitCells_.append(&ref, 1);
    }
    out.push_back(n);
  };
  if (splitAboveCells_.empty() && aboveNodes_.empty()) {  // the slab level is the root
    CellRecord rec;
    cells_.read(0, 1, &rec);
    emit(&rec);
  }
  const glm::u32vec3 d = slabCells_;
  for (const glm::u32vec3& parent : splitAboveCells_) {
    for (int c = 0; c < 8; ++c) {
      const glm::u32vec3 cell = parent * 2u + childOffset(c);
      if (!inside(cell, d)) {
        emit(nullptr);
        continue;
      }
      CellRecord rec;
      cells_.read(cell.x + uint64_t(d.x) * (cell.y + uint64_t(d.y) * cell.z), 1, &rec);
      emit(&rec);
    }
    if (out.size() >= 65536) {
      sink(out.data(), out.size());
      out.clear();
    }
  }
  if (!out.empty()) sink(out.data(), out.size());
  OCTVOL_CHECK(8 * rank == (slabLevel_ > 0 ? belowCount_[size_t(slabLevel_) - 1] : 0));
}

// Level k below the slab level: each split slab cell's nodes of that level, in the
// cells' table order.
void NodeTableBuilder::emitBelow(int k, const format::StreamedTable::Sink& sink) {
  uint64_t start = aboveNodes_.size() + slabLevelCount_;  // first node of level k
  for (int j = slabLevel_ - 1; j > k; --j) start += belowCount_[size_t(j)];
  const uint64_t nextLevel = start + belowCount_[size_t(k)];
  uint64_t rank = 0;
  std::vector<format::Node> subtree, out;
  std::vector<SubtreeRef> refs(4096);
  for (uint64_t first = 0; first < splitCells_.count(); first += refs.size()) {
    const uint64_t n = std::min<uint64_t>(refs.size(), splitCells_.count() - first);
    splitCells_.read(first, n, refs.data());
    for (uint64_t i = 0; i < n; ++i) {
      subtree.resize(refs[i].count);
      subtrees_.read(refs[i].first, refs[i].count, subtree.data());
      SubtreeHeader header;
      std::memcpy(&header, &subtree[0], sizeof(header));
      size_t at = 1;
      for (int j = slabLevel_ - 1; j > k; --j) at += header.count[j];
      OCTVOL_CHECK(at + header.count[k] <= subtree.size());
      for (size_t m = at; m < at + header.count[k]; ++m) {
        format::Node node = subtree[m];
        if (isSplit(node, k)) node.firstChild = uint32_t(nextLevel + 8 * rank++);
        out.push_back(node);
      }
    }
    if (!out.empty()) sink(out.data(), out.size());
    out.clear();
  }
  OCTVOL_CHECK(8 * rank == (k > 0 ? belowCount_[size_t(k) - 1] : 0));
}

}  // namespace octvol
