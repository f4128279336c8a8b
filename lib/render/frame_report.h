// A render run's report: one record per frame (its --stats line printed as it
// comes), the comparisons against images, the writer thread's times, and the summary
// at the end (the setup and frames lines and the stats JSON). Every read of the renderers'
// statistics (SetupStats, FrameStats, TmFrameStats) is in frame_report.cpp, so that a change to
// those structs is a change to one file.
#pragma once

#include <cstdint>
#include <nlohmann/json.hpp>
#include <optional>
#include <string>
#include <vector>

#include "lib/image/metrics.h"
#include "lib/rc/renderer.h"
#include "lib/render/render_console.h"
#include "lib/tm/tm_renderer.h"

namespace octvol {

// The summary's figures that do not come from the renderer's statistics.
struct RunFigures {
  std::string file;
  std::string method;                    // renderMethodName()
  double openSeconds = 0;                // opening the .octv file
  int supersample = 1;                   // the factor
  uint64_t octreeBytes = 0;              // the node table
  uint64_t voxels = 0;                   // of the volume
  uint64_t imageBytes = 0;               // the float image rendered into (the supersampled one)
  std::optional<uint64_t> textureBytes;  // texture mapping: classified texture data held
  // The frame loop, wall: from the first frame's render to the last frame's file.
  double framesSeconds = 0;
  double writeSeconds = 0;      // the writer thread's wall time, every frame's file
  double writeCpuSeconds = 0;   // its CPU time
  double writeWaitSeconds = 0;  // the render loop's, waiting on the writer (last frames too)
  // Level of detail: the level drawn, of how many, how it was chosen ("auto" or the
  // level asked for), its voxel in pixels, and for a progressive first frame each
  // image written: its level and when it was complete (seconds since the run began).
  int level = 0, levels = 1;
  int ruleLevel = 0;  // the level --lod gave, before a progressive run's budget
  std::string lod = "auto";
  double voxelPixels = 0;
  struct Refinement {
    int level = 0;
    double seconds = 0;
  };
  std::vector<Refinement> refinements;
};

// The remark on the selection a renderer took, when there is one to make: always
// with `stats`, else when the selection was derived (none stored fits) or, forced by
// --selection, leaves part of the transfer function's support out.
std::optional<std::string> selectionRemark(const SetupStats& setup, bool stats);

class FrameReport {
 public:
  // With `printFrames`, each frame's --stats line goes to `console` (which must
  // outlive the report).
  FrameReport(const RenderConsole& console, bool printFrames);

  // Starts the record of frame `frame`.
  void addFrame(int frame, const FrameStats& stats);
  void addFrame(int frame, const TmFrameStats& stats);
  // Adds <prefix>_rmse, _psnr_db (999 for identical images), _ssim and _max_abs to
  // the last frame's record, and, when `print`, prints "frame N against <what>: ...".
  void addDifference(const std::string& prefix, const std::string& what, const ImageDifference& d,
                     bool print);
  // Adds write_ms and write_cpu_ms (the writer thread's wall and CPU time on frame
  // `frame`'s file) and write_wait_ms (the render loop's wait before handing the frame
  // over) to its record.
  void addWriteTimes(int frame, double writeSeconds, double writeCpuSeconds, double waitSeconds);

  // The "setup: ..." line: opening, selection and extraction, peak memory.
  void printSetup(const RunFigures& run, const SetupStats& setup) const;
  // The "frames: ..." line: the frame loop's wall time against rendering and writing.
  void printWriting(const RunFigures& run, int frames) const;
  // The stats JSON: the run's figures, the setup's, and every frame's record.
  nlohmann::json json(const RunFigures& run, const SetupStats& setup) const;

 private:
  const RenderConsole& console_;
  bool printFrames_;
  int frame_ = -1;  // the last frame added
  nlohmann::json frames_ = nlohmann::json::array();
  uint64_t templateBytes_ = 0;  // the last frame's
  double renderSeconds_ = 0;    // every frame's wall time, summed
};

}  // namespace octvol
