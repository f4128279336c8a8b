// Where a render run talks to the person who started it, besides the files it
// writes: lines of statistics on a stream, remarks, and progress for a display. The
// caller owns all three; they must outlive the run. Every call comes from the
// thread that called renderFrames().
#pragma once

#include <cstdio>
#include <functional>
#include <string>

#include "lib/util/work_counter.h"

namespace octvol {

// A progress display (a terminal's bar, say); the calls do nothing by default.
class RenderProgress {
 public:
  virtual ~RenderProgress() = default;
  // `done` of `total` frames are written; (0, total) first, while the first frame's
  // data is opened and loaded.
  virtual void framesDone(int /*done*/, int /*total*/) {}
  // A line is about to be printed: a display on the same terminal steps aside until
  // the next framesDone().
  virtual void stepAside() {}
  // Frame `frame` (0-based) of `total` is about to render; frameWork has been reset
  // (nothing of nothing done). Frames are written after they render, so this runs
  // ahead of framesDone().
  virtual void frameStarted(int /*frame*/, int /*total*/) {}

  // Where the frame being rendered counts its work (the raycaster's tiles, the
  // texture mapper's blocks) while it renders: a display polls it from a thread of
  // its own (lib/util/work_counter.h). The run's reference frames are not counted.
  WorkCounter frameWork;
};

struct RenderConsole {
  std::FILE* out = nullptr;                      // the statistics lines; null: none printed
  std::function<void(const std::string&)> note;  // remarks (which selection, and why)
  RenderProgress* progress = nullptr;            // null: none shown

  // printf to `out` once the progress display has stepped aside.
  void print(const char* format, ...) const __attribute__((format(printf, 2, 3)));
  // Passes `text` to `note`, likewise.
  void tell(const std::string& text) const;
};

}  // namespace octvol
