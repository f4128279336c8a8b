#include "common/progress_bar.h"

#include <unistd.h>

#include <algorithm>
#include <cstdio>
#include <string_view>

namespace octvol::tools {

namespace {
constexpr std::chrono::milliseconds kRedraw(100);  // at most 10 times a second
}

ProgressBar::ProgressBar(std::string label, bool enabled, std::chrono::milliseconds showAfter)
    : label_(std::move(label)),
      active_(enabled && ::isatty(STDERR_FILENO)),
      showAfter_(showAfter),
      start_(std::chrono::steady_clock::now()),
      last_(start_ - std::chrono::seconds(1)) {
  if (active_ && showAfter_.count() > 0) ticker_ = std::thread([this] { tick(); });
}

ProgressBar::~ProgressBar() { finish(); }

void ProgressBar::update(double fraction, std::string note) {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!active_) return;
  fraction_ = std::clamp(fraction, 0.0, 1.0);
  note_ = std::move(note);
  hidden_ = false;
  const auto now = std::chrono::steady_clock::now();
  if (now - start_ < showAfter_) return;
  if (fraction_ < 1.0 && now - last_ < kRedraw) return;
  draw(now);
}

void ProgressBar::follow(std::function<Status()> poll) {
  std::lock_guard<std::mutex> lock(mutex_);
  poll_ = std::move(poll);
}

void ProgressBar::draw(std::chrono::steady_clock::time_point now) {
  last_ = now;
  const double elapsed = std::chrono::duration<double>(now - start_).count();
  constexpr int kWidth = 30;
  const int filled = int(fraction_ * kWidth + 0.5);
  char bar[kWidth + 1];
  for (int i = 0; i < kWidth; ++i) bar[i] = i < filled ? '#' : '.';
  bar[kWidth] = '\0';
  char eta[48] = "";
  if (fraction_ > 0.02 && fraction_ < 1.0)
    std::snprintf(eta, sizeof(eta), ", %.0f s left", elapsed * (1.0 - fraction_) / fraction_);
  char line[512];
  std::snprintf(line, sizeof(line), "%s [%s] %3.0f%% %.1f s%s%s%s%s   ", label_.c_str(), bar,
                100.0 * fraction_, elapsed, eta, note_.empty() ? "" : " (", note_.c_str(),
                note_.empty() ? "" : ")");
  // Spaces over whatever a longer line drawn before left on the right.
  const size_t width = std::string_view(line).size();
  std::fprintf(stderr, "\r%s%*s", line, int(width_ > width ? width_ - width : 0), "");
  std::fflush(stderr);
  width_ = std::max(width_, width);
  drawn_ = true;
}

void ProgressBar::clear() {
  std::lock_guard<std::mutex> lock(mutex_);
  if (!active_) return;
  if (drawn_) {
    std::fprintf(stderr, "\r%*s\r", int(width_), "");
    std::fflush(stderr);
  }
  drawn_ = false;
  hidden_ = true;
}

void ProgressBar::tick() {
  std::unique_lock<std::mutex> lock(mutex_);
  while (!stopping_) {
    stop_.wait_for(lock, kRedraw);
    const auto now = std::chrono::steady_clock::now();
    if (stopping_ || !active_ || hidden_ || now - start_ < showAfter_ || now - last_ < kRedraw)
      continue;
    if (poll_) {
      Status s = poll_();
      fraction_ = std::clamp(s.fraction, 0.0, 1.0);
      note_ = std::move(s.note);
    }
    draw(now);
  }
}

void ProgressBar::finish() {
  {
    std::lock_guard<std::mutex> lock(mutex_);
    stopping_ = true;
  }
  stop_.notify_all();
  if (ticker_.joinable()) ticker_.join();
  std::lock_guard<std::mutex> lock(mutex_);
  if (active_ && drawn_) std::fputc('\n', stderr);
  drawn_ = false;
  active_ = false;
}

}  // namespace octvol::tools
