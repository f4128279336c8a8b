// A file's real units: real = stored * slope + inter (NIfTI's scl_slope and
// scl_inter, DICOM's rescale slope and intercept; Hounsfield units for CT). Ranges,
// transfer functions, presets and windows are given in real units; voxels, block
// selections and classification tables stay in stored units.
#pragma once

#include <cmath>

#include "format/layout.h"

namespace octvol::format {

struct ValueScaling {
  double slope = 1, inter = 0;
  double real(double stored) const { return stored * slope + inter; }
  double stored(double real) const { return (real - inter) / slope; }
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
