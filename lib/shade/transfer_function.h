// Transfer functions: voxel value -> colour and opacity.
//
// A transfer function is a list of control points (value, r, g, b, alpha) with
// values ascending, interpolated piecewise linearly or piecewise quadratically
// (see the file format in the .cpp's header comment and README). Opacity is per
// unit length (one voxel); renderers correct it for their step. Outside the first
// and last control point the function is zero (transparent black), so its support
// is exactly [first value with alpha > 0 ... last], which is what picks a block
// selection.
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
  TransferFunction(std::vector<TfPoint> points, TfInterpolation interpolation);

  // Parses the documented text format; throws UsageError naming the file and line.
  static TransferFunction parse(const std::string& text, const std::string& fileName);
  static TransferFunction load(const std::string& path);  // IoError if unreadable
  // Built-in presets: "surface", "bone", "translucent", "ramp" (for the VolPack
  // comparison), scaled to the value range [lo, hi] of the data.
  static TransferFunction preset(const std::string& name, double lo, double hi);
  static std::vector<std::string> presetNames();

  // rgba at `value`: colour not premultiplied, alpha per unit length in [0, 1].
  std::array<float, 4> at(double value) const;
  // The smallest interval outside which alpha is 0: [lo, hi]. Empty (lo > hi) if alpha is 0 everywhere.
  double supportLo() const { return supportLo_; }
  double supportHi() const { return supportHi_; }

  // A lookup table of n entries over [lo, hi] (inclusive ends), rgba per entry, for
  // fast classification; at(v) for v in the range equals the table's linear interpolation
  // up to the table resolution.
  std::vector<std::array<float, 4>> table(double lo, double hi, int n) const;

  const std::vector<TfPoint>& points() const { return points_; }
  TfInterpolation interpolation() const { return interp_; }

 private:
  std::vector<TfPoint> points_;
  TfInterpolation interp_ = TfInterpolation::kLinear;
  double supportLo_ = 1, supportHi_ = 0;
};

}  // namespace octvol
