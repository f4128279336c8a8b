#include "format/reader.h"

#include <algorithm>
#include <bit>
#include <cstring>
#include <glm/common.hpp>

#include "format/brick_codec.h"
#include "format/error.h"
#include "format/version.h"
#include "format/voxel_type.h"

namespace octvol::format {

namespace {

template <class T>
void fillWith(void* dst, size_t count, double value) {
  T v = T(value);
  std::fill_n(static_cast<T*>(dst), count, v);
}

int ceilLog2(uint32_t v) {
  int k = 0;
  while ((uint64_t(1) << k) < v) ++k;
  return k;
}

}  // namespace

OctvFile::OctvFile(const std::string& path) : map_(path) {}

std::unique_ptr<OctvFile> OctvFile::open(const std::string& path) {
  std::unique_ptr<OctvFile> f(new OctvFile(path));
  f->validate();
  return f;
}

template <class T>
std::span<const T> OctvFile::table(const TableRef& ref, const char* name) const {
  const std::string where = path() + ": table " + name;
  if (ref.count == 0) {
    if (ref.bytes != 0) throw FormatError(where + " is inconsistent (0 records, nonzero size)");
    return {};
  }
  if (ref.count > map_.size() / sizeof(T) || ref.bytes != ref.count * sizeof(T))
    throw FormatError(where + " has an impossible size (" + std::to_string(ref.count) +
                      " records of " + std::to_string(sizeof(T)) + " bytes in " +
                      std::to_string(ref.bytes) + ")");
  if (ref.offset < kUserBlockSize || ref.offset > map_.size() ||
      ref.bytes > map_.size() - ref.offset)
    throw FormatError(where + " lies outside the file (offset " + std::to_string(ref.offset) +
                      ", " + std::to_string(ref.bytes) + " bytes, file " +
                      std::to_string(map_.size()) + " bytes)");
  if (ref.offset % alignof(T) != 0)
    throw FormatError(where + " is misaligned at offset " + std::to_string(ref.offset));
  return {reinterpret_cast<const T*>(map_.data() + ref.offset), size_t(ref.count)};
}

void OctvFile::validate() {
  const std::string& p = path();
  if (map_.size() < sizeof(kMagic) || std::memcmp(map_.data(), kMagic, sizeof(kMagic)) != 0)
    throw FormatError(p + " is not an octvol file (no OCTVOL signature at byte 0)");
  if (map_.size() < sizeof(FileHeader))
    throw FormatError(p + " is truncated: " + std::to_string(map_.size()) +
                      " bytes, shorter than its header");
  std::memcpy(&header_, map_.data(), sizeof(FileHeader));
  const FileHeader& h = header_;
  if (h.major != kMajorVersion)
    throw FormatError(p + " has format version " + std::to_string(h.major) + "." +
                      std::to_string(h.minor) + "; this build reads major version " +
                      std::to_string(kMajorVersion) + " only (use a matching octvol release)");
  if (h.headerBytes < sizeof(FileHeader) || h.headerBytes > kUserBlockSize)
    throw FormatError(p + ": header size " + std::to_string(h.headerBytes) + " is invalid");
  if (checksum64(&h, offsetof(FileHeader, checksum)) != h.checksum)
    throw FormatError(p + ": header checksum mismatch, the file is damaged");
  if (h.fileBytes != map_.size())
    throw FormatError(p + (map_.size() < h.fileBytes ? " is truncated" : " has trailing bytes") +
                      ": header says " + std::to_string(h.fileBytes) + " bytes, found " +
                      std::to_string(map_.size()));
  if (!isKnownVoxelType(h.voxelType))
    throw FormatError(p + ": unknown voxel type code " + std::to_string(h.voxelType));
  if (!representableAs(VoxelType(h.voxelType), h.background))
    throw FormatError(p + ": background " + std::to_string(h.background) + " is not a " +
                      voxelTypeName(VoxelType(h.voxelType)) + " value");
  for (int a = 0; a < 3; ++a)
    if (h.dims[a] == 0 || h.dims[a] > (1u << 31)) throw FormatError(p + ": invalid dims in header");
  uint32_t maxDim = std::max({h.dims[0], h.dims[1], h.dims[2]});
  if (h.brickLog2 < 3 || h.brickLog2 > 7 || h.leafLog2 < 1 || h.leafLog2 > h.brickLog2 ||
      h.rootLog2 > 31 || h.rootLog2 < ceilLog2(maxDim) || h.rootLog2 < h.brickLog2)
    throw FormatError(p + ": invalid brick, leaf or root size in header");
  uint32_t b = 1u << h.brickLog2;
  for (int a = 0; a < 3; ++a)
    if (h.brickGrid[a] != (h.dims[a] + b - 1) / b)
      throw FormatError(p + ": brick grid does not match dims");

  nodes_ = table<Node>(h.nodes, "/octree/nodes");
  bricks_ = table<BrickRef>(h.bricks, "/octree/bricks");
  selections_ = table<SelectionRecord>(h.selections, "/selections/table");
  blocks_ = table<BlockRecord>(h.blocks, "/selections/blocks");
  auto prov = table<uint8_t>(h.provenance, "/provenance");
  provenance_ = std::string_view(reinterpret_cast<const char*>(prov.data()), prov.size());

  // From 1.1 on every table is checksummed: a flipped byte in a node, brick, selection
  // or block record is refused here instead of giving a wrong image.
  if (h.minor >= kMinorTableChecksums) {
    const struct {
      const TableRef& ref;
      const char* name;
    } tables[kTableCount] = {{h.nodes, "/octree/nodes"},
                             {h.bricks, "/octree/bricks"},
                             {h.selections, "/selections/table"},
                             {h.blocks, "/selections/blocks"},
                             {h.provenance, "/provenance"}};
    for (int t = 0; t < kTableCount; ++t)
      if (checksum64(map_.data() + tables[t].ref.offset, tables[t].ref.bytes) !=
          h.tableChecksums[t])
        throw FormatError(p + ": table " + tables[t].name +
                          ": checksum mismatch, the file is damaged (rebuild it with octbuild)");
  }

  if (nodes_.empty()) throw FormatError(p + ": the octree has no root node");
  // The grid is at most 2^28 per axis: two factors fit in 64 bits, three may not.
  const uint64_t bricksPerLayer = uint64_t(h.brickGrid[0]) * h.brickGrid[1];
  if (bricks_.size() % bricksPerLayer != 0 || bricks_.size() / bricksPerLayer != h.brickGrid[2])
    throw FormatError(p + ": brick index holds " + std::to_string(bricks_.size()) +
                      " entries, dims need " + std::to_string(h.brickGrid[0]) + " x " +
                      std::to_string(h.brickGrid[1]) + " x " + std::to_string(h.brickGrid[2]));
  validateNodes();
  // Checking read every table once; the pages go back to the page cache (a large
  // volume's node table is hundreds of MiB) and come back where they are used.
  releaseTables();
}

void OctvFile::releaseTables() const {
  const FileHeader& h = header_;
  for (const TableRef* ref : {&h.nodes, &h.bricks, &h.selections, &h.blocks, &h.provenance})
    map_.release(ref->offset, ref->bytes);
}

// Breadth-first storage means the parents, in index order, own the consecutive groups
// of 8 that follow the root. Checking exactly that makes the table a tree (every node
// but the root is the child of one earlier node), so a traversal visits each node at
// most once: no loop, and no shared subtree that would multiply the work. Levels
// follow from the same order, which checks the header's root and leaf sizes against
// the tree: a node has children exactly when it is larger than a leaf and is neither
// outside, homogeneous nor all NaN.
void OctvFile::validateNodes() const {
  const std::string where = path() + ": table /octree/nodes is damaged: node ";
  uint64_t next = 1;      // index where the next parent's children must begin
  uint64_t levelEnd = 1;  // nodes [.., levelEnd) lie at `level`
  int level = header_.rootLog2;
  for (size_t i = 0; i < nodes_.size(); ++i) {
    if (i > 0 && i >= next) throw FormatError(where + std::to_string(i) + " is no node's child");
    if (i == levelEnd) {  // the children of the level above start here
      levelEnd = next;
      --level;
    }
    const Node& n = nodes_[i];
    const bool leafLike = level <= header_.leafLog2 ||
                          (n.flags & (kNodeOutside | kNodeHomogeneous | kNodeAllNaN)) != 0;
    if (n.firstChild == kNoChildren) {
      if (!leafLike)
        throw FormatError(where + std::to_string(i) + " of edge 2^" + std::to_string(level) +
                          " lacks children (do the header's root and leaf sizes match it?)");
      continue;
    }
    if (leafLike)
      throw FormatError(where + std::to_string(i) + " of edge 2^" + std::to_string(level) +
                        " has children it cannot have");
    if (n.firstChild != next || next + 8 > nodes_.size())
      throw FormatError(where + std::to_string(i) + " has an invalid child index " +
                        std::to_string(n.firstChild));
    next += 8;
  }
}

glm::u32vec3 OctvFile::brickGrid() const {
  return {header_.brickGrid[0], header_.brickGrid[1], header_.brickGrid[2]};
}

size_t OctvFile::brickBytes() const {
  size_t b = brickSize();
  return b * b * b * voxelBytes(voxelType());
}

std::span<const BlockRecord> OctvFile::blocks(const SelectionRecord& s) const {
  const std::string name(s.name, strnlen(s.name, sizeof(s.name)));
  if (s.blockBegin > blocks_.size() || s.blockCount > blocks_.size() - s.blockBegin)
    throw FormatError(path() + ": selection '" + name +
                      "': its blocks lie outside the table /selections/blocks, the file is "
                      "damaged");
  const auto run = blocks_.subspan(size_t(s.blockBegin), size_t(s.blockCount));
  // Renderers rely on the SPEC's promises (aligned octants inside the volume, in
  // depth-first order, no overlap) to sort blocks and index per-size tables.
  const int maxLog2 = std::min<int>(kMaxBlockLog2, header_.rootLog2);
  for (size_t i = 0; i < run.size(); ++i) {
    const BlockRecord& b = run[i];
    const auto damaged = [&](const char* what) {
      return FormatError(path() + ": selection '" + name + "': block " + std::to_string(i) +
                         " in /selections/blocks " + what + ", the file is damaged");
    };
    if (b.log2Size < kMinBlockLog2 || b.log2Size > maxLog2) throw damaged("has an invalid size");
    const uint32_t mask = (1u << b.log2Size) - 1;
    if ((b.x & mask) || (b.y & mask) || (b.z & mask)) throw damaged("is not aligned to its size");
    if (b.x >= header_.dims[0] || b.y >= header_.dims[1] || b.z >= header_.dims[2])
      throw damaged("lies outside the volume");
    if (i == 0) continue;
    // The highest bit where two corners differ is the level at which the blocks part:
    // the later one must lie in a later child there, and neither may span that level.
    const BlockRecord& a = run[i - 1];
    const uint32_t diff = (a.x ^ b.x) | (a.y ^ b.y) | (a.z ^ b.z);
    if (diff == 0) throw damaged("repeats the block before it");
    const int level = std::bit_width(diff) - 1;
    const auto childAt = [level](const BlockRecord& r) {
      return (r.x >> level & 1) | (r.y >> level & 1) << 1 | (r.z >> level & 1) << 2;
    };
    if (a.log2Size > level || b.log2Size > level) throw damaged("overlaps the block before it");
    if (childAt(b) < childAt(a)) throw damaged("is out of depth-first order");
  }
  return run;
}

const SelectionRecord* OctvFile::findSelection(std::string_view name) const {
  for (const SelectionRecord& s : selections_)
    if (name == std::string_view(s.name, strnlen(s.name, sizeof(s.name)))) return &s;
  return nullptr;
}

uint64_t OctvFile::brickIndex(const glm::u32vec3& brick) const {
  glm::u32vec3 g = brickGrid();
  return brick.x + uint64_t(g.x) * (brick.y + uint64_t(g.y) * brick.z);
}

void OctvFile::releaseBrick(uint64_t i) const {
  if (i >= bricks_.size()) return;
  const BrickRef& r = bricks_[i];
  if (!(r.flags & kBrickFill)) map_.release(r.offset, r.bytes);
}

void OctvFile::readBrick(uint64_t i, void* dst) const {
  if (i >= bricks_.size())
    throw FormatError(path() + ": brick " + std::to_string(i) + " does not exist");
  const BrickRef& r = bricks_[i];
  const size_t bytes = brickBytes();
  if (r.flags & kBrickFill) {
    size_t n = bytes / voxelBytes(voxelType());
    switch (voxelType()) {
      case VoxelType::kUInt8:
        fillWith<uint8_t>(dst, n, header_.background);
        break;
      case VoxelType::kUInt16:
        fillWith<uint16_t>(dst, n, header_.background);
        break;
      case VoxelType::kInt16:
        fillWith<int16_t>(dst, n, header_.background);
        break;
      case VoxelType::kFloat32:
        fillWith<float>(dst, n, header_.background);
        break;
    }
    return;
  }
  const std::string where = path() + ": brick " + std::to_string(i);
  if (r.bytes == 0 || r.bytes > maxFrameBytes(bytes) || r.offset < kUserBlockSize ||
      r.offset > map_.size() || r.bytes > map_.size() - r.offset)
    throw FormatError(where + " lies outside the file or has an impossible size");
  decompressBrick(map_.data() + r.offset, r.bytes, r.checksum, dst, bytes, where);
}

uint32_t OctvFile::child(uint32_t i, int c) const {
  OCTVOL_DCHECK(i < nodes_.size() && c >= 0 && c < 8);
  uint32_t first = nodes_[i].firstChild;
  if (first == kNoChildren) return kNoChildren;
  if (first <= i || uint64_t(first) + 8 > nodes_.size())
    throw FormatError(path() + ": table /octree/nodes is damaged: node " + std::to_string(i) +
                      " has an invalid child index");
  return first + uint32_t(c);
}

glm::u32vec3 brickExtent(const OctvFile& f, const glm::u32vec3& brick) {
  glm::u32vec3 d = f.dims();
  uint32_t b = f.brickSize();
  glm::u32vec3 o = brick * b;
  return glm::min(glm::u32vec3(b), d - o);
}

}  // namespace octvol::format
