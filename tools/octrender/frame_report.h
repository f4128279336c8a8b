// octrender render's per-frame report: the --stats lines and the --stats-json
// records, one function per renderer's statistics, so the frame loop stays short.
#pragma once

#include <nlohmann/json.hpp>
#include <string>

#include "lib/image/metrics.h"
#include "lib/rc/renderer.h"
#include "lib/tm/tm_renderer.h"

namespace octvol::tools {

// The JSON record of one frame (times in ms, counts as integers).
nlohmann::json frameJson(const FrameStats& stats);
nlohmann::json frameJson(const TmFrameStats& stats);

// The --stats line of frame `frame` on stdout.
void printFrame(int frame, const FrameStats& stats);
void printFrame(int frame, const TmFrameStats& stats);

// Adds <prefix>_rmse, _psnr_db (999 for identical images), _ssim and _max_abs to
// `record`, and, when `print`, a line "frame N against <what>: ..." on stdout.
void reportDifference(nlohmann::json& record, const std::string& prefix, int frame,
                      const std::string& what, const ImageDifference& d, bool print);

}  // namespace octvol::tools
