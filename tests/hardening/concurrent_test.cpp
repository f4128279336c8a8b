// One .octv used by several processes at once: concurrent renderers give identical
// images, and replacing the file (octbuild --force, an atomic rename) under a
// renderer that holds it mapped leaves that renderer on the old bytes, rendering
// them correctly, while the next open sees the new file.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <string>
#include <thread>
#include <vector>

#include "format/reader.h"
#include "lib/build/builder.h"
#include "lib/rc/renderer.h"
#include "tests/hardening/process.h"
#include "tests/memory_source.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

namespace fs = std::filesystem;

// Two different volumes of one size: a ball at either end of the box.
std::vector<uint8_t> ballVolume(int cx) {
  std::vector<uint8_t> v(40 * 36 * 32);
  for (int z = 0; z < 32; ++z)
    for (int y = 0; y < 36; ++y)
      for (int x = 0; x < 40; ++x) {
        const int d2 = (x - cx) * (x - cx) + (y - 18) * (y - 18) + (z - 16) * (z - 16);
        v[size_t((z * 36 + y) * 40 + x)] = uint8_t(d2 < 100 ? 200 - d2 : (x * 3 + y) % 20);
      }
  return v;
}

void buildFile(const std::vector<uint8_t>& voxels, const std::string& path, bool overwrite) {
  test::MemorySource src(voxels, glm::u32vec3(40, 36, 32), format::VoxelType::kUInt8);
  BuildOptions opt;
  opt.brickLog2 = 3;
  opt.overwrite = overwrite;
  buildOctreeVolume(src, path, opt);
}

Image renderFile(const format::OctvFile& f) {
  RenderSetup setup;
  setup.transferFunction = TransferFunction::preset("surface", 0, 255);
  Renderer r(f, setup);
  FrameOptions frame;
  frame.camera.width = frame.camera.height = 48;
  return r.render(frame);
}

std::string pngName(size_t i) { return std::string("r") + char('0' + i) + ".png"; }

bool sameBits(const Image& a, const Image& b) {
  return a.width() == b.width() && a.height() == b.height() &&
         std::memcmp(a.data().data(), b.data().data(), a.data().size() * sizeof(float)) == 0;
}

// In-process, deterministic: the old mapping is replaced between open and the
// renderer's extraction (when bricks are read), the hardest moment.
TEST(ConcurrentUse, ReplacingAMappedFileLeavesItsReaderOnTheOldBytes) {
  test::TempDir dir;
  const std::string path = dir.file("v.octv");
  const std::vector<uint8_t> a = ballVolume(10), b = ballVolume(30);
  buildFile(b, dir.file("b.octv"), false);
  const Image wantB = renderFile(*format::OctvFile::open(dir.file("b.octv")));
  buildFile(a, path, false);
  const Image wantA = renderFile(*format::OctvFile::open(path));
  ASSERT_FALSE(sameBits(wantA, wantB)) << "the two volumes must look different";

  auto old = format::OctvFile::open(path);
  buildFile(b, path, true);  // atomic rename over the mapped file
  EXPECT_TRUE(sameBits(renderFile(*old), wantA)) << "the old mapping changed under its reader";
  EXPECT_TRUE(sameBits(renderFile(*format::OctvFile::open(path)), wantB))
      << "a new open does not see the new file";
  EXPECT_TRUE(sameBits(renderFile(*old), wantA));
}

TEST(ConcurrentUse, FourRenderersAgreeAndAReplacementDoesNotDisturbARunningOne) {
  test::TempDir dir;
  const std::string path = dir.file("v.octv");
  const std::vector<uint8_t> a = ballVolume(10), b = ballVolume(30);
  test::writeFile(dir.file("b.raw"), b);
  buildFile(a, path, false);

  // Four at once, from one file.
  std::vector<test::ChildRun> runs(4);
  for (size_t i = 0; i < runs.size(); ++i)
    runs[i].argv = {test::tool("octrender"), "render", path,    "-o",
                    dir.file(pngName(i)),    "--size", "64x64", "-q"};
  test::runChildren(runs, 4);
  for (const test::ChildRun& r : runs) ASSERT_EQ(r.exitCode, 0) << r.out;
  const std::vector<uint8_t> reference = test::readFile(dir.file("r0.png"));
  for (size_t i = 1; i < runs.size(); ++i)
    EXPECT_EQ(test::readFile(dir.file(pngName(i))), reference) << i;

  // A turntable that does not turn: every frame must equal the reference, although
  // octbuild --force replaces the file once the first frame is out.
  const int frames = 40;
  const pid_t render =
      test::spawnChild({test::tool("octrender"), "render", path, "-o", dir.file("t.png"), "--size",
                        "64x64", "--frames", std::to_string(frames), "--orbit", "0", "-q"},
                       dir.file("render.out"));
  const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(60);
  while (!fs::exists(dir.file("t_0000.png")) && std::chrono::steady_clock::now() < deadline)
    std::this_thread::sleep_for(std::chrono::milliseconds(1));
  std::vector<test::ChildRun> replace(1);
  replace[0].argv = {test::tool("octbuild"),
                     dir.file("b.raw"),
                     "--dims",
                     "40,36,32",
                     "--brick",
                     "8",
                     "--force",
                     "-q",
                     "-o",
                     path};
  test::runChildren(replace, 1);
  EXPECT_EQ(replace[0].exitCode, 0) << replace[0].out;
  int status = 0;
  const bool overlapped = waitpid(render, &status, WNOHANG) == 0;
  if (overlapped) waitpid(render, &status, 0);
  std::printf("[ tally    ] the replacement finished while octrender was %s\n",
              overlapped ? "still rendering" : "already done");
  const std::vector<uint8_t> log = test::readFile(dir.file("render.out"));
  ASSERT_TRUE(WIFEXITED(status) && WEXITSTATUS(status) == 0) << std::string(log.begin(), log.end());
  for (int f = 0; f < frames; ++f) {
    char name[32];
    std::snprintf(name, sizeof(name), "t_%04d.png", f);
    EXPECT_EQ(test::readFile(dir.file(name)), reference) << name;
  }
  // The next renderer sees the new volume.
  std::vector<test::ChildRun> after(1);
  after[0].argv = {test::tool("octrender"), "render", path,    "-o",
                   dir.file("new.png"),     "--size", "64x64", "-q"};
  test::runChildren(after, 1);
  ASSERT_EQ(after[0].exitCode, 0) << after[0].out;
  EXPECT_NE(test::readFile(dir.file("new.png")), reference);
}

}  // namespace
}  // namespace octvol
