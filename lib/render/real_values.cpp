#include "lib/render/real_values.h"

#include <algorithm>
#include <cmath>

namespace octvol {

ValueScaling valueScaling(const format::FileHeader& h) {
  if (!(std::isfinite(h.sclSlope) && h.sclSlope != 0 && std::isfinite(h.sclInter))) return {};
  return {h.sclSlope, h.sclInter};
}

std::pair<double, double> presetRange(const RenderOptions& o, const format::OctvFile& file) {
  if (o.window) return {o.window->x - 0.5 * o.window->y, o.window->x + 0.5 * o.window->y};
  const ValueScaling s = valueScaling(file.header());
  const double a = s.real(file.header().valueMin), b = s.real(file.header().valueMax);
  return {std::min(a, b), std::max(a, b)};
}

TransferFunction runTransferFunction(const RenderOptions& o, const format::OctvFile& file) {
  const ValueScaling s = valueScaling(file.header());
  if (!o.transferFunctionFile.empty())
    return TransferFunction::load(o.transferFunctionFile).overStoredValues(s.slope, s.inter);
  const auto [lo, hi] = presetRange(o, file);
  return TransferFunction::preset(o.preset, lo, hi).overStoredValues(s.slope, s.inter);
}

}  // namespace octvol
