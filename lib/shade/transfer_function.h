// Transfer functions: voxel value -> colour and opacity.
//
// A transfer function is a list of control points (value, r, g, b, alpha) with
// values strictly ascending, interpolated piecewise linearly or piecewise
// quadratically. "Quadratic" is our reading of the paper's "piecewise quadratic"
// transfer function: between neighbouring points the blend weight is the C1
// quadratic ease t' = 2t^2 (t < 1/2), 1 - 2(1-t)^2 (t >= 1/2), so the function is
// C1 with zero slope at every control point and never overshoots its neighbours.
// The text format and the presets are described in lib/shade/TRANSFER_FUNCTIONS.md.
//
// Opacity is per unit length (one voxel); renderers correct it for their step.
// Outside the first and last control point the function is zero (transparent
// black), so its support is the closed span of the segments with alpha > 0 at
// either end, which is what picks a block selection.
//
// A TransferFunction is a small value type: copy it freely; it owns its points.
#pragma once

#include <array>
#include <string>
#include <vector>

namespace octvol {

struct TfPoint {
  double value = 0;
  float r = 0, g = 0, b = 0, a = 0;
};

enum class TfInterpolation { kLinear, kQuadratic };

class TransferFunction {
 public:
  TransferFunction() = default;
  // Throws UsageError unless there are at least 2 points, values are finite, within
  // +-1e38 and strictly ascending (also once rounded to float), and colours and
  // alphas lie in [0, 1].
  TransferFunction(std::vector<TfPoint> points, TfInterpolation interpolation);

  // Parses the documented text format; throws UsageError naming the file and line.
  static TransferFunction parse(const std::string& text, const std::string& fileName);
  // IoError if unreadable or a folder. A leading UTF-8 byte-order mark is skipped.
  static TransferFunction load(const std::string& path);
  // Built-in presets: "surface", "bone", "translucent", "ramp" (for the VolPack
  // comparison), "mip" (an opaque grey ramp, maximum intensity projection's default),
  // scaled to the value range [lo, hi] of the data.
  static TransferFunction preset(const std::string& name, double lo, double hi);
  static std::vector<std::string> presetNames();

  // rgba at `value`: colour not premultiplied, alpha per unit length in [0, 1].
  std::array<float, 4> at(double value) const;
  // The smallest interval outside which alpha is 0: [lo, hi]. Empty (lo > hi) if alpha is 0
  // everywhere.
  double supportLo() const { return supportLo_; }
  double supportHi() const { return supportHi_; }

  // A lookup table of n entries over [lo, hi] (inclusive ends), rgba per entry, for
  // fast classification: entry i is at(lo + i * (hi - lo) / (n - 1)), so at(v) for v
  // in the range equals the table's linear interpolation up to the table
  // resolution. n = 1 gives at(lo); n < 1 or hi < lo throws UsageError.
  std::vector<std::array<float, 4>> table(double lo, double hi, int n) const;

  // This function written over stored values s, where it is over real values
  // slope * s + inter (NIfTI's scl_slope and scl_inter; DICOM's rescale): each
  // control point moves to (value - inter) / slope, in reverse order for a negative
  // slope (both interpolations are symmetric, so the function is the same). Throws
  // UsageError for a slope that is 0 or not finite, or points that no longer ascend
  // once rounded to float.
  TransferFunction overStoredValues(double slope, double inter) const;

  const std::vector<TfPoint>& points() const { return points_; }
  TfInterpolation interpolation() const { return interp_; }

 private:
  std::vector<TfPoint> points_;
  TfInterpolation interp_ = TfInterpolation::kLinear;
  double supportLo_ = 1, supportHi_ = 0;
};

}  // namespace octvol
