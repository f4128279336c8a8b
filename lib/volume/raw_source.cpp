// Headerless raw volumes, and the contiguous pread() reader that NIfTI .nii shares.
//
// The file is never mapped or read whole: each slab is one pread() at its offset, so
// a volume larger than memory streams in slab-sized pieces. The next slab is read
// into the page cache ahead of time (prefetch(), on another thread); a file larger
// than half the machine's memory has each
// slab dropped from the page cache once read (DONTNEED), so that reading it does not
// evict the output the writer is working on.
#include <fcntl.h>
#include <sys/stat.h>
#include <tbb/parallel_for.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <vector>

#include "format/error.h"
#include "format/voxel_type.h"
#include "lib/volume/volume_source.h"

namespace octvol {

namespace {

std::string dimsText(const glm::u32vec3& d) {
  return std::to_string(d.x) + "x" + std::to_string(d.y) + "x" + std::to_string(d.z);
}

class RawSource final : public VolumeSource {
 public:
  RawSource(const std::string& path, const VolumeInfo& info, ByteOrder order, uint64_t offset)
      : path_(path), info_(info), order_(order), offset_(offset) {
    fd_ = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
    if (fd_ < 0)
      throw IoError("cannot open " + path + ": " + std::strerror(errno) + "; check the path");
    const long pages = ::sysconf(_SC_PHYS_PAGES), pageBytes = ::sysconf(_SC_PAGESIZE);
    dropBehind_ =
        pages > 0 && pageBytes > 0 &&
        info_.voxelCount() * info_.sampleBytes() > uint64_t(pages) * uint64_t(pageBytes) / 2;
  }
  ~RawSource() override { ::close(fd_); }
  RawSource(const RawSource&) = delete;
  RawSource& operator=(const RawSource&) = delete;

  const VolumeInfo& info() const override { return info_; }

  // `bytes` at file offset `at`, for slices z0 .. z0 + nz - 1.
  void readBytes(unsigned char* out, uint64_t at, uint64_t bytes, uint32_t z0, uint32_t nz) const {
    // pread may return less than asked (large requests, signals); loop until done.
    for (uint64_t done = 0; done < bytes;) {
      const ssize_t got = ::pread(fd_, out + done, size_t(bytes - done), off_t(at + done));
      if (got < 0) {
        if (errno == EINTR) continue;
        throw IoError("cannot read " + path_ + " at byte " + std::to_string(at + done) + ": " +
                      std::strerror(errno));
      }
      if (got == 0)
        throw InputError(path_ + " ended at byte " + std::to_string(at + done) +
                         " while reading slices " + std::to_string(z0) + ".." +
                         std::to_string(z0 + nz - 1) +
                         "; was the file truncated while being read?");
      done += uint64_t(got);
    }
  }
  bool canPrefetch() const override { return true; }

  // Puts the slices in the page cache before readSlab() asks for them: first every
  // piece is asked for (posix_fadvise WILLNEED, which returns at once and lets the
  // disk work on many requests together: 3x the rate of plain reading on the test
  // machine), then read once through a small buffer, which waits for what is still
  // in flight and reads what the kernel left out. Speed only: a read that fails here
  // is left for readSlab() to report.
  void prefetch(uint32_t z0, uint32_t nz) override {
    constexpr size_t kPiece = size_t(8) << 20;
    scratch_.resize(kPiece);
    const uint64_t start = offset_ + uint64_t(z0) * info_.sliceBytes();
    const uint64_t bytes = uint64_t(nz) * info_.sliceBytes();
    for (uint64_t done = 0; done < bytes; done += uint64_t(1) << 20)
      ::posix_fadvise(fd_, off_t(start + done),
                      off_t(std::min<uint64_t>(uint64_t(1) << 20, bytes - done)),
                      POSIX_FADV_WILLNEED);
    for (uint64_t done = 0; done < bytes;) {
      const ssize_t got =
          ::pread(fd_, scratch_.data(), size_t(std::min<uint64_t>(kPiece, bytes - done)),
                  off_t(start + done));
      if (got < 0 && errno == EINTR) continue;
      if (got <= 0) return;
      done += uint64_t(got);
    }
  }
  void release(uint32_t z0, uint32_t nz) override {
    if (dropBehind_)
      ::posix_fadvise(fd_, off_t(offset_ + uint64_t(z0) * info_.sliceBytes()),
                      off_t(uint64_t(nz) * info_.sliceBytes()), POSIX_FADV_DONTNEED);
  }

  void readSlab(uint32_t z0, uint32_t nz, void* dst) override {
    OCTVOL_CHECK(uint64_t(z0) + nz <= info_.dims.z);
    const uint64_t bytes = uint64_t(nz) * info_.sliceBytes();
    const uint64_t start = offset_ + uint64_t(z0) * info_.sliceBytes();
    // In pieces on every core: from the page cache the copy is the cost, and one
    // thread copies at a fraction of what the memory allows.
    constexpr uint64_t kPiece = uint64_t(8) << 20;
    auto* out = static_cast<unsigned char*>(dst);
    tbb::parallel_for(uint64_t(0), (bytes + kPiece - 1) / kPiece, [&](uint64_t p) {
      const uint64_t begin = p * kPiece, end = std::min(bytes, begin + kPiece);
      readBytes(out + begin, start + begin, end - begin, z0, nz);
    });
    volume_detail::toHostOrder(dst, uint64_t(nz) * info_.dims.x * info_.dims.y, info_.sampleBytes(),
                               order_);
  }

 private:
  std::string path_;
  VolumeInfo info_;
  ByteOrder order_;
  uint64_t offset_;
  int fd_ = -1;
  bool dropBehind_ = false;
  std::vector<unsigned char> scratch_;  // prefetch() reads through it
};

}  // namespace

namespace volume_detail {

std::unique_ptr<VolumeSource> openContiguousVolume(const std::string& path, const VolumeInfo& info,
                                                   ByteOrder order, uint64_t offset) {
  return std::make_unique<RawSource>(path, info, order, offset);
}

void toHostOrder(void* data, uint64_t count, VoxelType type, ByteOrder order) {
  toHostOrder(data, count, format::voxelBytes(type), order);
}

namespace {

template <class U, class Swap>
void swapEach(unsigned char* bytes, uint64_t count, Swap swap) {
  for (uint64_t i = 0; i < count; ++i) {
    U v;
    std::memcpy(&v, bytes + sizeof(U) * i, sizeof(U));
    v = swap(v);
    std::memcpy(bytes + sizeof(U) * i, &v, sizeof(U));
  }
}

}  // namespace

void toHostOrder(void* data, uint64_t count, size_t valueBytes, ByteOrder order) {
  if (order == ByteOrder::kLittle) return;  // the host is little-endian (format/layout.h)
  auto* bytes = static_cast<unsigned char*>(data);
  switch (valueBytes) {
    case 2:
      swapEach<uint16_t>(bytes, count, [](uint16_t v) { return __builtin_bswap16(v); });
      break;
    case 4:
      swapEach<uint32_t>(bytes, count, [](uint32_t v) { return __builtin_bswap32(v); });
      break;
    case 8:
      swapEach<uint64_t>(bytes, count, [](uint64_t v) { return __builtin_bswap64(v); });
      break;
    default:
      break;  // single bytes have no order
  }
}

size_t preadUpTo(int fd, const std::string& path, void* dst, size_t n, uint64_t offset) {
  auto* out = static_cast<unsigned char*>(dst);
  size_t got = 0;
  while (got < n) {
    const ssize_t r = ::pread(fd, out + got, n - got, off_t(offset + got));
    if (r < 0 && errno == EINTR) continue;
    if (r < 0) throw IoError("cannot read " + path + ": " + std::strerror(errno));
    if (r == 0) break;
    got += size_t(r);
  }
  return got;
}

}  // namespace volume_detail

std::unique_ptr<VolumeSource> openRawVolume(const std::string& path, const RawParams& params) {
  const bool wide = params.wide != WideType::kNone;
  // (float32 has a wide type's 4 bytes; float64's 8 are checked below.)
  validateDims(params.dims, wide ? VoxelType::kFloat32 : params.type, path);

  struct stat st {};
  if (::stat(path.c_str(), &st) != 0)
    throw IoError("cannot open " + path + ": " + std::strerror(errno) + "; check the path");
  if (!S_ISREG(st.st_mode))
    throw InputError(path + " is not a regular file; a raw volume must be a file");

  // The size must match exactly: a wrong --dims or --type almost never gives the
  // right size by chance, so this catches most mistakes before anything is built.
  VolumeInfo info;
  info.dims = params.dims;
  info.type = params.type;
  info.wide = params.wide;
  const char* typeName = wide ? wideTypeName(params.wide) : format::voxelTypeName(params.type);
  uint64_t dataBytes = 0, expected = 0;
  const bool overflow =
      __builtin_mul_overflow(info.voxelCount(), uint64_t(info.sampleBytes()), &dataBytes) ||
      __builtin_add_overflow(dataBytes, params.headerBytes, &expected);
  const auto actual = uint64_t(st.st_size);
  if (overflow || expected != actual) {
    throw InputError(path + ": expected " +
                     (overflow ? std::string("more than 2^64") : std::to_string(expected)) +
                     " bytes (" + std::to_string(params.headerBytes) + "-byte header + " +
                     dimsText(params.dims) + " " + typeName + " = " + std::to_string(dataBytes) +
                     " bytes of voxels), but the file has " + std::to_string(actual) +
                     " bytes; check --dims, --type and --header");
  }

  info.spacing = params.spacing;
  info.format = "raw";
  info.description = "raw " + std::filesystem::path(path).filename().string();
  return volume_detail::openContiguousVolume(path, info, params.byteOrder, params.headerBytes);
}

}  // namespace octvol
