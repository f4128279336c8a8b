#include "lib/select/region_selector.h"

#include <cmath>
#include <limits>

#include "format/error.h"

namespace octvol {

// ---- SelectionStats --------------------------------------------------------------

void SelectionStats::add(const SelectionStats& o) {
  for (size_t k = 0; k < blocksPerLog2.size(); ++k) blocksPerLog2[k] += o.blocksPerLog2[k];
  nonEmptyVoxels += o.nonEmptyVoxels;
  coveredVoxels += o.coveredVoxels;
}

uint64_t SelectionStats::blockCount() const {
  uint64_t n = 0;
  for (uint64_t c : blocksPerLog2) n += c;
  return n;
}

// ---- RangeClassifier -------------------------------------------------------------

namespace {
inline uint8_t classOf(double v, double lo, double hi) {
  if (!std::isfinite(v)) return 0;  // NaN and +-Inf are empty for every range (--nan)
  return v < lo ? 1 : (v > hi ? 4 : 2);
}
}  // namespace

template <class T>
RangeClassifier<T>::RangeClassifier(double lo, double hi) : lo_(lo), hi_(hi) {
  if constexpr (std::is_integral_v<T>) {
    constexpr int64_t kMin = std::numeric_limits<T>::min();
    constexpr int64_t kMax = std::numeric_limits<T>::max();
    table_.resize(size_t(kMax - kMin + 1));
    for (int64_t v = kMin; v <= kMax; ++v) table_[size_t(v - kMin)] = classOf(double(v), lo, hi);
  }
}

template <class T>
uint8_t RangeClassifier<T>::operator()(T v) const {
  if constexpr (std::is_integral_v<T>)
    return table_[size_t(int64_t(v) - int64_t(std::numeric_limits<T>::min()))];
  else
    return classOf(double(v), lo_, hi_);
}

template class RangeClassifier<uint8_t>;
template class RangeClassifier<uint16_t>;
template class RangeClassifier<int16_t>;
template class RangeClassifier<float>;

// ---- RegionSelector --------------------------------------------------------------

uint64_t voxelsInVolume(const glm::u32vec3& origin, uint32_t size, const glm::u32vec3& dims) {
  uint64_t n = 1;
  for (int a = 0; a < 3; ++a) {
    if (origin[a] >= dims[a]) return 0;
    n *= std::min<uint64_t>(size, dims[a] - origin[a]);
  }
  return n;
}

RegionSelector::RegionSelector(const BlockRatios& ratios)
    : ratios_(ratios), regionLog2_(ratios.maxLog2()), minLog2_(ratios.minLog2()) {
  ratios_.validate();
  const size_t r = size_t(1) << regionLog2_, e = r + 2;
  cls_.resize(e * e * e);
  tmpX_.resize(r * e * e);
  tmpY_.resize(r * r * e);
  nonEmpty_.resize(r * r * r);
  counts_.resize(size_t(regionLog2_) + 1);
  for (int k = 1; k <= regionLog2_; ++k) {
    size_t n = r >> k;
    counts_[size_t(k)].resize(n * n * n);
  }
}

bool RegionSelector::nonEmptyAt(uint32_t x, uint32_t y, uint32_t z) const {
  const size_t r = size_t(1) << regionLog2_;
  return nonEmpty_[(z * r + y) * r + x] != 0;
}

template <class T>
void RegionSelector::select(const SlabView<T>& view, const glm::u32vec3& origin,
                            const RangeClassifier<T>& classify,
                            std::vector<format::BlockRecord>& out, SelectionStats& stats) {
  const uint32_t r = 1u << regionLog2_, e = r + 2;
  OCTVOL_DCHECK(origin.x % r == 0 && origin.y % r == 0 && origin.z % r == 0);
  origin_ = origin;
  dims_ = view.dims;

  // Classes of the region plus a one-voxel shell, indices clamped to the volume.
  std::vector<int64_t> xs(e);
  for (uint32_t i = 0; i < e; ++i)
    xs[i] = std::clamp<int64_t>(int64_t(origin.x) + i - 1, 0, int64_t(view.dims.x) - 1);
  for (uint32_t z = 0; z < e; ++z)
    for (uint32_t y = 0; y < e; ++y) {
      const T* src = view.row(int64_t(origin.y) + y - 1, int64_t(origin.z) + z - 1);
      uint8_t* dst = &cls_[(size_t(z) * e + y) * e];
      for (uint32_t x = 0; x < e; ++x) dst[x] = classify(src[xs[x]]);
    }

  // OR-dilation over the 3x3x3 neighbourhood, one axis at a time.
  for (uint32_t z = 0; z < e; ++z)
    for (uint32_t y = 0; y < e; ++y) {
      const uint8_t* s = &cls_[(size_t(z) * e + y) * e];
      uint8_t* d = &tmpX_[(size_t(z) * e + y) * r];
      for (uint32_t x = 0; x < r; ++x) d[x] = s[x] | s[x + 1] | s[x + 2];
    }
  for (uint32_t z = 0; z < e; ++z)
    for (uint32_t y = 0; y < r; ++y) {
      const uint8_t* s0 = &tmpX_[(size_t(z) * e + y) * r];
      const uint8_t* s1 = s0 + r;
      const uint8_t* s2 = s1 + r;
      uint8_t* d = &tmpY_[(size_t(z) * r + y) * r];
      for (uint32_t x = 0; x < r; ++x) d[x] = s0[x] | s1[x] | s2[x];
    }
  const size_t plane = size_t(r) * r;
  for (uint32_t z = 0; z < r; ++z) {
    const uint8_t* s0 = &tmpY_[z * plane];
    const uint8_t* s1 = s0 + plane;
    const uint8_t* s2 = s1 + plane;
    uint8_t* d = &nonEmpty_[z * plane];
    for (size_t i = 0; i < plane; ++i) {
      uint8_t m = s0[i] | s1[i] | s2[i];
      d[i] = uint8_t((m & 2) != 0 || (m & 5) == 5);
    }
  }
  // Voxels of the region outside the volume are never non-empty.
  const glm::u32vec3 inside = glm::min(glm::u32vec3(r), view.dims - origin);
  if (inside != glm::u32vec3(r))
    for (uint32_t z = 0; z < r; ++z)
      for (uint32_t y = 0; y < r; ++y)
        for (uint32_t x = 0; x < r; ++x)
          if (x >= inside.x || y >= inside.y || z >= inside.z) nonEmpty_[(z * r + y) * r + x] = 0;

  // Non-empty counts per octant, level by level.
  const uint32_t r1 = r >> 1;
  std::vector<uint32_t>& c1 = counts_[1];
  std::fill(c1.begin(), c1.end(), 0u);
  uint64_t total = 0;
  for (uint32_t z = 0; z < r; ++z)
    for (uint32_t y = 0; y < r; ++y) {
      const uint8_t* s = &nonEmpty_[(size_t(z) * r + y) * r];
      uint32_t* d = &c1[((z >> 1) * r1 + (y >> 1)) * r1];
      for (uint32_t x = 0; x < r; ++x) d[x >> 1] += s[x];
    }
  for (uint32_t v : c1) total += v;
  if (total == 0) return;
  stats.nonEmptyVoxels += total;
  for (int k = 2; k <= regionLog2_; ++k) {
    const uint32_t nf = r >> (k - 1), nc = r >> k;
    const std::vector<uint32_t>& f = counts_[size_t(k) - 1];
    std::vector<uint32_t>& c = counts_[size_t(k)];
    for (uint32_t z = 0; z < nc; ++z)
      for (uint32_t y = 0; y < nc; ++y)
        for (uint32_t x = 0; x < nc; ++x) {
          uint32_t sum = 0;
          for (int ch = 0; ch < 8; ++ch)
            sum +=
                f[((2 * z + (ch >> 2 & 1)) * nf + 2 * y + (ch >> 1 & 1)) * nf + 2 * x + (ch & 1)];
          c[(z * nc + y) * nc + x] = sum;
        }
  }
  descend(regionLog2_, glm::u32vec3(0), out, stats);
}

void RegionSelector::descend(int k, const glm::u32vec3& cell, std::vector<format::BlockRecord>& out,
                             SelectionStats& stats) {
  const uint32_t size = 1u << k;
  const glm::u32vec3 origin = origin_ + cell * size;
  const uint64_t inVolume = voxelsInVolume(origin, size, dims_);
  if (inVolume == 0) return;
  uint64_t nonEmpty;
  if (k == 0) {
    nonEmpty = nonEmptyAt(cell.x, cell.y, cell.z);
  } else {
    const uint32_t n = 1u << (regionLog2_ - k);
    nonEmpty = counts_[size_t(k)][(cell.z * n + cell.y) * n + cell.x];
  }
  if (nonEmpty == 0) return;
  const double emptyFraction = double(inVolume - nonEmpty) / double(inVolume);
  const bool take = k <= minLog2_ || emptyFraction < double(ratios_.r[size_t(k)]);
  if (take) {
    format::BlockRecord b{};
    b.x = origin.x;
    b.y = origin.y;
    b.z = origin.z;
    b.log2Size = uint8_t(k);
    out.push_back(b);
    stats.blocksPerLog2[size_t(k)] += 1;
    stats.coveredVoxels += inVolume;
    return;
  }
  for (int c = 0; c < 8; ++c)
    descend(k - 1, cell * 2u + glm::u32vec3(c & 1, c >> 1 & 1, c >> 2 & 1), out, stats);
}

template void RegionSelector::select<uint8_t>(const SlabView<uint8_t>&, const glm::u32vec3&,
                                              const RangeClassifier<uint8_t>&,
                                              std::vector<format::BlockRecord>&, SelectionStats&);
template void RegionSelector::select<uint16_t>(const SlabView<uint16_t>&, const glm::u32vec3&,
                                               const RangeClassifier<uint16_t>&,
                                               std::vector<format::BlockRecord>&, SelectionStats&);
template void RegionSelector::select<int16_t>(const SlabView<int16_t>&, const glm::u32vec3&,
                                              const RangeClassifier<int16_t>&,
                                              std::vector<format::BlockRecord>&, SelectionStats&);
template void RegionSelector::select<float>(const SlabView<float>&, const glm::u32vec3&,
                                            const RangeClassifier<float>&,
                                            std::vector<format::BlockRecord>&, SelectionStats&);

}  // namespace octvol
