#include "format/mapped_file.h"

#include <fcntl.h>
#include <sys/mman.h>
#include <sys/stat.h>
#include <unistd.h>

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <csignal>
#include <cstring>
#include <mutex>

#include "format/error.h"

namespace octvol::format {

namespace {

// ---- A file that shrinks while it is mapped ----
//
// Reading a mapped page that lies past the file's end (another process truncated or
// rewrote the file in place) raises SIGBUS. The handler below, for an address inside
// one of our mappings, maps zero pages over the rest of that mapping, so the read
// completes with zeros, and marks the mapping truncated; the reader then refuses what
// it read (MappedFile::checkIntact) with a FormatError instead of dying. For any other
// address, the handler that was installed before ours (or the default action) runs.

struct MappingSlot {
  std::atomic<uintptr_t> begin{0}, end{0};
  std::atomic<bool> truncated{false};
};
constexpr int kMaxMappings = 64;
MappingSlot gMappings[kMaxMappings];
struct sigaction gPreviousBusAction {};

void onBusError(int sig, siginfo_t* info, void* context) {
  const uintptr_t a = reinterpret_cast<uintptr_t>(info->si_addr);
  for (MappingSlot& m : gMappings) {
    const uintptr_t begin = m.begin.load(), end = m.end.load();
    if (begin == 0 || a < begin || a >= end) continue;
    const uintptr_t page = uintptr_t(sysconf(_SC_PAGESIZE));
    const uintptr_t from = a / page * page;
    // mmap(2) is a plain system call here; the read that faulted then sees zeros.
    if (mmap(reinterpret_cast<void*>(from), end - from, PROT_READ,
             MAP_PRIVATE | MAP_ANONYMOUS | MAP_FIXED, -1, 0) != MAP_FAILED) {
      m.truncated.store(true);
      return;
    }
    break;
  }
  if (gPreviousBusAction.sa_flags & SA_SIGINFO) {
    if (gPreviousBusAction.sa_sigaction) return gPreviousBusAction.sa_sigaction(sig, info, context);
  } else if (gPreviousBusAction.sa_handler != SIG_DFL && gPreviousBusAction.sa_handler != SIG_IGN &&
             gPreviousBusAction.sa_handler) {
    return gPreviousBusAction.sa_handler(sig);
  }
  signal(sig, SIG_DFL);
  raise(sig);
}

void installBusHandler() {
  static std::once_flag once;
  std::call_once(once, [] {
    struct sigaction sa {};
    sa.sa_sigaction = onBusError;
    sa.sa_flags = SA_SIGINFO | SA_NODEFER;
    sigemptyset(&sa.sa_mask);
    sigaction(SIGBUS, &sa, &gPreviousBusAction);
  });
}

int claimMapping(const uint8_t* data, uint64_t size) {
  for (int i = 0; i < kMaxMappings; ++i) {
    uintptr_t expected = 0;
    if (gMappings[i].begin.compare_exchange_strong(expected, reinterpret_cast<uintptr_t>(data))) {
      gMappings[i].truncated.store(false);
      gMappings[i].end.store(reinterpret_cast<uintptr_t>(data) + size);
      return i;
    }
  }
  return -1;  // more mappings than slots: such a one dies of SIGBUS as before
}

}  // namespace

MappedFile::MappedFile(const std::string& path) : path_(path) {
  int fd = ::open(path.c_str(), O_RDONLY | O_CLOEXEC);
  if (fd < 0) throw IoError("cannot open " + path + ": " + std::strerror(errno));
  struct stat st {};
  if (fstat(fd, &st) != 0 || !S_ISREG(st.st_mode)) {
    ::close(fd);
    throw IoError(path + ": not a regular file");
  }
  size_ = uint64_t(st.st_size);
  if (size_ > 0) {
    void* p = mmap(nullptr, size_, PROT_READ, MAP_PRIVATE, fd, 0);
    if (p == MAP_FAILED) {
      int e = errno;
      ::close(fd);
      throw IoError("cannot map " + path + ": " + std::strerror(e));
    }
    data_ = static_cast<const uint8_t*>(p);
    installBusHandler();
    slot_ = claimMapping(data_, size_);
  }
  ::close(fd);
}

MappedFile::~MappedFile() {
  if (slot_ >= 0) {
    gMappings[slot_].end.store(0);
    gMappings[slot_].begin.store(0);
  }
  if (data_) munmap(const_cast<uint8_t*>(data_), size_);
}

bool MappedFile::truncated() const { return slot_ >= 0 && gMappings[slot_].truncated.load(); }

void MappedFile::checkIntact() const {
  if (!truncated()) return;
  struct stat st {};
  const std::string now =
      ::stat(path_.c_str(), &st) == 0 ? std::to_string(st.st_size) + " bytes" : "gone";
  throw FormatError(path_ + " was cut short while being read (it had " + std::to_string(size_) +
                    " bytes when opened, now " + now +
                    "): another program truncated or rewrote it in place; write .octv files "
                    "by replacing them (octbuild does), and run again");
}

void MappedFile::release(uint64_t offset, uint64_t bytes) const {
  if (!data_ || offset >= size_ || bytes == 0) return;
  const uint64_t page = uint64_t(sysconf(_SC_PAGESIZE));
  const uint64_t lo = offset / page * page, hi = std::min(size_, offset + bytes);
  // A private read-only mapping: dropped pages are read back from the file.
  madvise(const_cast<uint8_t*>(data_) + lo, size_t(hi - lo), MADV_DONTNEED);
}

}  // namespace octvol::format
