#include "format/reader.h"

#include <algorithm>
#include <bit>
#include <cmath>
#include <cstring>
#include <glm/common.hpp>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>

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

// The header extension T at `offset` of the mapped file `map` with header `h`, once the
// header is long enough to hold it and its checksum matches; `what` names it in the
// error ("world extension (bytes 344..455)").
template <class T>
T readExtension(const MappedFile& map, const FileHeader& h, size_t offset, const char* what) {
  if (h.headerBytes < offset + sizeof(T))
    throw FormatError(map.path() + ": header size " + std::to_string(h.headerBytes) +
                      " is too small for format 1." + std::to_string(h.minor) +
                      ", the file is damaged");
  T ext;
  std::memcpy(&ext, map.data() + offset, sizeof(ext));
  if (checksum64(&ext, offsetof(T, checksum)) != ext.checksum)
    throw FormatError(map.path() + ": " + what + " checksum mismatch, the file is damaged");
  return ext;
}

}  // namespace

OctvFile::OctvFile(const std::string& path) : map_(std::make_shared<const MappedFile>(path)) {}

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
  if (ref.count > map_->size() / sizeof(T) || ref.bytes != ref.count * sizeof(T))
    throw FormatError(where + " has an impossible size (" + std::to_string(ref.count) +
                      " records of " + std::to_string(sizeof(T)) + " bytes in " +
                      std::to_string(ref.bytes) + ")");
  if (ref.offset < kUserBlockSize || ref.offset > map_->size() ||
      ref.bytes > map_->size() - ref.offset)
    throw FormatError(where + " lies outside the file (offset " + std::to_string(ref.offset) +
                      ", " + std::to_string(ref.bytes) + " bytes, file " +
                      std::to_string(map_->size()) + " bytes)");
  if (ref.offset % alignof(T) != 0)
    throw FormatError(where + " is misaligned at offset " + std::to_string(ref.offset));
  return {reinterpret_cast<const T*>(map_->data() + ref.offset), size_t(ref.count)};
}

void OctvFile::validate() {
  const std::string& p = path();
  if (map_->size() < sizeof(kMagic) || std::memcmp(map_->data(), kMagic, sizeof(kMagic)) != 0)
    throw FormatError(p + " is not an octvol file (no OCTVOL signature at byte 0)");
  if (map_->size() < sizeof(FileHeader))
    throw FormatError(p + " is truncated: " + std::to_string(map_->size()) +
                      " bytes, shorter than its header");
  std::memcpy(&header_, map_->data(), sizeof(FileHeader));
  const FileHeader& h = header_;
  if (h.major != kMajorVersion)
    throw FormatError(p + " has format version " + std::to_string(h.major) + "." +
                      std::to_string(h.minor) + "; this build reads major version " +
                      std::to_string(kMajorVersion) + " only (use a matching octvol release)");
  if (h.headerBytes < sizeof(FileHeader) || h.headerBytes > kUserBlockSize)
    throw FormatError(p + ": header size " + std::to_string(h.headerBytes) + " is invalid");
  if (checksum64(&h, offsetof(FileHeader, checksum)) != h.checksum)
    throw FormatError(p + ": header checksum mismatch, the file is damaged");
  if (h.fileBytes != map_->size())
    throw FormatError(p + (map_->size() < h.fileBytes ? " is truncated" : " has trailing bytes") +
                      ": header says " + std::to_string(h.fileBytes) + " bytes, found " +
                      std::to_string(map_->size()));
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

  validateTables("");
  validateWorld();
  validateValues();
  validateLevels();
  // Checking read every table once; the pages go back to the page cache (a large
  // volume's node table is hundreds of MiB) and come back where they are used.
  releaseTables();
}

// The tables the header points to: in the file, checksummed (from 1.1), a root node,
// one brick entry per brick of the grid, and the nodes one breadth-first tree.
void OctvFile::validateTables(const char* prefix) {
  const std::string& p = path();
  const FileHeader& h = header_;
  const std::string pre = prefix;
  const std::string names[kTableCount] = {level_ == 0 ? "/octree/nodes" : pre + "nodes",
                                          level_ == 0 ? "/octree/bricks" : pre + "bricks",
                                          level_ == 0 ? "/selections/table" : pre + "selections",
                                          level_ == 0 ? "/selections/blocks" : pre + "blocks",
                                          "/provenance"};
  nodes_ = table<Node>(h.nodes, names[kTableNodes].c_str());
  bricks_ = table<BrickRef>(h.bricks, names[kTableBricks].c_str());
  selections_ = table<SelectionRecord>(h.selections, names[kTableSelections].c_str());
  blocks_ = table<BlockRecord>(h.blocks, names[kTableBlocks].c_str());
  auto prov = table<uint8_t>(h.provenance, "/provenance");
  provenance_ = std::string_view(reinterpret_cast<const char*>(prov.data()), prov.size());

  // From 1.1 on every table is checksummed: a flipped byte in a node, brick, selection
  // or block record is refused here instead of giving a wrong image.
  if (h.minor >= kMinorTableChecksums) {
    const TableRef* refs[kTableCount] = {&h.nodes, &h.bricks, &h.selections, &h.blocks,
                                         &h.provenance};
    for (int t = 0; t < kTableCount; ++t)
      if (checksum64(map_->data() + refs[t]->offset, refs[t]->bytes) != h.tableChecksums[t])
        throw FormatError(p + ": table " + names[t] +
                          ": checksum mismatch, the file is damaged (rebuild it with octbuild)");
  }

  if (nodes_.empty()) throw FormatError(p + ": " + names[kTableNodes] + " has no root node");
  // The grid is at most 2^28 per axis: two factors fit in 64 bits, three may not.
  const uint64_t bricksPerLayer = uint64_t(h.brickGrid[0]) * h.brickGrid[1];
  if (bricks_.size() % bricksPerLayer != 0 || bricks_.size() / bricksPerLayer != h.brickGrid[2])
    throw FormatError(p + ": " + names[kTableBricks] + " holds " + std::to_string(bricks_.size()) +
                      " entries, dims need " + std::to_string(h.brickGrid[0]) + " x " +
                      std::to_string(h.brickGrid[1]) + " x " + std::to_string(h.brickGrid[2]));
  validateNodes();
}

// Format 1.3's world extension: a finite, invertible affine and a known unit.
void OctvFile::validateWorld() {
  const FileHeader& h = header_;
  world_.affine = glm::dmat4(1.0);
  for (int a = 0; a < 3; ++a) world_.affine[a][a] = h.spacing[a];
  if (h.minor < kMinorWorld) return;
  const std::string& p = path();
  const auto w = readExtension<WorldExtension>(*map_, h, kWorldExtensionOffset,
                                               "world extension (bytes 344..455)");
  if (w.spaceUnit > uint8_t(SpaceUnit::kMicrometre) || w.oriented > 1)
    throw FormatError(p +
                      ": world extension holds an unknown space unit or flag, the file is damaged");
  glm::dmat4 a(1.0);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) {
      if (!std::isfinite(w.affine[4 * r + c]))
        throw FormatError(p + ": the index-to-world affine holds a value that is not finite");
      a[c][r] = w.affine[4 * r + c];  // glm: a[column][row]
    }
  const double det = glm::determinant(glm::dmat3(a));
  if (!(std::abs(det) > 0) || !std::isfinite(det))
    throw FormatError(p + ": the index-to-world affine is singular, the file is damaged");
  world_ = World{a, w.oriented == 1, SpaceUnit(w.spaceUnit)};
}

// Format 1.4's value extension: a known kind (labels only of integers) and, when it
// was counted, a histogram that lies in the file, matches its checksum, and accounts
// for every voxel of level 0 (format::histogramProblem()).
void OctvFile::validateValues() {
  const FileHeader& h = header_;
  if (h.minor < kMinorValues) return;
  const std::string& p = path();
  const auto v = readExtension<ValueExtension>(*map_, h, kValueExtensionOffset,
                                               "value extension (bytes 456..535)");
  if (v.content > uint8_t(ContentKind::kLabels) || v.counted > 1)
    throw FormatError(p +
                      ": value extension holds an unknown content kind or flag, the file is "
                      "damaged");
  content_ = ContentKind(v.content);
  if (labels() && voxelType() == VoxelType::kFloat32)
    throw FormatError(p + " says it is a label map of float32 voxels (labels are integers)" +
                      ", the file is damaged");
  if (!v.counted) return;
  const auto counts = table<uint64_t>(v.histogram, "/histogram");
  if (checksum64(map_->data() + v.histogram.offset, v.histogram.bytes) != v.histogramChecksum)
    throw FormatError(p +
                      ": table /histogram: checksum mismatch, the file is damaged (rebuild it "
                      "with octbuild)");
  const Histogram hist{v.log2BinWidth, v.firstBin, counts,      voxelType() != VoxelType::kFloat32,
                       h.valueMin,     h.valueMax, v.nanVoxels, v.posInfVoxels,
                       v.negInfVoxels};
  uint64_t voxels = 0;
  if (__builtin_mul_overflow(uint64_t(h.dims[0]) * h.dims[1], uint64_t(h.dims[2]), &voxels))
    throw FormatError(p + ": /histogram: a volume of more than 2^64 voxels cannot be counted, " +
                      "the file is damaged");
  const std::string problem = histogramProblem(hist, voxels, h.nanVoxels);
  if (!problem.empty()) throw FormatError(p + ": /histogram: " + problem + "; the file is damaged");
  histogram_ = hist;
  histogramTable_ = v.histogram;
}

std::optional<double> OctvFile::valuePercentile(double fraction) const {
  if (!histogram_) return std::nullopt;
  return histogram_->percentile(fraction);
}

World OctvFile::world() const {
  if (level_ == 0) return world_;
  // world_ is level 0's in every level (copied from the parent).
  World w = world_;
  const double scale = double(uint64_t(1) << level_);
  glm::dmat4 toLevelZero(scale);
  toLevelZero[3] = glm::dvec4(glm::dvec3((scale - 1) / 2), 1.0);
  w.affine = world_.affine * toLevelZero;
  return w;
}

// Format 1.2's header extension and the level table it points to; each level is then
// checked as a volume of its own.
void OctvFile::validateLevels() {
  levelZeroDims_ = dims();
  if (header_.minor < kMinorLevels) return;
  const std::string& p = path();
  const auto ext = readExtension<HeaderExtension>(*map_, header_, kHeaderExtensionOffset,
                                                  "header extension (bytes 304..343)");
  const auto records = table<LevelRecord>(ext.levels, "/levels/table");
  if (checksum64(records.data(), ext.levels.bytes) != ext.levelsChecksum)
    throw FormatError(p +
                      ": table /levels/table: checksum mismatch, the file is damaged "
                      "(rebuild it with octbuild)");
  if (records.size() >= size_t(kMaxLevels))
    throw FormatError(p + ": /levels/table lists " + std::to_string(records.size()) +
                      " levels, at most " + std::to_string(kMaxLevels - 1) + " can exist");
  glm::u32vec3 finer = dims();
  for (size_t i = 0; i < records.size(); ++i) {
    LevelRecord r;
    std::memcpy(&r, &records[i], sizeof(r));
    if (r.level != i + 1)
      throw FormatError(p + ": /levels/table: record " + std::to_string(i) + " is level " +
                        std::to_string(r.level) + ", not " + std::to_string(i + 1) +
                        "; the file is damaged");
    if (r.reduction < uint8_t(Reduction::kMean) || r.reduction > uint8_t(Reduction::kMode))
      throw FormatError(p + ": level " + std::to_string(r.level) + ": unknown reduction code " +
                        std::to_string(r.reduction));
    levels_.push_back(std::unique_ptr<OctvFile>(new OctvFile(*this, r, finer)));
    reductions_.push_back(Reduction(r.reduction));
    finer = levels_.back()->dims();
  }
}

OctvFile::OctvFile(const OctvFile& parent, const LevelRecord& r, const glm::u32vec3& finer)
    : map_(parent.map_),
      header_(parent.header_),
      level_(r.level),
      levelZeroDims_(parent.dims()),
      world_(parent.world_),
      content_(parent.content_),
      histogram_(parent.histogram_) {
  const std::string where = path() + ": level " + std::to_string(r.level);
  FileHeader& h = header_;
  for (int a = 0; a < 3; ++a) {
    if (r.dims[a] != (finer[a] + 1) / 2)
      throw FormatError(where + ": dims are not half of the finer level's (rounded up)");
    h.dims[a] = r.dims[a];
    h.brickGrid[a] = r.brickGrid[a];
    h.spacing[a] = parent.header_.spacing[a] * double(uint64_t(1) << r.level);
  }
  const uint32_t maxDim = std::max({h.dims[0], h.dims[1], h.dims[2]});
  if (r.rootLog2 > 31 || r.rootLog2 < ceilLog2(maxDim) || r.rootLog2 < h.brickLog2)
    throw FormatError(where + ": invalid root size");
  h.rootLog2 = r.rootLog2;
  const uint32_t b = 1u << h.brickLog2;
  for (int a = 0; a < 3; ++a)
    if (h.brickGrid[a] != (h.dims[a] + b - 1) / b)
      throw FormatError(where + ": brick grid does not match dims");
  h.nodes = r.nodes;
  h.bricks = r.bricks;
  h.selections = r.selections;
  h.blocks = r.blocks;
  for (int t = 0; t < kTableProvenance; ++t) h.tableChecksums[t] = r.tableChecksums[t];
  const std::string prefix = "/levels/" + std::to_string(r.level) + "/";
  validateTables(prefix.c_str());
}

const OctvFile& OctvFile::levelOf(int k) const {
  OCTVOL_CHECK(k >= 0 && k < levelCount());
  return k == 0 ? *this : *levels_[size_t(k - 1)];
}

Reduction OctvFile::reduction(int k) const {
  OCTVOL_CHECK(k >= 1 && k < levelCount());
  return reductions_[size_t(k - 1)];
}

void OctvFile::releaseTables() const {
  const FileHeader& h = header_;
  for (const TableRef* ref : {&h.nodes, &h.bricks, &h.selections, &h.blocks, &h.provenance})
    map_->release(ref->offset, ref->bytes);
  if (level_ == 0) map_->release(histogramTable_.offset, histogramTable_.bytes);
  for (const auto& level : levels_) level->releaseTables();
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
  if (!(r.flags & kBrickFill)) map_->release(r.offset, r.bytes);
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
      r.offset > map_->size() || r.bytes > map_->size() - r.offset) {
    map_->checkIntact();  // a brick table read as zeros from a file cut short
    throw FormatError(where + " lies outside the file or has an impossible size");
  }
  try {
    decompressBrick(map_->data() + r.offset, r.bytes, r.checksum, dst, bytes, where);
  } catch (const FormatError&) {
    map_->checkIntact();  // the bytes were zeros of a truncated file, not damage
    throw;
  }
  map_->checkIntact();
}

void OctvFile::checkIntact() const { map_->checkIntact(); }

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
