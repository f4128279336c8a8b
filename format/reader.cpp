#include "format/reader.h"

#include <algorithm>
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

// Whether corner a comes before corner b in depth-first (Morton) order, for any
// 32-bit corners: the axis whose coordinates differ in the highest bit decides, z
// before y before x on a tie (z holds the highest bit of each interleaved triple).
bool mortonBefore(const BlockRecord& a, const BlockRecord& b) {
  const uint32_t ca[3] = {a.x, a.y, a.z}, cb[3] = {b.x, b.y, b.z};
  auto highestBitBelow = [](uint32_t p, uint32_t q) { return p < q && p < (p ^ q); };
  int axis = 2;
  for (int k : {1, 0})
    if (highestBitBelow(ca[axis] ^ cb[axis], ca[k] ^ cb[k])) axis = k;
  return ca[axis] < cb[axis];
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
  for (int a = 0; a < 3; ++a)
    if (h.dims[a] == 0 || h.dims[a] > (1u << 31))
      throw FormatError(p + ": invalid dims in header");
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
  if (nodes_.empty()) throw FormatError(p + ": the octree has no root node");
  uint64_t expectBricks = uint64_t(h.brickGrid[0]) * h.brickGrid[1] * h.brickGrid[2];
  if (bricks_.size() != expectBricks)
    throw FormatError(p + ": brick index holds " + std::to_string(bricks_.size()) +
                      " entries, dims need " + std::to_string(expectBricks));
}

glm::u32vec3 OctvFile::brickGrid() const {
  return {header_.brickGrid[0], header_.brickGrid[1], header_.brickGrid[2]};
}

size_t OctvFile::brickBytes() const {
  size_t b = brickSize();
  return b * b * b * voxelBytes(voxelType());
}

std::span<const BlockRecord> OctvFile::blocks(const SelectionRecord& s) const {
  if (s.blockBegin > blocks_.size() || s.blockCount > blocks_.size() - s.blockBegin)
    throw FormatError(path() + ": selection's blocks lie outside the block table");
  const auto b = blocks_.subspan(size_t(s.blockBegin), size_t(s.blockCount));
  // Renderers size and place their arrays by these records, and sort them assuming
  // depth-first order: an edge out of range, a corner off its edge's grid or outside
  // the volume, or a block not after the previous one's octant breaks them.
  for (size_t i = 0; i < b.size(); ++i) {
    const BlockRecord& r = b[i];
    const bool sizeOk = r.log2Size >= kMinBlockLog2 && r.log2Size <= kMaxBlockLog2;
    const uint32_t mask = sizeOk ? (1u << r.log2Size) - 1 : 0;
    bool ok = sizeOk && ((r.x | r.y | r.z) & mask) == 0 && r.x < header_.dims[0] &&
              r.y < header_.dims[1] && r.z < header_.dims[2];
    if (ok && i > 0) {
      const BlockRecord& q = b[i - 1];
      const int k = q.log2Size;
      const bool insidePrevious = (r.x >> k) == (q.x >> k) && (r.y >> k) == (q.y >> k) &&
                                  (r.z >> k) == (q.z >> k);
      ok = mortonBefore(q, r) && !insidePrevious;
    }
    if (!ok)
      throw FormatError(path() + ": block record " + std::to_string(s.blockBegin + i) +
                        " has an invalid size or corner, or is out of depth-first order; the "
                        "file is damaged");
  }
  return b;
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

void OctvFile::readBrick(uint64_t i, void* dst) const {
  if (i >= bricks_.size()) throw FormatError(path() + ": brick " + std::to_string(i) + " does not exist");
  const BrickRef& r = bricks_[i];
  const size_t bytes = brickBytes();
  if (r.flags & kBrickFill) {
    size_t n = bytes / voxelBytes(voxelType());
    switch (voxelType()) {
      case VoxelType::kUInt8: fillWith<uint8_t>(dst, n, header_.background); break;
      case VoxelType::kUInt16: fillWith<uint16_t>(dst, n, header_.background); break;
      case VoxelType::kInt16: fillWith<int16_t>(dst, n, header_.background); break;
      case VoxelType::kFloat32: fillWith<float>(dst, n, header_.background); break;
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
    throw FormatError(path() + ": node " + std::to_string(i) + " has an invalid child index");
  return first + uint32_t(c);
}

glm::u32vec3 brickExtent(const OctvFile& f, const glm::u32vec3& brick) {
  glm::u32vec3 d = f.dims();
  uint32_t b = f.brickSize();
  glm::u32vec3 o = brick * b;
  return glm::min(glm::u32vec3(b), d - o);
}

}  // namespace octvol::format
