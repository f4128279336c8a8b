// The values a user speaks of: the file's real units (stored * scl_slope + scl_inter,
// Hounsfield units for CT), in which transfer functions, presets and --window are
// given, and the transfer function a run classifies stored values with.
#pragma once

#include <utility>

#include "format/reader.h"
#include "format/value_scaling.h"
#include "lib/render/render_options.h"
#include "lib/shade/color_table.h"
#include "lib/shade/transfer_function.h"

namespace octvol {

// The real values a preset spans, low to high: --window's centre -+ width / 2, else
// the file's real values from its minimum to the kPresetTop percentile of its
// histogram (format 1.4; the maximum for earlier files).
inline constexpr double kPresetTop = 0.999;
std::pair<double, double> presetRange(const RenderOptions& options, const format::OctvFile& file);

// The run's transfer function over stored values: --tf's file, or the preset (or
// defaultPreset() of the run's mode) over presetRange(), both read in real units and
// moved onto the stored values. Throws
// UsageError (a preset over an empty range, an unreadable --tf).
TransferFunction runTransferFunction(const RenderOptions& options, const format::OctvFile& file);

// A label map's colour table: --lut's file, else a palette generated for ids up to
// the file's largest value. Throws UsageError for a file whose voxels are not whole
// ids (float32) or go past LabelClassifier::kMaxLabel, and what ColorTable::load
// throws.
ColorTable labelColours(const RenderOptions& options, const format::OctvFile& file);

}  // namespace octvol
