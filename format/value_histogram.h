// The histogram of level 0's voxel values (format 1.4), the rule its bins follow, and
// the percentiles read from it.
//
// Design: bins are 2^k wide and aligned at multiples of 2^k (bin b holds the values v
// with floor(v / 2^k) = b), with k the smallest exponent (at least 0 for integer types)
// for which [valueMin, valueMax] spans at most kHistogramBins bins. The layout is then
// a function of the value range alone, and a builder that learns the range while it
// streams can count each slab at the width known so far and merge neighbouring bins
// when the range grows: every bin of width 2^k lies inside one bin of width 2^(k+1),
// so the counts come out exactly as though the range had been known from the start.
// Aligned power-of-two widths leave between half of kHistogramBins and all of them
// in use (a range [0, 1] needs 1025 bins of 2^-10), so kHistogramBins is 2048: every
// range gets at least 1024 bins' resolution, bins narrower than
// (valueMax - valueMin) / 1023. An integer volume whose values span at most 2048
// integers (every uint8 volume) gets one bin per value and exact percentiles.
#pragma once

#include <cstddef>
#include <cstdint>
#include <optional>
#include <span>
#include <string>
#include <vector>

#include "format/layout.h"

namespace octvol::format {

// The most bins the writer's rule gives (a reader accepts any count the file holds):
// 16 KiB of counts.
inline constexpr size_t kHistogramBins = 2048;

// Where the bins of a histogram of values in [lo, hi] lie.
struct BinLayout {
  int log2Width = 0;  // bins are 2^log2Width wide
  int64_t first = 0;  // bin 0 is floor(lo / 2^log2Width)
  size_t count = 0;   // bins up to and including hi's
};

// The rule above for finite lo <= hi. The exponent is also at least ilogb(max |v|) - 40,
// so that bin numbers stay far inside int64 when lo == hi (it never binds for the
// integer types), and at least -149 for float32.
BinLayout binLayoutFor(double lo, double hi, bool integral);

// floor(v / 2^log2Width); nullopt when that is 2^62 or more in magnitude (never for a
// value in the range a layout was made for).
std::optional<int64_t> binOf(double v, int log2Width);

// A histogram as a file holds it (OctvFile::histogram(), a view into the mapping) or
// as a writer is given it (ValueHistogram::view()).
struct Histogram {
  int log2Width = 0;
  int64_t firstBin = 0;
  std::span<const uint64_t> counts;  // the voxels in bins firstBin, firstBin + 1, ...
  bool integral = false;             // integer voxels: bin b holds the integers of its width
  double valueMin = 0.0;             // level 0's (FileHeader::valueMin, valueMax)
  double valueMax = 0.0;
  // float32 voxels left out of the bins (header's nanVoxels = their sum).
  uint64_t nanVoxels = 0, posInfVoxels = 0, negInfVoxels = 0;

  double binWidth() const;
  double lowerEdge(size_t i) const;  // of bin i: (firstBin + i) 2^log2Width
  uint64_t valueVoxels() const;      // the sum of the counts: the voxels that are not NaN/Inf

  // The value below which `fraction` (clamped to 0..1) of the counted voxels lie: with
  // N counted voxels and r = fraction * N, it lies in the first bin where the running
  // count reaches r, interpolated linearly by how far into the bin's count r falls,
  // over the values the bin can hold (for integers its first to its last integer; for
  // float32 its edges), clipped to [valueMin, valueMax]. So it lies in the same bin as
  // the exact value (the smallest voxel value v with at least r voxels <= v, NumPy's
  // method="inverted_cdf"), within one bin width of it, and equals it for integer bins
  // one value wide. fraction 0 gives valueMin, 1 gives valueMax. nullopt when no voxel
  // is counted or fraction is NaN.
  std::optional<double> percentile(double fraction) const;
};

// What octbuild counts (lib/build/histogram_builder.h) and the writer stores.
struct ValueHistogram {
  int log2Width = 0;
  int64_t firstBin = 0;
  std::vector<uint64_t> counts;
  bool integral = false;
  double valueMin = 0.0, valueMax = 0.0;
  uint64_t nanVoxels = 0, posInfVoxels = 0, negInfVoxels = 0;

  Histogram view() const;
};

// Why `h` cannot be the histogram of a level 0 with `voxels` voxels, `nanVoxels` of
// them NaN or Inf, whose non-NaN values span [h.valueMin, h.valueMax] (NaN when there
// are none); empty when it can. Checks the bins against the range (the first and last
// hold valueMin and valueMax and are not empty), the width (integer types: whole
// integers), and that the counts add up.
std::string histogramProblem(const Histogram& h, uint64_t voxels, uint64_t nanVoxels);

}  // namespace octvol::format
