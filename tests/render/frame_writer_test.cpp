// The turntable's writer thread: each file is the one writeImage() writes, the
// buffers in play stay within the queue's depth, a failed frame (a folder in the
// way, a file system that refuses more bytes mid-file) is thrown to the caller with
// nothing after it written and no temporary left, and a caller leaving on its own
// exception neither deadlocks nor leaves the thread running.
#include "lib/render/frame_writer.h"

#include <gtest/gtest.h>

#include <atomic>
#include <chrono>
#include <filesystem>
#include <future>
#include <memory>
#include <set>
#include <stdexcept>
#include <string>
#include <thread>
#include <vector>

#include "format/error.h"
#include "tests/scenes.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

namespace fs = std::filesystem;
using namespace std::chrono_literals;

// A frame that differs from its neighbours: a diagonal ramp shifted by `frame`, with
// some transparent pixels; `image` keeps its buffer when it already has the size.
void fillFrame(Image& image, uint32_t width, uint32_t height, int frame) {
  if (image.width() != width || image.height() != height) image = Image(width, height);
  for (uint32_t y = 0; y < height; ++y)
    for (uint32_t x = 0; x < width; ++x) {
      float* p = image.pixel(x, y);
      const float a = (x + y + uint32_t(frame)) % 5 == 0 ? 0.0f : 0.8f;
      p[0] = a * float((x + uint32_t(frame)) % width) / float(width);
      p[1] = a * float(y) / float(height);
      p[2] = a * 0.5f;
      p[3] = a;
    }
}

std::string framePath(const fs::path& dir, int frame) {
  char name[32];
  std::snprintf(name, sizeof name, "f_%04d.png", frame);
  return (dir / name).string();
}

std::set<std::string> entries(const fs::path& dir) {
  std::set<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.insert(e.path().filename().string());
  return out;
}

// Threads of this process, from /proc.
size_t threadCount() {
  size_t n = 0;
  for ([[maybe_unused]] const auto& e : fs::directory_iterator("/proc/self/task")) ++n;
  return n;
}

// Runs `body` on a thread of its own and fails the test if it has not returned within
// `limit` (a deadlock), instead of hanging the suite.
template <typename Body>
void finishesWithin(std::chrono::seconds limit, Body body) {
  auto done = std::make_shared<std::promise<void>>();
  std::future<void> finished = done->get_future();
  std::thread([done, body] {
    body();
    done->set_value();
  }).detach();
  ASSERT_EQ(finished.wait_for(limit), std::future_status::ready) << "deadlocked";
}

TEST(FrameWriter, WritesEachFrameAsWriteImageDoesWithinItsDepthOfBuffers) {
  test::TempDir dir;
  fs::create_directory(dir.path() / "async");
  fs::create_directory(dir.path() / "sync");
  constexpr int kFrames = 7;
  for (int depth : {1, 2}) {
    SCOPED_TRACE(depth);
    std::set<const float*> buffers;  // every buffer the caller rendered into
    {
      FrameWriter writer(depth);
      Image image;
      for (int f = 0; f < kFrames; ++f) {
        fillFrame(image, 33, 21, f);
        buffers.insert(image.data().data());
        writer.write(image, framePath(dir.path() / "async", f));
      }
      writer.finish();
      EXPECT_EQ(writer.framesWritten(), kFrames);
      ASSERT_EQ(writer.times().size(), size_t(kFrames));
      for (const FrameWriter::FrameTimes& t : writer.times()) {
        EXPECT_GT(t.writeSeconds, 0.0);
        EXPECT_GE(t.waitSeconds, 0.0);
      }
    }
    EXPECT_LE(buffers.size(), size_t(depth) + 1) << "the caller's image and depth in the queue";
    for (int f = 0; f < kFrames; ++f) {
      SCOPED_TRACE(f);
      Image image;
      fillFrame(image, 33, 21, f);
      writeImage(image, framePath(dir.path() / "sync", f));
      EXPECT_EQ(test::readFile(framePath(dir.path() / "async", f)),
                test::readFile(framePath(dir.path() / "sync", f)));
    }
  }
}

TEST(FrameWriter, HoldsAtMostItsDepthWhileTheFileIsSlow) {
  // While frame k is written (slowly), the caller has handed over at most frames
  // k .. k + depth - 1: it waits in write() instead of queueing more.
  std::atomic<int> handedOver{0}, most{0};
  auto slow = [&](const Image&, const std::string& path) {
    std::this_thread::sleep_for(5ms);
    most = std::max(most.load(), handedOver.load() - std::stoi(path));
  };
  for (int depth : {1, 2}) {
    SCOPED_TRACE(depth);
    handedOver = 0;
    most = 0;
    FrameWriter writer(depth, slow);
    Image image;
    for (int f = 0; f < 8; ++f) {
      fillFrame(image, 8, 8, f);
      writer.write(image, std::to_string(f));
      ++handedOver;
    }
    writer.finish();
    EXPECT_LE(most.load(), depth);
    double waited = 0;
    for (const FrameWriter::FrameTimes& t : writer.times()) waited += t.waitSeconds;
    EXPECT_GT(waited, 0.0) << "the caller waited for room";
  }
}

TEST(FrameWriter, AFrameInTheWayIsThrownByTheNextCallAndNothingAfterItIsWritten) {
  test::TempDir dir;
  fs::create_directory(framePath(dir.path(), 2));  // frame 2's path is a folder
  FrameWriter writer(1);
  Image image;
  bool thrown = false;
  int handedOver = 0;
  try {
    for (int f = 0; f < 6; ++f) {
      fillFrame(image, 16, 16, f);
      writer.write(image, framePath(dir.path(), f));
      ++handedOver;
    }
    writer.finish();
  } catch (const IoError& e) {
    thrown = true;
    EXPECT_NE(std::string(e.what()).find("f_0002.png"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(thrown);
  EXPECT_EQ(handedOver, 3) << "with depth 1, handing over frame 3 waits for frame 2's outcome";
  EXPECT_EQ(writer.framesWritten(), 2);
  EXPECT_THROW(writer.finish(), IoError) << "the error stays";
  EXPECT_EQ(entries(dir.path()), (std::set<std::string>{"f_0000.png", "f_0001.png", "f_0002.png"}))
      << "no later frame, no temporary";
  EXPECT_TRUE(fs::is_directory(framePath(dir.path(), 2)));
}

// The file system refuses the bytes in the middle of frame 1's file (as a full disk
// would): the limit on file size is the process's, so it is restored after.
TEST(FrameWriter, AFileCutShortMidWriteLeavesNoTemporaryAndIsThrown) {
  test::TempDir dir;
  bool thrown = false;
  {
    const test::FileSizeLimit limit(16 * 1024);
    ASSERT_TRUE(limit.active());
    FrameWriter writer(1);
    Image image;
    try {
      fillFrame(image, 8, 8, 0);  // a few hundred bytes
      writer.write(image, framePath(dir.path(), 0));
      // Noise does not compress: about 256 KiB of PNG, well over the limit.
      image = test::opaqueNoise(256, 256, 7);
      writer.write(image, framePath(dir.path(), 1));
      fillFrame(image, 8, 8, 2);
      writer.write(image, framePath(dir.path(), 2));
      writer.finish();
    } catch (const IoError& e) {
      thrown = true;
      EXPECT_NE(std::string(e.what()).find("f_0001.png"), std::string::npos) << e.what();
    }
  }
  EXPECT_TRUE(thrown);
  EXPECT_EQ(entries(dir.path()), (std::set<std::string>{"f_0000.png"}));
}

TEST(FrameWriter, ACallerLeavingOnItsOwnErrorGetsFramesHandedOverWrittenAndNoThreadLeft) {
  test::TempDir dir;
  const size_t threadsBefore = threadCount();
  finishesWithin(30s, [&] {
    try {
      FrameWriter writer(1);
      Image image;
      for (int f = 0; f < 3; ++f) {
        fillFrame(image, 16, 16, f);
        writer.write(image, framePath(dir.path(), f));
      }
      throw std::runtime_error("the render failed");  // frame 3 never comes
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "the render failed");
    }
  });
  EXPECT_EQ(entries(dir.path()), (std::set<std::string>{"f_0000.png", "f_0001.png", "f_0002.png"}));
  // The deadlock guard's own thread may take a moment to end.
  for (int i = 0; i < 100 && threadCount() > threadsBefore; ++i) std::this_thread::sleep_for(10ms);
  EXPECT_EQ(threadCount(), threadsBefore);
}

TEST(FrameWriter, AWriteErrorUnderTheCallersOwnErrorIsSwallowedNotThrownFromTheDestructor) {
  finishesWithin(30s, [] {
    try {
      FrameWriter writer(2, [](const Image&, const std::string& path) {
        if (path == "1") throw IoError("cannot write 1");
        std::this_thread::sleep_for(2ms);
      });
      Image image;
      for (int f = 0; f < 2; ++f) {
        fillFrame(image, 4, 4, f);
        writer.write(image, std::to_string(f));
      }
      throw std::runtime_error("the render failed");
    } catch (const std::runtime_error& e) {
      EXPECT_STREQ(e.what(), "the render failed");
    }
  });
}

}  // namespace
}  // namespace octvol
