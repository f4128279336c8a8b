// A .octv cut short while a reader has it mapped (issue 17): reading a page past the
// file's new end raised SIGBUS and killed octrender. Now such a read sees zeros, the
// mapping is marked, and the reader fails with a FormatError (exit 3) that names the
// file and both sizes, never an image from zeros and never a crash.
#include <gtest/gtest.h>
#include <unistd.h>

#include <chrono>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "format/error.h"
#include "format/reader.h"
#include "lib/build/builder.h"
#include "lib/rc/renderer.h"
#include "lib/select/range_spec.h"
#include "tests/memory_source.h"
#include "tests/scenes.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

namespace fs = std::filesystem;

// Noisy blobs, so that bricks compress poorly and fill many pages of the file.
std::string buildNoisyFile(const test::TempDir& dir, const glm::u32vec3& d) {
  std::vector<uint8_t> v = test::blobs(d, 11);
  const std::vector<uint8_t> noise = test::randomBytes(v.size(), 5);
  for (size_t i = 0; i < v.size(); ++i)
    if (v[i]) v[i] = uint8_t(std::max(40, v[i] - (noise[i] & 15)));
  test::MemorySource src(v, d, VoxelType::kUInt8);
  BuildOptions opt;
  opt.ranges = {parseRangeSpec("vis=40:255")};
  opt.levels = 1;
  const std::string path = dir.file("v.octv");
  buildOctreeVolume(src, path, opt);
  return path;
}

TEST(TruncatedWhileOpen, ReadingBricksPastTheNewEndFailsWithTheReason) {
  test::TempDir dir;
  const std::string path = buildNoisyFile(dir, {96, 96, 96});
  auto file = format::OctvFile::open(path);
  const uint64_t was = fs::file_size(path);
  ASSERT_EQ(::truncate(path.c_str(), off_t(was / 3)), 0);
  std::vector<uint8_t> brick(file->brickBytes());
  int failed = 0;
  for (uint64_t i = 0; i < file->bricks().size(); ++i) {
    try {
      file->readBrick(i, brick.data());
    } catch (const FormatError& e) {
      ++failed;
      const std::string m = e.what();
      EXPECT_NE(m.find("was cut short while being read"), std::string::npos) << m;
      EXPECT_NE(m.find(std::to_string(was) + " bytes when opened, now " + std::to_string(was / 3) +
                       " bytes"),
                std::string::npos)
          << m;
    }
  }
  EXPECT_GT(failed, 0) << "no brick lay past the new end";
  EXPECT_THROW(file->checkIntact(), FormatError);
}

TEST(TruncatedWhileOpen, RenderingFromATruncatedFileThrowsForEveryMethod) {
  test::TempDir dir;
  const std::string path = buildNoisyFile(dir, {96, 96, 96});
  for (RcMethod m : {RcMethod::kTemplate, RcMethod::kBrute, RcMethod::kReference}) {
    SCOPED_TRACE(int(m));
    fs::copy_file(path, dir.file("c.octv"), fs::copy_options::overwrite_existing);
    auto file = format::OctvFile::open(dir.file("c.octv"));
    Renderer r(*file, test::surfaceSetup(m));
    ASSERT_EQ(::truncate(dir.file("c.octv").c_str(), off_t(fs::file_size(path) / 4)), 0);
    FrameOptions frame;
    frame.camera.width = frame.camera.height = 48;
    // The renderer reads zeros where the file was cut (or fails on them); the frame
    // must not come out as if nothing happened.
    try {
      r.render(frame);
      file->checkIntact();
      ADD_FAILURE() << "a frame from a truncated file, with no error";
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find("cut short"), std::string::npos) << e.what();
    }
  }
}

// The tool: a turntable whose file is cut short after it started ends with exit 3
// and the reason, not by SIGBUS (exit 135), and leaves no temporary.
TEST(TruncatedWhileOpen, OctrenderExitsThreeWithTheReason) {
  test::TempDir dir;
  const std::string path = buildNoisyFile(dir, {96, 96, 96});
  fs::create_directory(dir.file("out"));
  const uint64_t was = fs::file_size(path);
  // The file is cut once the first frame is written: the render has it mapped then.
  std::thread cutter([&] {
    const auto give_up = std::chrono::steady_clock::now() + std::chrono::seconds(30);
    while (!fs::exists(dir.file("out/t_0000.png")) && std::chrono::steady_clock::now() < give_up)
      std::this_thread::sleep_for(std::chrono::milliseconds(2));
    ASSERT_EQ(::truncate(path.c_str(), off_t(was / 3)), 0);
  });
  const test::RunResult r =
      test::run(test::tool("octrender") + " render " + path + " -q --frames 400 --size 64x64 " +
                "--memory 1 -o " + dir.file("out/t.png"));
  cutter.join();
  ASSERT_NE(r.exitCode, 0) << "the turntable finished before the file was cut";
  EXPECT_EQ(r.exitCode, 3) << r.out;
  EXPECT_NE(r.out.find("was cut short while being read"), std::string::npos) << r.out;
  for (const auto& e : fs::directory_iterator(dir.file("out")))
    EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
}

}  // namespace
}  // namespace octvol
