// Work counted as it is done, for a progress display that reads it from another
// thread: a frame's tiles (the raycaster) or blocks (the texture mapper).
//
// The design choice is to keep the display out of the rendering loop: the threads
// that do the work add to one atomic (relaxed, once per tile or block: a few
// hundred times a frame), and whoever shows progress polls it at its own pace, so
// no callback runs on a worker thread and nothing the work computes depends on it.
// The total and the count share one 64-bit word, so a reader never sees one piece
// of work's count against another's total.
//
// Ownership: the caller owns the counter and passes it to the renderer for one
// frame; it must outlive that call. Any thread may read it at any time.
#pragma once

#include <algorithm>
#include <atomic>
#include <cstdint>

namespace octvol {

class WorkCounter {
 public:
  // A new piece of work of `total` units (below 2^32), none of them done.
  void start(uint64_t total) { word_.store(std::min<uint64_t>(total, kMask) << 32); }
  // `units` more are done (any thread).
  void add(uint64_t units = 1) { word_.fetch_add(units, std::memory_order_relaxed); }

  uint64_t done() const { return word_.load() & kMask; }
  uint64_t total() const { return word_.load() >> 32; }
  // done / total in [0, 1]; 0 while the total is 0.
  double fraction() const {
    const uint64_t w = word_.load();
    const uint64_t total = w >> 32, done = w & kMask;
    return total == 0 ? 0.0 : std::min(1.0, double(done) / double(total));
  }

 private:
  static constexpr uint64_t kMask = 0xffffffffu;
  std::atomic<uint64_t> word_{0};
};

}  // namespace octvol
