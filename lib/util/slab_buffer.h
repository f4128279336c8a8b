// Memory for octbuild's slab buffers: anonymous pages, on 2 MiB pages where the
// kernel allows (MADV_HUGEPAGE; Debian's default is "madvise").
//
// Why: the passes read a slab brick by brick, 32 voxels from each of a thousand rows
// that lie a row (4 KiB or more) apart, so with 4 KiB pages nearly every row is a TLB
// miss; on 2 MiB pages a brick's rows share a few entries.
#pragma once

#include <cstddef>
#include <utility>

namespace octvol {

class SlabBufferBytes {
 public:
  SlabBufferBytes() = default;
  explicit SlabBufferBytes(size_t bytes);  // zeroed; throws std::bad_alloc
  ~SlabBufferBytes();
  SlabBufferBytes(SlabBufferBytes&& o) noexcept { swap(o); }
  SlabBufferBytes& operator=(SlabBufferBytes&& o) noexcept {
    SlabBufferBytes(std::move(o)).swap(*this);
    return *this;
  }
  SlabBufferBytes(const SlabBufferBytes&) = delete;
  SlabBufferBytes& operator=(const SlabBufferBytes&) = delete;

  void* data() const { return data_; }
  size_t bytes() const { return bytes_; }

 private:
  void swap(SlabBufferBytes& o) noexcept {
    std::swap(data_, o.data_);
    std::swap(bytes_, o.bytes_);
    std::swap(mapped_, o.mapped_);
  }
  void* data_ = nullptr;
  size_t bytes_ = 0;
  size_t mapped_ = 0;
};

// `count` voxels of type T, zeroed.
template <class T>
class SlabBuffer {
 public:
  SlabBuffer() = default;
  explicit SlabBuffer(size_t count) : bytes_(count * sizeof(T)), count_(count) {}

  T* data() { return static_cast<T*>(bytes_.data()); }
  const T* data() const { return static_cast<const T*>(bytes_.data()); }
  size_t size() const { return count_; }

 private:
  SlabBufferBytes bytes_;
  size_t count_ = 0;
};

}  // namespace octvol
