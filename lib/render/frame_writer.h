// A turntable's image files, encoded and written on a thread of their own, so that
// frame n is written while frame n+1 renders.
//
// The queue is bounded: at most `depth` frames are handed over and not yet written
// (the one being written included), so the writer holds at most `depth` images and
// the caller one more; write() blocks while the queue is full. Images are handed
// over by swapping buffers, not copied: write() gives the caller back a buffer that
// an earlier frame was written from (or an empty image at first), for the next
// frame to be rendered into.
//
// Each file goes through writeImage() as the synchronous loop wrote it, so its
// temporary-and-rename scheme holds: a failed frame leaves neither its temporary nor
// a new target. After a failure nothing more is written; the error (the same
// exception, same type) is thrown to the caller by the next write() or finish().
//
// Ownership and lifetimes: the writer owns its thread, which it starts on
// construction and joins in the destructor. The destructor first writes what was
// handed over (as a synchronous loop would have, before the exception that unwinds
// it) and swallows a failure, since the caller is already leaving on an error of its
// own; call finish() to see every write's outcome. Not thread-safe: one caller.
#pragma once

#include <condition_variable>
#include <deque>
#include <exception>
#include <functional>
#include <mutex>
#include <string>
#include <thread>
#include <vector>

#include "lib/image/image.h"

namespace octvol {

class FrameWriter {
 public:
  // Writes one image; writeImage() with the options by default, another in tests.
  using WriteFn = std::function<void(const Image&, const std::string&)>;

  // Time spent on one frame, in the order the frames were handed over.
  struct FrameTimes {
    double writeSeconds = 0;     // the writer thread's wall: conversion, encoding, file, rename
    double writeCpuSeconds = 0;  // the writer thread's CPU time on it
    double waitSeconds = 0;      // the caller's: write() waiting for room in the queue
  };

  // `depth` >= 1: the most frames handed over and not yet written.
  explicit FrameWriter(int depth = 1, WriteOptions options = {});
  FrameWriter(int depth, WriteFn write);
  ~FrameWriter();
  FrameWriter(const FrameWriter&) = delete;
  FrameWriter& operator=(const FrameWriter&) = delete;

  // Hands `image` over to be written to `path` and leaves in `image` a buffer to
  // render the next frame into (its pixels unspecified; empty until the writer has
  // one to give back). Blocks while `depth` frames are pending; throws the error of
  // an earlier frame's write instead of handing over.
  void write(Image& image, const std::string& path);
  // Waits until every frame handed over is written; throws the first write error.
  void finish();

  // Frames whose files are complete (any thread may ask, for progress).
  int framesWritten() const;
  // One entry per frame handed over; complete after finish().
  std::vector<FrameTimes> times() const;
  // The caller's time in finish() waiting for the last frames to be written.
  double drainSeconds() const { return drainSeconds_; }

 private:
  struct Job {
    Image image;
    std::string path;
    size_t index;  // into times_
  };

  void run();
  void rethrowIfFailed();  // with mutex_ held

  const size_t depth_;
  const WriteFn writeFn_;
  mutable std::mutex mutex_;
  std::condition_variable changed_;  // a job queued or done, an error, or stop
  std::deque<Job> queue_;            // handed over, not yet taken by the thread
  bool busy_ = false;                // the thread is writing a job
  bool stop_ = false;
  std::exception_ptr error_;
  std::vector<Image> spare_;  // buffers already written from, for the caller
  std::vector<FrameTimes> times_;
  int written_ = 0;
  double drainSeconds_ = 0;
  std::thread thread_;  // last: started once everything above exists
};

}  // namespace octvol
