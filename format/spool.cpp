#include "format/spool.h"

#include <fcntl.h>
#include <unistd.h>

#include <algorithm>
#include <cerrno>
#include <cstring>
#include <utility>

#include "format/error.h"

namespace octvol::format {

namespace {

// Appends are gathered into this much memory before each write (octbuild holds five
// spools per pyramid level, so a larger buffer shows in its peak memory).
constexpr size_t kAppendBufferBytes = size_t(256) << 10;

// What to do about a refused create, write or read, for the message's end.
std::string adviceFor(int err) {
  switch (err) {
    case ENOSPC:
    case EDQUOT:
      return "; free space there, or put the scratch files on a file system with more room "
             "(a run's scratch files can take about as much space as its output)";
    case EFBIG:
      return "; the file-size limit (ulimit -f) is too small for this run's scratch files";
    case EIO:
      return "; the disk reported a failure: check it, or use another folder";
    case ENOENT:
    case ENOTDIR:
      return "; name a folder that exists";
    case EACCES:
    case EPERM:
    case EROFS:
      return "; name a folder this user may write";
    default:
      return "";
  }
}

// An unnamed file in `folder`: O_TMPFILE, or where the kernel or file system lacks it
// (EOPNOTSUPP, EISDIR and ENOENT from kernels before 3.11, EINVAL), mkstemp and unlink.
int openUnnamed(const std::string& folder) {
  int fd = ::open(folder.c_str(), O_TMPFILE | O_RDWR | O_CLOEXEC, 0600);
  if (fd >= 0) return fd;
  if (errno != EOPNOTSUPP && errno != EISDIR && errno != ENOENT && errno != EINVAL) return -1;
  std::string name = folder + "/.octvol-scratch-XXXXXX";
  fd = ::mkostemp(name.data(), O_CLOEXEC);
  if (fd < 0) return -1;
  if (::unlink(name.c_str()) != 0) {
    const int e = errno;
    ::close(fd);
    errno = e;
    return -1;
  }
  return fd;
}

}  // namespace

Spool::Spool(const std::string& folder, size_t recordBytes, const std::string& what)
    : folder_(folder.empty() ? "." : folder), what_(what), recordBytes_(recordBytes) {
  OCTVOL_CHECK(recordBytes > 0);
  fd_ = openUnnamed(folder_);
  if (fd_ < 0) fail("create", errno);
}

Spool::~Spool() {
  if (fd_ >= 0) ::close(fd_);
}

Spool::Spool(Spool&& o) noexcept
    : folder_(std::move(o.folder_)),
      what_(std::move(o.what_)),
      recordBytes_(o.recordBytes_),
      fd_(std::exchange(o.fd_, -1)),
      count_(std::exchange(o.count_, 0)),
      fileBytes_(std::exchange(o.fileBytes_, 0)),
      buffer_(std::move(o.buffer_)) {
  o.buffer_.clear();
}

Spool& Spool::operator=(Spool&& o) noexcept {
  if (this != &o) {
    if (fd_ >= 0) ::close(fd_);
    folder_ = std::move(o.folder_);
    what_ = std::move(o.what_);
    recordBytes_ = o.recordBytes_;
    fd_ = std::exchange(o.fd_, -1);
    count_ = std::exchange(o.count_, 0);
    fileBytes_ = std::exchange(o.fileBytes_, 0);
    buffer_ = std::move(o.buffer_);
    o.buffer_.clear();
  }
  return *this;
}

void Spool::fail(const char* doing, int err) const {
  throw IoError(std::string("cannot ") + doing + " a scratch file in " + folder_ + " (" + what_ +
                "): " + std::strerror(err) + adviceFor(err));
}

void Spool::writeAt(const uint8_t* data, size_t bytes) {
  while (bytes) {
    const ssize_t n = ::pwrite(fd_, data, bytes, off_t(fileBytes_));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) fail("write", n == 0 ? EIO : errno);
    data += n;
    bytes -= size_t(n);
    fileBytes_ += uint64_t(n);
  }
}

void Spool::append(const void* records, uint64_t count) {
  OCTVOL_CHECK(fd_ >= 0);
  const auto* p = static_cast<const uint8_t*>(records);
  const size_t bytes = size_t(count * recordBytes_);
  if (buffer_.size() + bytes > kAppendBufferBytes) flush();
  if (bytes >= kAppendBufferBytes) {
    writeAt(p, bytes);
  } else {
    if (buffer_.capacity() < kAppendBufferBytes) buffer_.reserve(kAppendBufferBytes);
    buffer_.insert(buffer_.end(), p, p + bytes);
  }
  count_ += count;
}

void Spool::flush() {
  if (buffer_.empty()) return;
  writeAt(buffer_.data(), buffer_.size());
  buffer_.clear();
}

void Spool::read(uint64_t first, uint64_t count, void* out) const {
  OCTVOL_CHECK(first <= count_ && count <= count_ - first);
  auto* dst = static_cast<uint8_t*>(out);
  uint64_t at = first * recordBytes_;
  const uint64_t end = (first + count) * recordBytes_;
  // The part in the file, then the part still in the append buffer.
  while (at < std::min(end, fileBytes_)) {
    const ssize_t n = ::pread(fd_, dst, size_t(std::min(end, fileBytes_) - at), off_t(at));
    if (n < 0 && errno == EINTR) continue;
    if (n <= 0) fail("read back", n == 0 ? EIO : errno);
    dst += n;
    at += uint64_t(n);
  }
  if (at < end) std::memcpy(dst, buffer_.data() + (at - fileBytes_), size_t(end - at));
}

// ---- Cursor -------------------------------------------------------------------------

Spool::Cursor::Cursor(const Spool& spool, uint64_t first, uint64_t count, size_t bufferRecords)
    : spool_(&spool), position_(first), end_(first + count), bufferRecords_(bufferRecords) {
  OCTVOL_CHECK(bufferRecords > 0 && first <= spool.count() && count <= spool.count() - first);
}

const void* Spool::Cursor::next() {
  if (at_ == filled_) {
    if (position_ == end_) return nullptr;
    const size_t n = size_t(std::min<uint64_t>(bufferRecords_, end_ - position_));
    // Sized once, for the first fill (the largest).
    if (buffer_.empty()) buffer_.resize(n * spool_->recordBytes());
    spool_->read(position_, n, buffer_.data());
    position_ += n;
    at_ = 0;
    filled_ = n;
  }
  return buffer_.data() + at_++ * spool_->recordBytes();
}

}  // namespace octvol::format
