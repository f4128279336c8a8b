#include "lib/render/frame_writer.h"

#include <chrono>
#include <ctime>
#include <utility>

#include "format/error.h"

namespace octvol {

namespace {

using Clock = std::chrono::steady_clock;

double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// The calling thread's CPU time: on a machine shared with the render threads, the
// writer's wall time says how long it waited for a core as much as how long it worked.
double threadCpuSeconds() {
  timespec t{};
  ::clock_gettime(CLOCK_THREAD_CPUTIME_ID, &t);
  return double(t.tv_sec) + 1e-9 * double(t.tv_nsec);
}

}  // namespace

FrameWriter::FrameWriter(int depth, WriteOptions options)
    : FrameWriter(depth, [options](const Image& image, const std::string& path) {
        writeImage(image, path, options);
      }) {}

FrameWriter::FrameWriter(int depth, WriteFn write)
    : depth_(size_t(depth)), writeFn_(std::move(write)) {
  OCTVOL_CHECK(depth >= 1 && writeFn_);
  thread_ = std::thread([this] { run(); });
}

FrameWriter::~FrameWriter() {
  {
    std::lock_guard lock(mutex_);
    stop_ = true;
  }
  changed_.notify_all();
  thread_.join();
}

void FrameWriter::rethrowIfFailed() {
  if (error_) std::rethrow_exception(error_);
}

void FrameWriter::write(Image& image, const std::string& path) {
  const auto t = Clock::now();
  std::unique_lock lock(mutex_);
  changed_.wait(lock, [&] { return error_ || queue_.size() + (busy_ ? 1 : 0) < depth_; });
  rethrowIfFailed();
  Image next;
  if (!spare_.empty()) {
    next = std::move(spare_.back());
    spare_.pop_back();
  }
  times_.push_back({.waitSeconds = since(t)});
  queue_.push_back({std::move(image), path, times_.size() - 1});
  image = std::move(next);
  lock.unlock();
  changed_.notify_all();
}

void FrameWriter::finish() {
  const auto t = Clock::now();
  std::unique_lock lock(mutex_);
  changed_.wait(lock, [&] { return error_ || (queue_.empty() && !busy_); });
  drainSeconds_ += since(t);
  rethrowIfFailed();
}

int FrameWriter::framesWritten() const {
  std::lock_guard lock(mutex_);
  return written_;
}

std::vector<FrameWriter::FrameTimes> FrameWriter::times() const {
  std::lock_guard lock(mutex_);
  return times_;
}

void FrameWriter::run() {
  std::unique_lock lock(mutex_);
  for (;;) {
    changed_.wait(lock, [&] { return stop_ || !queue_.empty(); });
    if (queue_.empty()) return;  // stopped, and everything handed over is written
    Job job = std::move(queue_.front());
    queue_.pop_front();
    if (error_) continue;  // after a failure nothing more is written
    busy_ = true;
    lock.unlock();
    const auto t = Clock::now();
    const double cpu = threadCpuSeconds();
    std::exception_ptr error;
    try {
      writeFn_(job.image, job.path);
    } catch (...) {
      error = std::current_exception();
    }
    const double seconds = since(t), cpuSeconds = threadCpuSeconds() - cpu;
    lock.lock();
    busy_ = false;
    times_[job.index].writeSeconds = seconds;
    times_[job.index].writeCpuSeconds = cpuSeconds;
    if (error) {
      error_ = error;
      queue_.clear();
    } else {
      ++written_;
      spare_.push_back(std::move(job.image));
    }
    changed_.notify_all();
  }
}

}  // namespace octvol
