#include "format/writer.h"

#include <fcntl.h>
#include <sys/stat.h>
#include <unistd.h>
#include <xxhash.h>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <cstring>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>
#include <new>

#include "format/atomic_output.h"
#include "format/chunk_index.h"
#include "format/error.h"
#include "format/hdf5_util.h"
#include "format/space_unit.h"
#include "format/version.h"
#include "format/voxel_type.h"
#include "format/zstd_filter.h"

namespace octvol::format {

// ---- VolumeLayout -------------------------------------------------------------

glm::u32vec3 VolumeLayout::brickGrid() const {
  uint32_t b = 1u << brickLog2;
  return (dims + glm::u32vec3(b - 1)) / b;
}

uint64_t VolumeLayout::brickCount() const {
  glm::u32vec3 g = brickGrid();
  return uint64_t(g.x) * g.y * g.z;
}

size_t VolumeLayout::brickBytes() const {
  size_t b = size_t(1) << brickLog2;
  return b * b * b * voxelBytes(type);
}

// ---- HDF5 types of the tables ---------------------------------------------------

namespace {

hid_t fileTypeOf(VoxelType t) {
  switch (t) {
    case VoxelType::kUInt8:
      return H5T_STD_U8LE;
    case VoxelType::kUInt16:
      return H5T_STD_U16LE;
    case VoxelType::kInt16:
      return H5T_STD_I16LE;
    case VoxelType::kFloat32:
      return H5T_IEEE_F32LE;
  }
  return H5T_STD_U8LE;
}

h5::Handle arrayType(hid_t base, hsize_t n) {
  return h5::ownType(H5Tarray_create2(base, 1, &n), "H5Tarray_create2");
}

h5::Handle compound(size_t size) { return h5::ownType(H5Tcreate(H5T_COMPOUND, size), "H5Tcreate"); }

void member(const h5::Handle& t, const char* name, size_t offset, hid_t type) {
  h5::check(H5Tinsert(t, name, offset, type), std::string("H5Tinsert ") + name);
}

h5::Handle nodeType() {
  auto t = compound(sizeof(Node));
  member(t, "min", offsetof(Node, min), H5T_IEEE_F32LE);
  member(t, "max", offsetof(Node, max), H5T_IEEE_F32LE);
  member(t, "first_child", offsetof(Node, firstChild), H5T_STD_U32LE);
  member(t, "flags", offsetof(Node, flags), H5T_STD_U32LE);
  return t;
}

h5::Handle brickType() {
  auto t = compound(sizeof(BrickRef));
  member(t, "offset", offsetof(BrickRef, offset), H5T_STD_U64LE);
  member(t, "bytes", offsetof(BrickRef, bytes), H5T_STD_U32LE);
  member(t, "flags", offsetof(BrickRef, flags), H5T_STD_U32LE);
  member(t, "checksum", offsetof(BrickRef, checksum), H5T_STD_U64LE);
  return t;
}

h5::Handle selectionType() {
  auto t = compound(sizeof(SelectionRecord));
  auto name = h5::ownType(H5Tcopy(H5T_C_S1), "H5Tcopy");
  H5Tset_size(name, sizeof(SelectionRecord::name));
  H5Tset_strpad(name, H5T_STR_NULLPAD);
  auto ratios = arrayType(H5T_IEEE_F32LE, kRatioSlots);
  auto counts = arrayType(H5T_STD_U64LE, kRatioSlots);
  auto reserved = arrayType(H5T_STD_U64LE, 2);
  member(t, "name", offsetof(SelectionRecord, name), name);
  member(t, "lo", offsetof(SelectionRecord, lo), H5T_IEEE_F64LE);
  member(t, "hi", offsetof(SelectionRecord, hi), H5T_IEEE_F64LE);
  member(t, "ratio_by_log2_size", offsetof(SelectionRecord, ratio), ratios);
  member(t, "block_begin", offsetof(SelectionRecord, blockBegin), H5T_STD_U64LE);
  member(t, "block_count", offsetof(SelectionRecord, blockCount), H5T_STD_U64LE);
  member(t, "blocks_by_log2_size", offsetof(SelectionRecord, blocksPerLog2), counts);
  member(t, "non_empty_voxels", offsetof(SelectionRecord, nonEmptyVoxels), H5T_STD_U64LE);
  member(t, "covered_voxels", offsetof(SelectionRecord, coveredVoxels), H5T_STD_U64LE);
  member(t, "reserved", offsetof(SelectionRecord, reserved), reserved);
  return t;
}

h5::Handle blockType() {
  auto t = compound(sizeof(BlockRecord));
  auto pad = arrayType(H5T_STD_U8LE, 3);
  member(t, "x", offsetof(BlockRecord, x), H5T_STD_U32LE);
  member(t, "y", offsetof(BlockRecord, y), H5T_STD_U32LE);
  member(t, "z", offsetof(BlockRecord, z), H5T_STD_U32LE);
  member(t, "log2_size", offsetof(BlockRecord, log2Size), H5T_STD_U8LE);
  member(t, "pad", offsetof(BlockRecord, pad), pad);
  return t;
}

void writeAttr(hid_t obj, const char* name, hid_t type, hsize_t n, const void* data) {
  auto space = h5::ownSpace(H5Screate_simple(1, &n, nullptr), "H5Screate_simple");
  auto attr = h5::ownAttr(H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT),
                          std::string("attribute ") + name);
  h5::check(H5Awrite(attr, type, data), std::string("attribute ") + name);
}

constexpr size_t kMaxProvenanceAttribute = 60000;

// Level 0's world as the header stores it: the given affine, else diag(spacing).
WorldExtension worldExtension(const VolumeLayout& l) {
  glm::dmat4 a(1.0);
  for (int i = 0; i < 3; ++i) a[i][i] = l.spacing[i];
  if (l.affine) a = *l.affine;
  WorldExtension w{};
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) {
      w.affine[4 * r + c] = a[c][r];
      if (!std::isfinite(a[c][r]))
        throw FormatError("the index-to-world affine holds a value that is not finite");
    }
  const double det = glm::determinant(glm::dmat3(a));
  if (!(std::abs(det) > 0) || !std::isfinite(det))
    throw FormatError("the index-to-world affine is singular (its 3x3 part has determinant 0)");
  w.spaceUnit = uint8_t(l.spaceUnit);
  w.oriented = l.affine ? 1 : 0;
  w.checksum = checksum64(&w, offsetof(WorldExtension, checksum));
  return w;
}

// The value extension's fields other than the table's place and checksum; throws
// FormatError when the histogram is not that of the tables' values (an internal
// error: the builder counts what it summarises).
ValueExtension valueExtension(const VolumeLayout& l, const Tables& t) {
  ValueExtension v{};
  v.content = uint8_t(l.content);
  if (!t.histogram) return v;
  const ValueHistogram& vh = *t.histogram;
  const auto same = [](double a, double b) { return a == b || (std::isnan(a) && std::isnan(b)); };
  std::string problem;
  if (vh.integral != (l.type != VoxelType::kFloat32) || !same(vh.valueMin, t.valueMin) ||
      !same(vh.valueMax, t.valueMax))
    problem = "it is not of the volume's voxel type and value range";
  else
    problem = histogramProblem(vh.view(), uint64_t(l.dims.x) * l.dims.y * l.dims.z, t.nanVoxels);
  if (!problem.empty())
    throw FormatError("internal: the value histogram given to the writer is wrong: " + problem);
  v.counted = 1;
  v.log2BinWidth = vh.log2Width;
  v.firstBin = vh.firstBin;
  v.nanVoxels = vh.nanVoxels;
  v.posInfVoxels = vh.posInfVoxels;
  v.negInfVoxels = vh.negInfVoxels;
  return v;
}

void writeStringAttr(hid_t obj, const char* name, const std::string& value) {
  auto type = h5::ownType(H5Tcopy(H5T_C_S1), "H5Tcopy");
  H5Tset_size(type, value.empty() ? 1 : value.size());
  H5Tset_strpad(type, H5T_STR_NULLTERM);
  auto space = h5::ownSpace(H5Screate(H5S_SCALAR), "H5Screate");
  auto attr = h5::ownAttr(H5Acreate2(obj, name, type, space, H5P_DEFAULT, H5P_DEFAULT),
                          std::string("attribute ") + name);
  h5::check(H5Awrite(attr, type, value.empty() ? "" : value.c_str()),
            std::string("attribute ") + name);
}

// Reads back a few bytes at the recorded offsets: a stored brick must start with
// the zstd frame magic and every table must end inside the file. Guards against an
// HDF5 release that counts addresses differently from the one this was built on.
void verifyLayout(const std::string& path, const FileHeader& h, const ValueExtension& values,
                  const std::vector<BrickRef>& bricks) {
  for (const TableRef* t :
       {&h.nodes, &h.bricks, &h.selections, &h.blocks, &h.provenance, &values.histogram})
    if (t->count && (t->offset < kUserBlockSize || t->offset + t->bytes > h.fileBytes))
      throw FormatError("internal: a table of " + path + " lies outside the file");
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw IoError("cannot reopen " + path + ": " + std::strerror(errno));
  bool ok = true;
  for (const BrickRef& b : bricks) {
    if (b.flags & kBrickFill) continue;
    uint8_t magic[4] = {};
    ok = ::pread(fd, magic, 4, off_t(b.offset)) == 4 && magic[0] == 0x28 && magic[1] == 0xB5 &&
         magic[2] == 0x2F && magic[3] == 0xFD;
    break;
  }
  ::close(fd);
  if (!ok)
    throw FormatError("internal: HDF5 put the bricks of " + path + " elsewhere than reported");
}

// XXH3-64 over bytes handed over in pieces: the same value as checksum64() of them all.
class StreamChecksum {
 public:
  StreamChecksum() : state_(XXH3_createState(), XXH3_freeState) {
    if (!state_ || XXH3_64bits_reset(state_.get()) != XXH_OK) throw std::bad_alloc();
  }
  void update(const void* data, size_t bytes) {
    if (bytes) XXH3_64bits_update(state_.get(), data, bytes);
  }
  uint64_t digest() const { return XXH3_64bits_digest(state_.get()); }

 private:
  std::unique_ptr<XXH3_state_t, XXH_errorcode (*)(XXH3_state_t*)> state_;
};

// Tables are read back, and streamed ones written, in pieces of about this size.
constexpr size_t kTablePieceBytes = size_t(4) << 20;

// XXH3-64 of the `ref.bytes` bytes at `ref.offset` of the file at `path`, read in
// pieces so that no table is ever held whole.
uint64_t tableChecksum(const std::string& path, const TableRef& ref) {
  StreamChecksum sum;
  if (ref.bytes == 0) return sum.digest();
  std::vector<uint8_t> buffer(size_t(std::min<uint64_t>(ref.bytes, kTablePieceBytes)));
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw IoError("cannot reopen " + path + ": " + std::strerror(errno));
  uint64_t done = 0;
  while (done < ref.bytes) {
    const size_t want = size_t(std::min<uint64_t>(ref.bytes - done, buffer.size()));
    ssize_t n = ::pread(fd, buffer.data(), want, off_t(ref.offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      int e = errno;
      ::close(fd);
      throw IoError("cannot read back " + path + ": " + (n == 0 ? "short file" : std::strerror(e)));
    }
    sum.update(buffer.data(), size_t(n));
    done += uint64_t(n);
  }
  ::close(fd);
  return sum.digest();
}

// Writes `ref.bytes` bytes of `data` over the table at `ref.offset` of the closed file.
void patchTable(const std::string& path, const TableRef& ref, const void* data) {
  if (ref.bytes == 0) return;
  int fd = ::open(path.c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) throw IoError("cannot reopen " + path + ": " + std::strerror(errno));
  const auto* bytes = static_cast<const uint8_t*>(data);
  for (uint64_t done = 0; done < ref.bytes;) {
    const ssize_t n =
        ::pwrite(fd, bytes + done, size_t(ref.bytes - done), off_t(ref.offset + done));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) {
      const int e = errno;
      ::close(fd);
      throw IoError("cannot write " + path + ": " + std::strerror(e));
    }
    done += uint64_t(n);
  }
  if (::close(fd) != 0) throw IoError("cannot write " + path + ": " + std::strerror(errno));
}

}  // namespace

// ---- Writer -----------------------------------------------------------------------

namespace {

h5::Handle levelRecordType() {
  auto t = compound(sizeof(LevelRecord));
  auto u32x3 = arrayType(H5T_STD_U32LE, 3);
  auto pad = arrayType(H5T_STD_U8LE, 5);
  auto ref = compound(sizeof(TableRef));
  member(ref, "offset", offsetof(TableRef, offset), H5T_STD_U64LE);
  member(ref, "bytes", offsetof(TableRef, bytes), H5T_STD_U64LE);
  member(ref, "count", offsetof(TableRef, count), H5T_STD_U64LE);
  auto sums = arrayType(H5T_STD_U64LE, kTableProvenance);
  member(t, "dims_xyz", offsetof(LevelRecord, dims), u32x3);
  member(t, "brick_grid_xyz", offsetof(LevelRecord, brickGrid), u32x3);
  member(t, "level", offsetof(LevelRecord, level), H5T_STD_U8LE);
  member(t, "root_log2", offsetof(LevelRecord, rootLog2), H5T_STD_U8LE);
  member(t, "reduction", offsetof(LevelRecord, reduction), H5T_STD_U8LE);
  member(t, "pad", offsetof(LevelRecord, pad), pad);
  member(t, "nodes", offsetof(LevelRecord, nodes), ref);
  member(t, "bricks", offsetof(LevelRecord, bricks), ref);
  member(t, "selections", offsetof(LevelRecord, selections), ref);
  member(t, "blocks", offsetof(LevelRecord, blocks), ref);
  member(t, "table_checksums", offsetof(LevelRecord, tableChecksums), sums);
  return t;
}

}  // namespace

// One level's voxels dataset and brick index.
struct WriterLevel {
  VolumeLayout layout;
  h5::Handle voxels;
  uint64_t objectHeader = 0;  // of the voxels dataset, for forEachChunk()
  std::vector<BrickRef> bricks;
  std::vector<uint8_t> stored;  // 1 where putBrick() wrote the brick
  uint64_t storedCount = 0;
};

struct Writer::Impl {
  std::vector<WriterLevel> levels;
  AtomicOutput out;
  h5::Handle file;
  uint64_t storedCount = 0;
  uint64_t fileBytes = 0;
  bool finished = false;

  Impl(const std::string& path, bool overwrite) : out(path, overwrite) {}

  // A 1-D contiguous dataset of the records `space` counts, its space allocated at
  // creation: a table written in pieces then lies where one written at once would.
  static h5::Handle createTable(hid_t parent, const char* name, hid_t type,
                                const h5::Handle& space) {
    auto dcpl = h5::ownPlist(H5Pcreate(H5P_DATASET_CREATE), "H5Pcreate");
    h5::check(H5Pset_layout(dcpl, H5D_CONTIGUOUS), "H5Pset_layout");
    h5::check(H5Pset_alloc_time(dcpl, H5D_ALLOC_TIME_EARLY), "H5Pset_alloc_time");
    return h5::ownDataset(H5Dcreate2(parent, name, type, space, H5P_DEFAULT, dcpl, H5P_DEFAULT),
                          std::string("cannot create dataset ") + name);
  }

  static uint64_t fileOffset(const h5::Handle& ds, const char* name) {
    haddr_t addr = H5Dget_offset(ds);
    if (addr == HADDR_UNDEF) throw FormatError(std::string("no file offset for ") + name);
    return uint64_t(addr);
  }

  // The dataset's path in the file, for messages.
  static std::string pathOf(hid_t parent, const char* name) {
    char buf[256] = {};
    const ssize_t n = H5Iget_name(parent, buf, sizeof(buf));
    std::string p = n > 0 ? std::string(buf, size_t(std::min<ssize_t>(n, sizeof(buf) - 1))) : "";
    return (p.empty() || p.back() != '/' ? p + "/" : p) + name;
  }

  // Writes a 1-D contiguous dataset and returns where its bytes lie in the file.
  TableRef writeTable(hid_t parent, const char* name, hid_t type, const void* data, uint64_t count,
                      size_t recordBytes) {
    hsize_t n = count;
    auto space = h5::ownSpace(H5Screate_simple(1, &n, nullptr), "H5Screate_simple");
    auto ds = createTable(parent, name, type, space);
    TableRef ref{0, count * recordBytes, count};
    if (count == 0) return ref;
    h5::check(H5Dwrite(ds, type, H5S_ALL, H5S_ALL, H5P_DEFAULT, data),
              std::string("cannot write dataset ") + name);
    ref.offset = fileOffset(ds, name);
    return ref;
  }

  // The same for a table handed over in pieces: the dataset is created as above with
  // `table.count` records, and the pieces are written at their place with hyperslab
  // selections, so the file's bytes are those of one write of them all. Small pieces
  // are gathered into a buffer of about 4 MiB first; a piece at least that large is
  // written from where it lies. `given` receives the XXH3-64 of the records as they
  // were handed over. Throws FormatError when they are not `table.count` records.
  TableRef writeTable(hid_t parent, const char* name, hid_t type, const StreamedTable& table,
                      size_t recordBytes, uint64_t& given) {
    hsize_t n = table.count;
    auto space = h5::ownSpace(H5Screate_simple(1, &n, nullptr), "H5Screate_simple");
    auto ds = createTable(parent, name, type, space);
    TableRef ref{0, table.count * recordBytes, table.count};

    const uint64_t capacity = std::max<uint64_t>(1, kTablePieceBytes / recordBytes);
    std::vector<uint8_t> buffer;
    uint64_t buffered = 0;  // records in `buffer`
    uint64_t written = 0;   // records written to the dataset
    uint64_t delivered = 0;
    StreamChecksum sum;
    auto write = [&](const void* records, uint64_t count) {
      hsize_t start = written, cnt = count;
      h5::check(H5Sselect_hyperslab(space, H5S_SELECT_SET, &start, nullptr, &cnt, nullptr),
                "H5Sselect_hyperslab");
      auto memory = h5::ownSpace(H5Screate_simple(1, &cnt, nullptr), "H5Screate_simple");
      h5::check(H5Dwrite(ds, type, memory, space, H5P_DEFAULT, records),
                std::string("cannot write dataset ") + name);
      written += count;
    };
    auto flush = [&] {
      if (buffered) write(buffer.data(), buffered);
      buffered = 0;
    };
    table.produce([&](const void* records, uint64_t count) {
      if (count > table.count - delivered)
        throw FormatError("internal: the records handed over for " + pathOf(parent, name) +
                          " pass the " + std::to_string(table.count) + " announced");
      sum.update(records, size_t(count * recordBytes));
      delivered += count;
      const uint8_t* p = static_cast<const uint8_t*>(records);
      while (count) {
        if (buffered == 0 && count >= capacity) {
          write(p, count);
          return;
        }
        if (buffer.empty())
          buffer.resize(size_t(std::min(capacity, table.count - written) * recordBytes));
        const uint64_t take = std::min(count, capacity - buffered);
        std::memcpy(buffer.data() + buffered * recordBytes, p, size_t(take * recordBytes));
        buffered += take;
        p += take * recordBytes;
        count -= take;
        if (buffered == capacity) flush();
      }
    });
    flush();
    if (delivered != table.count)
      throw FormatError("internal: " + std::to_string(delivered) + " records handed over for " +
                        pathOf(parent, name) + ", " + std::to_string(table.count) + " announced");
    given = sum.digest();
    if (table.count) ref.offset = fileOffset(ds, name);
    return ref;
  }

  // A table given whole (`records`) or streamed (`stream` set, `records` then empty);
  // `given` receives the XXH3-64 of the records handed to HDF5.
  template <class T>
  TableRef writeTable(hid_t parent, const char* name, hid_t type, const std::vector<T>& records,
                      const StreamedTable& stream, uint64_t& given) {
    if (stream) {
      OCTVOL_CHECK(records.empty());
      return writeTable(parent, name, type, stream, sizeof(T), given);
    }
    given = checksum64(records.data(), records.size() * sizeof(T));
    return writeTable(parent, name, type, records.data(), records.size(), sizeof(T));
  }

  // The chunked voxels dataset of one level, at `name` under `parent`: chunk = brick,
  // zstd filter 32015, fill value = background.
  h5::Handle createVoxels(hid_t parent, const char* name, const VolumeLayout& layout) {
    hsize_t dims[3] = {layout.dims.z, layout.dims.y, layout.dims.x};
    hsize_t b = hsize_t(1) << layout.brickLog2;
    hsize_t chunk[3] = {b, b, b};
    // HDF5 wants chunks no larger than the maximum extent: allow growth to whole bricks.
    const glm::u32vec3 grid = layout.brickGrid();
    hsize_t maxDims[3] = {grid.z * b, grid.y * b, grid.x * b};
    auto space = h5::ownSpace(H5Screate_simple(3, dims, maxDims), "H5Screate_simple");
    auto dcpl = h5::ownPlist(H5Pcreate(H5P_DATASET_CREATE), "H5Pcreate");
    h5::check(H5Pset_chunk(dcpl, 3, chunk), "H5Pset_chunk");
    unsigned level = unsigned(layout.zstdLevel);
    h5::check(H5Pset_filter(dcpl, OCTVOL_H5Z_FILTER_ZSTD, H5Z_FLAG_MANDATORY, 1, &level),
              "H5Pset_filter(zstd)");
    double fill = layout.background;
    h5::check(H5Pset_fill_value(dcpl, H5T_NATIVE_DOUBLE, &fill), "H5Pset_fill_value");
    h5::check(H5Pset_fill_time(dcpl, H5D_FILL_TIME_IFSET), "H5Pset_fill_time");
    auto ds = h5::ownDataset(
        H5Dcreate2(parent, name, fileTypeOf(layout.type), space, H5P_DEFAULT, dcpl, H5P_DEFAULT),
        std::string("cannot create dataset ") + name);
    double spacing[3] = {layout.spacing.x, layout.spacing.y, layout.spacing.z};
    writeAttr(ds, "spacing_xyz", H5T_IEEE_F64LE, 3, spacing);
    return ds;
  }

  // Where HDF5 put each chunk of every level, once the file is closed: recorded in
  // the brick tables so that readers need no HDF5 per brick. The chunk index is read
  // in one pass (format::forEachChunk); where it is not the structure expected, HDF5
  // is asked per brick, which costs a walk of the whole index per brick in HDF5 1.10.
  void locateBricks(const std::string& path) {
    for (size_t k = 0; k < levels.size(); ++k) {
      WriterLevel& lv = levels[k];
      const glm::u32vec3 g = lv.layout.brickGrid();
      const uint64_t b = uint64_t(1) << lv.layout.brickLog2;
      std::vector<uint8_t> found(lv.stored.size(), 0);
      uint64_t count = 0;
      bool consistent = true;
      auto record = [&](const ChunkLocation& c) {
        const uint64_t x = c.offset[2] / b, y = c.offset[1] / b, z = c.offset[0] / b;
        const uint64_t i = x + uint64_t(g.x) * (y + uint64_t(g.y) * z);
        if (x >= g.x || y >= g.y || z >= g.z || !lv.stored[i] || found[i] ||
            c.bytes != lv.bricks[i].bytes || c.filterMask != 0) {
          consistent = false;
          return;
        }
        found[i] = 1;
        ++count;
        // HDF5 addresses count from the superblock, which follows the user block.
        lv.bricks[i].offset = c.address + kUserBlockSize;
      };
      const bool read = forEachChunk(path, kUserBlockSize, lv.objectHeader, record);
      if (read && (!consistent || count != lv.storedCount))
        throw FormatError("internal: the chunk index of " + path + " (level " + std::to_string(k) +
                          ") does not list the bricks written");
      if (!read) locateBricksThroughHdf5(path, k);
    }
  }

  void locateBricksThroughHdf5(const std::string& path, size_t k) {
    WriterLevel& lv = levels[k];
    auto reopened = h5::own<IoError>(H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT), H5Fclose,
                                     "cannot reopen " + path);
    const std::string name = k == 0 ? "voxels" : "levels/" + std::to_string(k) + "/voxels";
    auto ds = h5::ownDataset(H5Dopen2(reopened, name.c_str(), H5P_DEFAULT), "cannot open /" + name);
    const glm::u32vec3 g = lv.layout.brickGrid();
    const uint32_t b = 1u << lv.layout.brickLog2;
    for (uint32_t z = 0; z < g.z; ++z)
      for (uint32_t y = 0; y < g.y; ++y)
        for (uint32_t x = 0; x < g.x; ++x) {
          uint64_t i = x + uint64_t(g.x) * (y + uint64_t(g.y) * z);
          if (!lv.stored[i]) continue;
          hsize_t offset[3] = {hsize_t(z) * b, hsize_t(y) * b, hsize_t(x) * b};
          unsigned mask = 0;
          haddr_t addr = HADDR_UNDEF;
          hsize_t size = 0;
          h5::check(H5Dget_chunk_info_by_coord(ds, offset, &mask, &addr, &size),
                    "H5Dget_chunk_info_by_coord");
          if (addr == HADDR_UNDEF || size != lv.bricks[i].bytes)
            throw FormatError("HDF5 reports an unexpected chunk layout for brick " +
                              std::to_string(i));
          lv.bricks[i].offset = uint64_t(addr) + kUserBlockSize;
        }
  }
};

Writer::Writer(const std::string& path, const VolumeLayout& layout, bool overwrite)
    : Writer(path, std::vector<VolumeLayout>{layout}, overwrite) {}

Writer::Writer(const std::string& path, const std::vector<VolumeLayout>& levels, bool overwrite)
    : impl_(std::make_unique<Impl>(path, overwrite)) {
  OCTVOL_CHECK(!levels.empty() && levels.size() <= size_t(kMaxLevels));
  h5::quietErrors();
  worldExtension(levels.at(0));  // an affine that cannot be stored fails before any work
  if (levels[0].content == ContentKind::kLabels && levels[0].type == VoxelType::kFloat32)
    throw FormatError("a label map needs an integer voxel type, not float32");
  if (octvol_register_zstd_filter() != 0)
    throw FormatError("cannot register the zstd HDF5 filter: " + h5::errorStack());
  Impl& m = *impl_;

  auto fcpl = h5::ownPlist(H5Pcreate(H5P_FILE_CREATE), "H5Pcreate");
  h5::check(H5Pset_userblock(fcpl, kUserBlockSize), "H5Pset_userblock");
  auto fapl = h5::ownPlist(H5Pcreate(H5P_FILE_ACCESS), "H5Pcreate");
  // Tables are used in place through mmap: keep every allocation 8-byte aligned.
  h5::check(H5Pset_alignment(fapl, 1, 8), "H5Pset_alignment");
  m.file = h5::own<IoError>(H5Fcreate(m.out.tempPath().c_str(), H5F_ACC_TRUNC, fcpl, fapl),
                            H5Fclose, "cannot create " + m.out.tempPath());

  h5::Handle levelsGroup;
  if (levels.size() > 1)
    levelsGroup = h5::ownGroup(H5Gcreate2(m.file, "levels", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                               "cannot create /levels");
  for (size_t k = 0; k < levels.size(); ++k) {
    WriterLevel lv;
    lv.layout = levels[k];
    lv.bricks.assign(lv.layout.brickCount(), BrickRef{0, 0, kBrickFill, 0});
    lv.stored.assign(lv.layout.brickCount(), 0);
    if (k == 0) {
      lv.voxels = m.createVoxels(m.file, "voxels", lv.layout);
    } else {
      const std::string name = std::to_string(k);
      auto group =
          h5::ownGroup(H5Gcreate2(levelsGroup, name.c_str(), H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                       "cannot create /levels/" + name);
      lv.voxels = m.createVoxels(group, "voxels", lv.layout);
    }
    m.levels.push_back(std::move(lv));
  }
}

Writer::~Writer() = default;

void Writer::putBrick(int level, const glm::u32vec3& brick, const CompressedBrick& frame,
                      bool constant) {
  Impl& m = *impl_;
  OCTVOL_CHECK(!m.finished && level >= 0 && size_t(level) < m.levels.size());
  WriterLevel& lv = m.levels[size_t(level)];
  glm::u32vec3 g = lv.layout.brickGrid();
  OCTVOL_CHECK(brick.x < g.x && brick.y < g.y && brick.z < g.z);
  uint64_t i = brick.x + uint64_t(g.x) * (brick.y + uint64_t(g.y) * brick.z);
  OCTVOL_CHECK(!lv.stored[i]);
  uint32_t b = 1u << lv.layout.brickLog2;
  hsize_t offset[3] = {hsize_t(brick.z) * b, hsize_t(brick.y) * b, hsize_t(brick.x) * b};
  h5::check(
      H5Dwrite_chunk(lv.voxels, H5P_DEFAULT, 0, offset, frame.bytes.size(), frame.bytes.data()),
      "cannot write brick to " + m.out.tempPath());
  lv.stored[i] = 1;
  ++lv.storedCount;
  lv.bricks[i] =
      BrickRef{0, uint32_t(frame.bytes.size()), constant ? kBrickConstant : 0u, frame.checksum};
  ++m.storedCount;
}

void Writer::finish(const std::vector<Tables>& levelTables) {
  Impl& m = *impl_;
  OCTVOL_CHECK(!m.finished && levelTables.size() == m.levels.size());
  const VolumeLayout& l = m.levels[0].layout;
  const Tables& tables = levelTables[0];
  // The brick tables are written with their offsets still zero: HDF5 is asked where
  // the chunks went only once the file is closed, and the tables patched then.
  for (WriterLevel& lv : m.levels) {
    H5O_info_t info;
    h5::check(H5Oget_info2(lv.voxels, &info, H5O_INFO_BASIC), "H5Oget_info2");
    lv.objectHeader = uint64_t(info.addr);
  }
  glm::u32vec3 g = l.brickGrid();

  FileHeader h{};
  std::memcpy(h.magic, kMagic, sizeof(kMagic));
  h.major = kMajorVersion;
  h.minor = kMinorVersion;
  h.headerBytes = kValueExtensionOffset + sizeof(ValueExtension);
  const WorldExtension world = worldExtension(l);
  ValueExtension values = valueExtension(l, tables);
  h.dims[0] = l.dims.x;
  h.dims[1] = l.dims.y;
  h.dims[2] = l.dims.z;
  h.voxelType = uint8_t(l.type);
  h.brickLog2 = uint8_t(l.brickLog2);
  h.leafLog2 = uint8_t(l.leafLog2);
  h.rootLog2 = uint8_t(l.rootLog2);
  h.spacing[0] = l.spacing.x;
  h.spacing[1] = l.spacing.y;
  h.spacing[2] = l.spacing.z;
  h.sclSlope = l.sclSlope;
  h.sclInter = l.sclInter;
  h.background = l.background;
  h.valueMin = tables.valueMin;
  h.valueMax = tables.valueMax;
  h.nanVoxels = tables.nanVoxels;
  h.brickGrid[0] = g.x;
  h.brickGrid[1] = g.y;
  h.brickGrid[2] = g.z;
  h.zstdLevel = uint32_t(l.zstdLevel);
  HeaderExtension ext{};
  std::vector<LevelRecord> records(m.levels.size() - 1);
  uint64_t given[kTableCount] = {};  // XXH3-64 of each level-0 table as handed to HDF5

  // H5Dget_offset counts from the start of the file (user block included), unlike
  // chunk addresses; verifyLayout() below checks both.
  {
    auto octree = h5::ownGroup(H5Gcreate2(m.file, "octree", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                               "cannot create /octree");
    h.nodes = m.writeTable(octree, "nodes", nodeType(), tables.nodes, tables.streamedNodes,
                           given[kTableNodes]);
    h.bricks = m.writeTable(octree, "bricks", brickType(), m.levels[0].bricks, StreamedTable{},
                            given[kTableBricks]);
    auto sel = h5::ownGroup(H5Gcreate2(m.file, "selections", H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT),
                            "cannot create /selections");
    h.selections = m.writeTable(sel, "table", selectionType(), tables.selections, StreamedTable{},
                                given[kTableSelections]);
    h.blocks = m.writeTable(sel, "blocks", blockType(), tables.blocks, tables.streamedBlocks,
                            given[kTableBlocks]);
    h.provenance = m.writeTable(m.file, "provenance", H5T_STD_U8LE, tables.provenanceJson.data(),
                                tables.provenanceJson.size(), 1);
    given[kTableProvenance] =
        checksum64(tables.provenanceJson.data(), tables.provenanceJson.size());
    for (size_t k = 1; k < m.levels.size(); ++k) {
      const WriterLevel& lv = m.levels[k];
      const Tables& t = levelTables[k];
      const std::string name = "levels/" + std::to_string(k);
      auto group =
          h5::ownGroup(H5Gopen2(m.file, name.c_str(), H5P_DEFAULT), "cannot open /" + name);
      LevelRecord& r = records[k - 1];
      const glm::u32vec3 lg = lv.layout.brickGrid();
      for (int a = 0; a < 3; ++a) {
        r.dims[a] = lv.layout.dims[a];
        r.brickGrid[a] = lg[a];
      }
      r.level = uint8_t(k);
      r.rootLog2 = uint8_t(lv.layout.rootLog2);
      r.reduction = uint8_t(lv.layout.reduction);
      r.nodes = m.writeTable(group, "nodes", nodeType(), t.nodes, t.streamedNodes,
                             r.tableChecksums[kTableNodes]);
      r.bricks = m.writeTable(group, "bricks", brickType(), lv.bricks, StreamedTable{},
                              r.tableChecksums[kTableBricks]);
      r.selections = m.writeTable(group, "selections", selectionType(), t.selections,
                                  StreamedTable{}, r.tableChecksums[kTableSelections]);
      r.blocks = m.writeTable(group, "blocks", blockType(), t.blocks, t.streamedBlocks,
                              r.tableChecksums[kTableBlocks]);
    }
    if (!records.empty()) {
      auto group = h5::ownGroup(H5Gopen2(m.file, "levels", H5P_DEFAULT), "cannot open /levels");
      ext.levels = m.writeTable(group, "table", levelRecordType(), records.data(), records.size(),
                                sizeof(LevelRecord));
    }
    if (tables.histogram) {
      const ValueHistogram& vh = *tables.histogram;
      values.histogram = m.writeTable(m.file, "histogram", H5T_STD_U64LE, vh.counts.data(),
                                      vh.counts.size(), sizeof(uint64_t));
      // For h5py: bin i covers [first_edge + i * bin_width, first_edge + (i + 1) * bin_width).
      auto ds =
          h5::ownDataset(H5Dopen2(m.file, "histogram", H5P_DEFAULT), "cannot open /histogram");
      const double width = vh.view().binWidth(), edge = vh.view().lowerEdge(0);
      writeAttr(ds, "first_edge", H5T_IEEE_F64LE, 1, &edge);
      writeAttr(ds, "bin_width", H5T_IEEE_F64LE, 1, &width);
      const uint64_t nonFinite[3] = {vh.nanVoxels, vh.posInfVoxels, vh.negInfVoxels};
      writeAttr(ds, "nan_posinf_neginf_voxels", H5T_STD_U64LE, 3, nonFinite);
    }
  }

  // Attributes for people looking with h5dump; readers use the header instead.
  {
    std::string version = std::to_string(kMajorVersion) + "." + std::to_string(kMinorVersion);
    writeStringAttr(m.file, "octvol_format", version);
    writeStringAttr(m.file, "octvol_tool",
                    std::string("octbuild ") + octvolVersion() + " (" + octvolGitRevision() + ")");
    writeStringAttr(m.file, "voxel_type", voxelTypeName(l.type));
    uint32_t dims[3] = {l.dims.x, l.dims.y, l.dims.z};
    writeAttr(m.file, "dims_xyz", H5T_STD_U32LE, 3, dims);
    writeAttr(m.file, "spacing_xyz", H5T_IEEE_F64LE, 3, h.spacing);
    double range[2] = {tables.valueMin, tables.valueMax};
    writeAttr(m.file, "value_range", H5T_IEEE_F64LE, 2, range);
    writeAttr(m.file, "background", H5T_IEEE_F64LE, 1, &l.background);
    const uint32_t levelCount = uint32_t(m.levels.size());
    writeAttr(m.file, "levels", H5T_STD_U32LE, 1, &levelCount);
    // The affine as a 4x4 row-major matrix (HDF5 shape (4, 4)), as nibabel prints it.
    double affine[16] = {};
    std::copy(world.affine, world.affine + 12, affine);
    affine[15] = 1.0;
    {
      const hsize_t shape[2] = {4, 4};
      auto space = h5::ownSpace(H5Screate_simple(2, shape, nullptr), "H5Screate_simple");
      auto attr =
          h5::ownAttr(H5Acreate2(m.file, "affine", H5T_IEEE_F64LE, space, H5P_DEFAULT, H5P_DEFAULT),
                      "attribute affine");
      h5::check(H5Awrite(attr, H5T_NATIVE_DOUBLE, affine), "attribute affine");
    }
    writeStringAttr(m.file, "space_unit", spaceUnitName(l.spaceUnit));
    writeStringAttr(m.file, "oriented", l.affine ? "yes" : "no");
    writeStringAttr(m.file, "content", contentKindName(l.content));
    // The provenance as text that h5dump prints as JSON (readers use /provenance).
    // HDF5 1.10 keeps attributes in the object header, which holds 64 KiB: a longer
    // provenance (a huge command line) is in /provenance only.
    if (tables.provenanceJson.size() < kMaxProvenanceAttribute)
      writeStringAttr(m.file, "provenance", tables.provenanceJson);
  }

  // For h5py and HDF5 tools: the axes of the HDF5 shape, slowest first, and (when the
  // unit is known) the voxel size in micrometres in that order, as ilastik and Fiji's
  // HDF5 readers look for it. Added after the bricks, so that the chunks lie where
  // they did before format 1.3 (the object header grows past them).
  for (WriterLevel& lv : m.levels) {
    writeStringAttr(lv.voxels, "axis_order", "zyx");
    if (const double um = micrometresPer(lv.layout.spaceUnit); um > 0) {
      const glm::dvec3 s = lv.layout.spacing;
      double size[3] = {s.z * um, s.y * um, s.x * um};
      writeAttr(lv.voxels, "element_size_um", H5T_IEEE_F64LE, 3, size);
    }
  }
  for (WriterLevel& lv : m.levels) lv.voxels.reset();
  // Closed once, whatever the outcome: after a failed close (a full disk) the id is
  // not valid for a second H5Fclose.
  h5::check<IoError>(H5Fclose(m.file.release()), "cannot close " + m.out.tempPath());

  m.locateBricks(m.out.tempPath());
  given[kTableBricks] = checksum64(m.levels[0].bricks.data(), h.bricks.bytes);
  patchTable(m.out.tempPath(), h.bricks, m.levels[0].bricks.data());
  for (size_t k = 1; k < m.levels.size(); ++k) {
    LevelRecord& r = records[k - 1];
    r.tableChecksums[kTableBricks] = checksum64(m.levels[k].bricks.data(), r.bricks.bytes);
    patchTable(m.out.tempPath(), r.bricks, m.levels[k].bricks.data());
  }
  if (!records.empty()) patchTable(m.out.tempPath(), ext.levels, records.data());

  struct stat st {};
  if (::stat(m.out.tempPath().c_str(), &st) != 0)
    throw IoError("cannot stat " + m.out.tempPath() + ": " + std::strerror(errno));
  h.fileBytes = uint64_t(st.st_size);
  // Checksums of the tables as they lie in the file (what readers verify), each
  // compared with that of the records handed to HDF5.
  const TableRef* tableRefs[kTableCount] = {&h.nodes, &h.bricks, &h.selections, &h.blocks,
                                            &h.provenance};
  for (int t = 0; t < kTableCount; ++t) {
    h.tableChecksums[t] = tableChecksum(m.out.tempPath(), *tableRefs[t]);
    if (h.tableChecksums[t] != given[t])
      throw FormatError("internal: HDF5 stored a table of " + m.out.tempPath() +
                        " other than it was given");
  }
  for (const LevelRecord& r : records) {
    const TableRef* refs[kTableProvenance] = {&r.nodes, &r.bricks, &r.selections, &r.blocks};
    for (int t = 0; t < kTableProvenance; ++t)
      if (tableChecksum(m.out.tempPath(), *refs[t]) != r.tableChecksums[t])
        throw FormatError("internal: HDF5 stored a table of level " + std::to_string(r.level) +
                          " of " + m.out.tempPath() + " other than it was given");
  }
  ext.levelsChecksum = tableChecksum(m.out.tempPath(), ext.levels);
  if (ext.levelsChecksum != checksum64(records.data(), ext.levels.bytes))
    throw FormatError("internal: HDF5 stored the level table of " + m.out.tempPath() +
                      " other than it was given");
  ext.checksum = checksum64(&ext, offsetof(HeaderExtension, checksum));
  if (tables.histogram) {
    values.histogramChecksum = tableChecksum(m.out.tempPath(), values.histogram);
    if (values.histogramChecksum !=
        checksum64(tables.histogram->counts.data(), values.histogram.bytes))
      throw FormatError("internal: HDF5 stored the histogram of " + m.out.tempPath() +
                        " other than it was given");
  }
  values.checksum = checksum64(&values, offsetof(ValueExtension, checksum));
  h.checksum = checksum64(&h, offsetof(FileHeader, checksum));

  int fd = ::open(m.out.tempPath().c_str(), O_WRONLY | O_CLOEXEC);
  if (fd < 0) throw IoError("cannot reopen " + m.out.tempPath() + ": " + std::strerror(errno));
  bool headerWritten =
      ::pwrite(fd, &h, sizeof(h), 0) == ssize_t(sizeof(h)) &&
      ::pwrite(fd, &ext, sizeof(ext), kHeaderExtensionOffset) == ssize_t(sizeof(ext)) &&
      ::pwrite(fd, &world, sizeof(world), kWorldExtensionOffset) == ssize_t(sizeof(world)) &&
      ::pwrite(fd, &values, sizeof(values), kValueExtensionOffset) == ssize_t(sizeof(values));
  int e = errno;
  ::close(fd);
  if (!headerWritten)
    throw IoError("cannot write the header of " + m.out.tempPath() + ": " + std::strerror(e));
  m.fileBytes = h.fileBytes;
  for (const WriterLevel& lv : m.levels) verifyLayout(m.out.tempPath(), h, values, lv.bricks);
  m.finished = true;
}

void Writer::commit() {
  OCTVOL_CHECK(impl_->finished);
  impl_->out.commit();
}

uint64_t Writer::storedBricks() const { return impl_->storedCount; }
const std::vector<std::string>& Writer::staleTemporariesRemoved() const {
  return impl_->out.staleRemoved();
}
uint64_t Writer::fileBytes() const { return impl_->fileBytes; }

}  // namespace octvol::format
