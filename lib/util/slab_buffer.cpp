#include "lib/util/slab_buffer.h"

#include <sys/mman.h>

#include <new>

namespace octvol {

namespace {
constexpr size_t kHugePage = size_t(2) << 20;
}

SlabBufferBytes::SlabBufferBytes(size_t bytes) : bytes_(bytes) {
  if (bytes == 0) return;
  // Rounded up to whole huge pages, so the kernel can back all of it with them.
  mapped_ = (bytes + kHugePage - 1) / kHugePage * kHugePage;
  void* p = ::mmap(nullptr, mapped_, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  if (p == MAP_FAILED) throw std::bad_alloc();
  ::madvise(p, mapped_, MADV_HUGEPAGE);  // advice: without it, 4 KiB pages, same results
  data_ = p;
}

SlabBufferBytes::~SlabBufferBytes() {
  if (data_) ::munmap(data_, mapped_);
}

}  // namespace octvol
