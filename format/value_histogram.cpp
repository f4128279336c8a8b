#include "format/value_histogram.h"

#include <algorithm>
#include <cmath>
#include <limits>

namespace octvol::format {

namespace {

// Bin numbers stay below this in magnitude: far inside int64, exact in a double.
constexpr double kMaxBinNumber = 0x1p62;

}  // namespace

std::optional<int64_t> binOf(double v, int log2Width) {
  const double q = std::floor(std::ldexp(v, -log2Width));
  if (!(std::abs(q) < kMaxBinNumber)) return std::nullopt;
  return int64_t(q);
}

BinLayout binLayoutFor(double lo, double hi, bool integral) {
  const double maxAbs = std::max(std::abs(lo), std::abs(hi));
  int k = integral ? 0 : -149;
  if (maxAbs > 0) k = std::max(k, std::ilogb(maxAbs) - 40);
  // No width below (hi - lo) / kHistogramBins fits: start there and widen.
  if (hi > lo) k = std::max(k, std::ilogb((hi - lo) / double(kHistogramBins)));
  for (;; ++k) {
    const int64_t first = *binOf(lo, k), last = *binOf(hi, k);
    if (uint64_t(last - first) < kHistogramBins) return {k, first, size_t(last - first + 1)};
  }
}

double Histogram::binWidth() const { return std::ldexp(1.0, log2Width); }

double Histogram::lowerEdge(size_t i) const {
  return std::ldexp(double(firstBin + int64_t(i)), log2Width);
}

uint64_t Histogram::valueVoxels() const {
  uint64_t n = 0;
  for (uint64_t c : counts) n += c;
  return n;
}

std::optional<double> Histogram::percentile(double fraction) const {
  const uint64_t n = valueVoxels();
  if (n == 0 || std::isnan(fraction)) return std::nullopt;
  const double rank = std::clamp(fraction, 0.0, 1.0) * double(n);
  uint64_t before = 0;
  for (size_t i = 0; i < counts.size(); ++i) {
    const uint64_t c = counts[i];
    if (c == 0) continue;
    if (double(before + c) >= rank) {
      const double t = std::clamp((rank - double(before)) / double(c), 0.0, 1.0);
      const double a = std::max(lowerEdge(i), valueMin);
      const double b =
          std::min(integral ? lowerEdge(i) + binWidth() - 1 : lowerEdge(i + 1), valueMax);
      return a + t * (b - a);
    }
    before += c;
  }
  return valueMax;  // the rank rounded past the total
}

Histogram ValueHistogram::view() const {
  return Histogram{log2Width, firstBin,  counts,       integral,    valueMin,
                   valueMax,  nanVoxels, posInfVoxels, negInfVoxels};
}

std::string histogramProblem(const Histogram& h, uint64_t voxels, uint64_t nanVoxels) {
  const uint64_t nonFinite[] = {h.nanVoxels, h.posInfVoxels, h.negInfVoxels};
  uint64_t left = voxels;  // voxels not yet accounted for
  for (uint64_t n : nonFinite) {
    if (n > left) return "it counts more NaN and Inf voxels than the volume has";
    left -= n;
  }
  if (voxels - left != nanVoxels)
    return "its NaN and Inf counts (" + std::to_string(voxels - left) +
           ") differ from the header's (" + std::to_string(nanVoxels) + ")";
  if (h.integral && voxels != left) return "it counts NaN or Inf voxels in an integer volume";
  if (h.counts.empty()) {
    if (!std::isnan(h.valueMin) || left != 0)
      return "it has no bins, yet the volume holds values that are not NaN";
    return {};
  }
  if (!std::isfinite(h.valueMin) || !std::isfinite(h.valueMax) || h.valueMin > h.valueMax)
    return "it has bins, yet the header's value range is not a finite range";
  if (h.log2Width < (h.integral ? 0 : -149) || h.log2Width > 128)
    return "its bin width 2^" + std::to_string(h.log2Width) + " is impossible for the voxel type";
  const auto first = binOf(h.valueMin, h.log2Width), last = binOf(h.valueMax, h.log2Width);
  if (!first || !last || *first != h.firstBin || uint64_t(*last - *first) != h.counts.size() - 1)
    return "its " + std::to_string(h.counts.size()) + " bins do not span the value range " +
           std::to_string(h.valueMin) + " .. " + std::to_string(h.valueMax);
  if (h.counts.front() == 0 || h.counts.back() == 0)
    return "the bins of the smallest or the largest value are empty";
  for (uint64_t c : h.counts) {
    if (c > left) return "its bins count more voxels than the volume has";
    left -= c;
  }
  if (left != 0)
    return "its bins and NaN counts leave " + std::to_string(left) + " of the " +
           std::to_string(voxels) + " voxels uncounted";
  return {};
}

}  // namespace octvol::format
