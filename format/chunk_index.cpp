#include "format/chunk_index.h"

#include <fcntl.h>
#include <unistd.h>

#include <cerrno>
#include <cstring>
#include <vector>

#include "format/error.h"

namespace octvol::format {

namespace {

constexpr uint16_t kLayoutMessage = 0x0008;
constexpr uint16_t kContinuationMessage = 0x0010;
constexpr int kRank = 3;
constexpr size_t kKeyBytes = 8 + 8 * (kRank + 1);  // size, mask, one offset per dimension + 1
constexpr int kMaxTreeDepth = 64;

uint64_t le(const uint8_t* p, int bytes) {
  uint64_t v = 0;
  for (int i = bytes - 1; i >= 0; --i) v = v << 8 | p[i];
  return v;
}

class FileBytes {
 public:
  FileBytes(const std::string& path, uint64_t base) : path_(path), base_(base) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0) throw IoError("cannot reopen " + path + ": " + std::strerror(errno));
  }
  ~FileBytes() { ::close(fd_); }
  FileBytes(const FileBytes&) = delete;
  FileBytes& operator=(const FileBytes&) = delete;

  // `n` bytes at HDF5 address `address`; false past the end of the file.
  bool read(uint64_t address, size_t n, std::vector<uint8_t>& out) const {
    out.resize(n);
    for (size_t done = 0; done < n;) {
      const ssize_t got = ::pread(fd_, out.data() + done, n - done, off_t(base_ + address + done));
      if (got < 0 && errno == EINTR) continue;
      if (got < 0) throw IoError("cannot read back " + path_ + ": " + std::strerror(errno));
      if (got == 0) return false;
      done += size_t(got);
    }
    return true;
  }

 private:
  std::string path_;
  uint64_t base_;
  int fd_ = -1;
};

// The chunk B-tree's address from the dataset's version-1 object header; 0 if the
// header is not what the writer makes.
uint64_t chunkTreeAddress(const FileBytes& file, uint64_t objectHeader) {
  std::vector<uint8_t> b;
  if (!file.read(objectHeader, 16, b) || b[0] != 1) return 0;
  const uint64_t messages = le(&b[2], 2);
  struct Block {
    uint64_t address, bytes;
  };
  std::vector<Block> blocks{{objectHeader + 16, le(&b[8], 4)}};
  uint64_t seen = 0;
  for (size_t k = 0; k < blocks.size() && k < 64; ++k) {
    if (!file.read(blocks[k].address, size_t(blocks[k].bytes), b)) return 0;
    for (size_t at = 0; at + 8 <= b.size() && seen < messages; ++seen) {
      const uint16_t type = uint16_t(le(&b[at], 2));
      const size_t size = size_t(le(&b[at + 2], 2));
      const uint8_t* data = &b[at + 8];
      if (at + 8 + size > b.size()) return 0;
      if (type == kContinuationMessage && size >= 16)
        blocks.push_back({le(data, 8), le(data + 8, 8)});
      if (type == kLayoutMessage) {
        // Version 3, class 2 (chunked), dimensionality rank + 1, then the tree's address.
        if (size < 11 || data[0] != 3 || data[1] != 2 || data[2] != kRank + 1) return 0;
        return le(data + 3, 8);
      }
      at += 8 + size;
    }
  }
  return 0;
}

bool walk(const FileBytes& file, uint64_t node, int depth, int expectLevel,
          const std::function<void(const ChunkLocation&)>& each) {
  if (depth > kMaxTreeDepth) return false;
  std::vector<uint8_t> b;
  if (!file.read(node, 24, b) || std::memcmp(b.data(), "TREE", 4) != 0 || b[4] != 1) return false;
  const int level = b[5];
  const size_t entries = size_t(le(&b[6], 2));
  if (expectLevel >= 0 && level != expectLevel) return false;
  if (!file.read(node + 24, entries * (kKeyBytes + 8) + kKeyBytes, b)) return false;
  for (size_t i = 0; i < entries; ++i) {
    const uint8_t* key = &b[i * (kKeyBytes + 8)];
    const uint64_t child = le(key + kKeyBytes, 8);
    if (level > 0) {
      if (!walk(file, child, depth + 1, level - 1, each)) return false;
      continue;
    }
    ChunkLocation c;
    c.bytes = uint32_t(le(key, 4));
    c.filterMask = uint32_t(le(key + 4, 4));
    for (int a = 0; a < kRank; ++a) c.offset[a] = le(key + 8 + 8 * a, 8);
    c.address = child;
    each(c);
  }
  return true;
}

}  // namespace

bool forEachChunk(const std::string& path, uint64_t base, uint64_t objectHeader,
                  const std::function<void(const ChunkLocation&)>& each) {
  FileBytes file(path, base);
  // Superblock version 0 or 1 with 8-byte offsets and lengths: what HDF5 writes by default.
  std::vector<uint8_t> sb;
  if (!file.read(0, 16, sb) || std::memcmp(sb.data(), "\x89HDF\r\n\x1a\n", 8) != 0 || sb[8] > 1 ||
      sb[13] != 8 || sb[14] != 8)
    return false;
  const uint64_t tree = chunkTreeAddress(file, objectHeader);
  if (tree == ~uint64_t(0)) return true;  // the undefined address: no chunk was written
  return tree != 0 && walk(file, tree, 0, -1, each);
}

}  // namespace octvol::format
