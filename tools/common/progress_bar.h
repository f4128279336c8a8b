// A progress bar on stderr for long work, drawn only when stderr is a terminal.
#pragma once

#include <chrono>
#include <condition_variable>
#include <functional>
#include <mutex>
#include <string>
#include <thread>

namespace octvol::tools {

class ProgressBar {
 public:
  // Draws nothing when !enabled or stderr is not a terminal. With a `showAfter`, it
  // draws nothing until that long after construction, and from then on redraws by
  // itself (a thread ticks the elapsed time): for work whose updates are far apart,
  // such as one per rendered frame, where a short run should print nothing.
  ProgressBar(std::string label, bool enabled,
              std::chrono::milliseconds showAfter = std::chrono::milliseconds(0));
  ~ProgressBar();
  ProgressBar(const ProgressBar&) = delete;
  ProgressBar& operator=(const ProgressBar&) = delete;

  // `fraction` in [0, 1]; `note` is shown after the bar. Redraws at most 10 times a
  // second.
  void update(double fraction, std::string note = {});
  // What the bar shows, as update() takes it.
  struct Status {
    double fraction = 0;
    std::string note;
  };
  // With a showAfter: before each redraw of its own, the ticker asks `poll` what to
  // show, for work that counts its progress where no update() hears it (the tiles of
  // a frame, counted by the render threads). `poll` runs on the ticker's thread with
  // the bar's lock held: it must not call the bar.
  void follow(std::function<Status()> poll);
  // Erases the bar, so that a line can be printed; the next update draws it again.
  void clear();
  void finish();  // ends the line

 private:
  void draw(std::chrono::steady_clock::time_point now);  // with mutex_ held
  void tick();

  std::string label_;
  bool active_;
  std::chrono::milliseconds showAfter_;
  std::chrono::steady_clock::time_point start_, last_;
  double fraction_ = 0;
  std::string note_;
  bool drawn_ = false;
  bool hidden_ = false;  // clear() until the next update()
  size_t width_ = 0;     // of the line last drawn
  std::mutex mutex_;
  std::condition_variable stop_;
  bool stopping_ = false;
  std::function<Status()> poll_;  // follow()
  std::thread ticker_;            // with a showAfter only
};

}  // namespace octvol::tools
