// A file's real units: real = stored * slope + inter (NIfTI's scl_slope and
// scl_inter, DICOM's rescale slope and intercept; Hounsfield units for CT). Ranges,
// transfer functions, presets and windows are given in real units; voxels, block
// selections and classification tables stay in stored units.
#pragma once

#include <cmath>
#include <utility>

#include "format/layout.h"

namespace octvol::format {

struct ValueScaling {
  double slope = 1, inter = 0;
  double real(double stored) const { return stored * slope + inter; }
  double stored(double real) const { return (real - inter) / slope; }
  // A range's ends moved one way or the other, low to high (a negative slope swaps them).
  std::pair<double, double> realRange(double lo, double hi) const {
    return ordered(real(lo), real(hi));
  }
  std::pair<double, double> storedRange(double lo, double hi) const {
    return ordered(stored(lo), stored(hi));
  }

 private:
  static std::pair<double, double> ordered(double a, double b) {
    return {std::fmin(a, b), std::fmax(a, b)};
  }
};

// The scaling slope, inter; the identity where it has no inverse (a slope of 0 or one
// that is not finite: NIfTI's "no scaling").
inline ValueScaling valueScaling(double slope, double inter) {
  if (!(std::isfinite(slope) && slope != 0 && std::isfinite(inter))) return {};
  return {slope, inter};
}
inline ValueScaling valueScaling(const FileHeader& h) {
  return valueScaling(h.sclSlope, h.sclInter);
}

}  // namespace octvol::format
