#include "lib/render/real_values.h"

#include <algorithm>
#include <cmath>
#include <string>

#include "format/error.h"
#include "lib/shade/label_classifier.h"

namespace octvol {

std::pair<double, double> presetRange(const RenderOptions& o, const format::OctvFile& file) {
  if (o.window) return {o.window->x - 0.5 * o.window->y, o.window->x + 0.5 * o.window->y};
  const format::ValueScaling s = format::valueScaling(file.header());
  // Format 1.4's histogram: the top kPresetTop of the voxels left out, so a few
  // outliers (a metal artefact, a hot pixel) do not stretch the range.
  const std::optional<double> top = file.valuePercentile(kPresetTop);
  const double lo = file.header().valueMin, hi = top && *top > lo ? *top : file.header().valueMax;
  return s.realRange(lo, hi);
}

TransferFunction runTransferFunction(const RenderOptions& o, const format::OctvFile& file) {
  const format::ValueScaling s = format::valueScaling(file.header());
  if (!o.transferFunctionFile.empty())
    return TransferFunction::load(o.transferFunctionFile).overStoredValues(s.slope, s.inter);
  const auto [lo, hi] = presetRange(o, file);
  const std::string preset = o.preset.empty() ? defaultPreset(o.frame.mip) : o.preset;
  return TransferFunction::preset(preset, lo, hi).overStoredValues(s.slope, s.inter);
}

ColorTable labelColours(const RenderOptions& o, const format::OctvFile& file) {
  const format::FileHeader& h = file.header();
  if (file.voxelType() == format::VoxelType::kFloat32)
    throw UsageError(file.path() +
                     " holds float32 values, not label ids; rebuild it from integer labels");
  if (h.valueMax > double(LabelClassifier::kMaxLabel))
    throw UsageError(file.path() + " holds values up to " + std::to_string(int64_t(h.valueMax)) +
                     "; label maps hold ids up to " + std::to_string(LabelClassifier::kMaxLabel));
  if (!o.lut.empty()) return ColorTable::load(o.lut);
  return ColorTable::generated(std::max<int64_t>(int64_t(h.valueMax), 1));
}

}  // namespace octvol
