#include "lib/build/histogram_builder.h"

#include <tbb/blocked_range.h>
#include <tbb/enumerable_thread_specific.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <type_traits>

#include "format/error.h"

namespace octvol {

namespace {

// floor(x / 2^s) for s >= 0.
int64_t floorShift(int64_t x, int s) { return s >= 63 ? (x < 0 ? -1 : 0) : x >> s; }

// One thread's counts of a slab: four sets of bins (see countRow()), merged per slab.
struct LocalCounts {
  std::vector<uint64_t> bins;
  uint64_t nan = 0, posInf = 0, negInf = 0;
};

// floor(q) for |q| < 2^62, without the library call std::floor is at baseline x86-64.
int64_t floorOf(double q) {
  const int64_t t = int64_t(q);
  return t - (q < double(t) ? 1 : 0);
}

// Where a slab's voxels are counted: bins from `first`, 2^k wide (1 / scale).
struct Bins {
  int k = 0;
  int64_t first = 0;
  double scale = 1.0;
};

// Counts `n` voxels of value `v`.
template <class T>
void countValue(T v, uint64_t n, const Bins& b, LocalCounts& l) {
  if constexpr (std::is_integral_v<T>) {
    l.bins[size_t((int64_t(v) >> b.k) - b.first)] += n;
  } else if (std::isfinite(v)) {
    l.bins[size_t(floorOf(double(v) * b.scale) - b.first)] += n;  // scale: exact
  } else if (std::isnan(v)) {
    l.nan += n;
  } else {
    (v > 0 ? l.posInf : l.negInf) += n;
  }
}

// Counts one row of `width` voxels into `l`'s four sets of bins (merged once per slab).
// Runs of one value (the background of a sparse volume, a segment of a label map) are
// counted a chunk at a time; the test of a chunk is branch-free, so it costs little on
// noise.
template <class T>
void countRow(const T* row, uint32_t width, const Bins& b, LocalCounts& l) {
  constexpr uint32_t kChunk = 16;
  uint32_t x = 0;
  for (; x + kChunk <= width; x += kChunk) {
    const T v0 = row[x];
    bool same = true;
    for (uint32_t j = 0; j < kChunk; ++j) same &= row[x + j] == v0;  // vectorized: no exit
    if (same) {
      countValue(v0, kChunk, b, l);  // never NaN: NaN equals nothing
      continue;
    }
    // Four sets of bins, so that equal neighbours do not wait on each other's stores.
    const size_t n = l.bins.size() / 4;
    uint64_t *c0 = l.bins.data(), *c1 = c0 + n, *c2 = c1 + n, *c3 = c2 + n;
    if constexpr (std::is_integral_v<T>) {
      const auto bin = [&b](T v) { return (int64_t(v) >> b.k) - b.first; };
      for (uint32_t j = 0; j < kChunk; j += 4) {
        ++c0[bin(row[x + j])];
        ++c1[bin(row[x + j + 1])];
        ++c2[bin(row[x + j + 2])];
        ++c3[bin(row[x + j + 3])];
      }
    } else {
      bool finite = true;
      for (uint32_t j = 0; j < kChunk; ++j) finite &= std::isfinite(row[x + j]);
      if (!finite) {
        for (uint32_t j = 0; j < kChunk; ++j) countValue(row[x + j], 1, b, l);
        continue;
      }
      const auto bin = [&b](T v) { return floorOf(double(v) * b.scale) - b.first; };
      for (uint32_t j = 0; j < kChunk; j += 4) {
        ++c0[bin(row[x + j])];
        ++c1[bin(row[x + j + 1])];
        ++c2[bin(row[x + j + 2])];
        ++c3[bin(row[x + j + 3])];
      }
    }
  }
  for (; x < width; ++x) countValue(row[x], 1, b, l);
}

}  // namespace

HistogramBuilder::HistogramBuilder(format::VoxelType type)
    : integral_(type != format::VoxelType::kFloat32),
      lo_(std::numeric_limits<double>::infinity()),
      hi_(-std::numeric_limits<double>::infinity()) {}

void HistogramBuilder::widen(double lo, double hi) {
  const double newLo = std::min(lo_, lo), newHi = std::max(hi_, hi);
  if (newLo == lo_ && newHi == hi_) return;
  const format::BinLayout next = format::binLayoutFor(newLo, newHi, integral_);
  std::vector<uint64_t> merged(next.count, 0);
  if (lo_ <= hi_) {
    // The rule's width only grows with the range, and a wider bin holds whole narrower ones.
    OCTVOL_CHECK(next.log2Width >= layout_.log2Width);
    const int shift = next.log2Width - layout_.log2Width;
    for (size_t i = 0; i < counts_.size(); ++i) {
      if (counts_[i] == 0) continue;
      const int64_t bin = floorShift(layout_.first + int64_t(i), shift) - next.first;
      OCTVOL_CHECK(bin >= 0 && uint64_t(bin) < next.count);
      merged[size_t(bin)] += counts_[i];
    }
  }
  counts_ = std::move(merged);
  layout_ = next;
  lo_ = newLo;
  hi_ = newHi;
}

template <class T>
void HistogramBuilder::addBoxes(const SlabView<T>& view, std::span<const Box> boxes, double lo,
                                double hi) {
  if (lo <= hi) widen(lo, hi);
  const size_t bins = counts_.size();
  const size_t sets = 4;  // see countRow()
  tbb::enumerable_thread_specific<LocalCounts> locals([bins, sets] {
    LocalCounts l;
    l.bins.assign(bins * sets, 0);
    return l;
  });
  const Bins at{layout_.log2Width, layout_.first, std::ldexp(1.0, -layout_.log2Width)};
  tbb::parallel_for(
      tbb::blocked_range<size_t>(0, boxes.size()), [&](const tbb::blocked_range<size_t>& r) {
        LocalCounts& l = locals.local();
        for (size_t i = r.begin(); i != r.end(); ++i) {
          const Box& b = boxes[i];
          if (b.value) {
            countValue(T(*b.value), uint64_t(b.extent.x) * b.extent.y * b.extent.z, at, l);
            continue;
          }
          for (uint32_t z = 0; z < b.extent.z; ++z)
            for (uint32_t y = 0; y < b.extent.y; ++y)
              countRow(view.row(b.origin.y + y, b.origin.z + z) + b.origin.x, b.extent.x, at, l);
        }
      });
  for (const LocalCounts& l : locals) {
    for (size_t i = 0; i < bins * sets; ++i) counts_[i % bins] += l.bins[i];
    nan_ += l.nan;
    posInf_ += l.posInf;
    negInf_ += l.negInf;
  }
}

format::ValueHistogram HistogramBuilder::result() const {
  format::ValueHistogram h;
  h.integral = integral_;
  h.nanVoxels = nan_;
  h.posInfVoxels = posInf_;
  h.negInfVoxels = negInf_;
  if (lo_ > hi_) {  // no finite voxel: no bins
    h.valueMin = h.valueMax = std::numeric_limits<double>::quiet_NaN();
    return h;
  }
  h.log2Width = layout_.log2Width;
  h.firstBin = layout_.first;
  h.counts = counts_;
  h.valueMin = lo_;
  h.valueMax = hi_;
  return h;
}

template void HistogramBuilder::addBoxes<uint8_t>(const SlabView<uint8_t>&,
                                                  std::span<const HistogramBuilder::Box>, double,
                                                  double);
template void HistogramBuilder::addBoxes<uint16_t>(const SlabView<uint16_t>&,
                                                   std::span<const HistogramBuilder::Box>, double,
                                                   double);
template void HistogramBuilder::addBoxes<int16_t>(const SlabView<int16_t>&,
                                                  std::span<const HistogramBuilder::Box>, double,
                                                  double);
template void HistogramBuilder::addBoxes<float>(const SlabView<float>&,
                                                std::span<const HistogramBuilder::Box>, double,
                                                double);

}  // namespace octvol
