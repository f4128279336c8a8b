// A progress bar on stderr for long work, drawn only when stderr is a terminal.
#pragma once

#include <chrono>
#include <string>

namespace octvol::tools {

class ProgressBar {
 public:
  // Draws nothing when !enabled or stderr is not a terminal.
  ProgressBar(std::string label, bool enabled);
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  void update(double fraction);  // in [0, 1]; redraws at most 10 times a second
  void finish();                 // ends the line

 private:
  std::string label_;
  bool active_;
  bool drawn_ = false;
  std::chrono::steady_clock::time_point start_, last_;
};

}  // namespace octvol::tools
