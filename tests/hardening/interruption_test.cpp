// octbuild killed with SIGKILL at random moments: the target holds nothing (first
// build), the previous complete file byte for byte (--force replacing it), or the
// new complete file (the kill came after the rename), never a partial file. SIGKILL
// runs no handler, so temporaries ".<name>.tmp-<pid>-<n>" may stay behind; the next
// build of that target removes those of dead processes and says so on stderr, and
// leaves those of live processes and of other targets alone.
#include <gtest/gtest.h>
#include <signal.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "format/error.h"
#include "format/reader.h"
#include "tests/hardening/process.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

namespace fs = std::filesystem;

constexpr uint32_t kN = 256;  // 16 MiB of uint8: a build takes about half a second

std::vector<uint8_t> volume(uint64_t seed) {
  std::vector<uint8_t> v = test::randomBytes(size_t(kN) * kN * kN, seed);
  for (size_t i = 0; i < v.size(); ++i)  // structure, so bricks differ in kind
    if ((i / kN / kN) % 64 < 16) v[i] = 0;
  return v;
}

// The .octv at `path` opens (every checksum holds) and its voxels are `voxels`.
::testing::AssertionResult holdsVolume(const std::string& path,
                                       const std::vector<uint8_t>& voxels) {
  try {
    auto f = format::OctvFile::open(path);
    if (f->dims() != glm::u32vec3(kN)) return ::testing::AssertionFailure() << "wrong dims";
    const uint32_t b = f->brickSize();
    std::vector<uint8_t> brick(f->brickBytes());
    for (uint32_t bz = 0; bz < kN / b; ++bz)
      for (uint32_t by = 0; by < kN / b; ++by)
        for (uint32_t bx = 0; bx < kN / b; ++bx) {
          f->readBrick(f->brickIndex({bx, by, bz}), brick.data());
          for (uint32_t z = 0; z < b; ++z)
            for (uint32_t y = 0; y < b; ++y)
              if (std::memcmp(&brick[(size_t(z) * b + y) * b],
                              &voxels[((size_t(bz * b + z) * kN) + by * b + y) * kN + bx * b],
                              b) != 0)
                return ::testing::AssertionFailure()
                       << "voxels differ in brick " << bx << "," << by << "," << bz;
        }
    return ::testing::AssertionSuccess();
  } catch (const Error& e) {
    return ::testing::AssertionFailure() << e.what();
  }
}

std::vector<std::string> temporaries(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().rfind('.', 0) == 0) out.push_back(e.path().filename());
  return out;
}

class Interruption : public testing::Test {
 protected:
  void SetUp() override {
    a_ = volume(1);
    b_ = volume(2);
    test::writeFile(dir_.file("a.raw"), a_);
    test::writeFile(dir_.file("b.raw"), b_);
    fs::create_directory(dir_.path() / "out");
  }
  std::vector<std::string> build(const std::string& input, bool force, bool quiet = true) const {
    std::vector<std::string> argv = {
        test::tool("octbuild"), dir_.file(input), "--dims", "256,256,256", "-o", target()};
    if (force) argv.push_back("--force");
    if (quiet) argv.push_back("-q");
    return argv;
  }
  std::string target() const { return (dir_.path() / "out" / "v.octv").string(); }
  fs::path out() const { return dir_.path() / "out"; }

  // Starts `argv`, kills it with SIGKILL after `delay`; true if it had already exited.
  bool killAfter(const std::vector<std::string>& argv, std::chrono::microseconds delay) const {
    const pid_t pid = test::spawnChild(argv, dir_.file("child.out"));
    std::this_thread::sleep_for(delay);
    int status = 0;
    const bool finished = waitpid(pid, &status, WNOHANG) == pid;
    if (!finished) {
      kill(pid, SIGKILL);
      waitpid(pid, &status, 0);
    }
    return finished;
  }

  test::TempDir dir_;
  std::vector<uint8_t> a_, b_;
};

TEST_F(Interruption, SigkillLeavesNothingOrACompleteFileAndItsTemporariesAreReclaimed) {
  // How long one build takes here, to spread the kills over it.
  const auto t0 = std::chrono::steady_clock::now();
  std::vector<test::ChildRun> one(1);
  one[0].argv = build("a.raw", false);
  test::runChildren(one, 1);
  ASSERT_EQ(one[0].exitCode, 0) << one[0].out;
  const double buildSeconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
  ASSERT_TRUE(holdsVolume(target(), a_));
  fs::remove(target());

  std::mt19937_64 rng(6);
  std::uniform_int_distribution<int64_t> delay(0, int64_t(1.1e6 * buildSeconds));
  int absent = 0, complete = 0, old = 0, replaced = 0, finishedFirst = 0;
  size_t temporariesSeen = 0;
  constexpr int kTrials = 8;
  // First builds: nothing, or (killed after the rename) the complete file.
  for (int k = 0; k < kTrials; ++k) {
    SCOPED_TRACE("first build, trial " + std::to_string(k));
    finishedFirst += killAfter(build("a.raw", false), std::chrono::microseconds(delay(rng)));
    if (fs::exists(target())) {
      EXPECT_TRUE(holdsVolume(target(), a_)) << "a partial file at the target";
      ++complete;
      fs::remove(target());
    } else {
      ++absent;
    }
    temporariesSeen = std::max(temporariesSeen, temporaries(out()).size());
  }
  // Replacing with --force: the old file byte for byte, or the complete new one.
  std::vector<test::ChildRun> base(1);
  base[0].argv = build("a.raw", true);
  test::runChildren(base, 1);
  ASSERT_EQ(base[0].exitCode, 0) << base[0].out;
  const std::vector<uint8_t> previous = test::readFile(target());
  for (int k = 0; k < kTrials; ++k) {
    SCOPED_TRACE("replacement, trial " + std::to_string(k));
    finishedFirst += killAfter(build("b.raw", true), std::chrono::microseconds(delay(rng)));
    ASSERT_TRUE(fs::exists(target())) << "the previous file is gone";
    if (test::readFile(target()) == previous) {
      ++old;
      EXPECT_TRUE(holdsVolume(target(), a_));
    } else {
      EXPECT_TRUE(holdsVolume(target(), b_)) << "neither the previous file nor the new one";
      ++replaced;
      test::writeFile(target(), previous);
    }
    temporariesSeen = std::max(temporariesSeen, temporaries(out()).size());
  }
  std::printf(
      "[ tally    ] SIGKILL, %d first builds: %d nothing, %d complete; %d replacements: "
      "%d previous file, %d new file; %d had finished; up to %zu temporaries left\n",
      kTrials, absent, complete, kTrials, old, replaced, finishedFirst, temporariesSeen);
  EXPECT_GT(absent + old, 0) << "no kill landed mid-build";

  // Temporaries a live process may still be writing, or of another target, stay.
  const std::string live = ".v.octv.tmp-" + std::to_string(::getpid()) + "-7";
  test::writeFile((out() / live).string(), std::vector<uint8_t>{1, 2, 3});
  test::writeFile((out() / ".w.octv.tmp-999999999-0").string(), std::vector<uint8_t>{1});
  // And one certainly stale, whatever the kills left: the pid of a reaped child.
  const pid_t dead = test::spawnChild({"/bin/true"}, dir_.file("true.out"));
  int status = 0;
  waitpid(dead, &status, 0);
  test::writeFile((out() / (".v.octv.tmp-" + std::to_string(dead) + "-0")).string(),
                  std::vector<uint8_t>{4});
  const std::vector<std::string> before = temporaries(out());
  const size_t stale = before.size() - 2;
  ASSERT_GE(stale, 1u);

  // The next build of the target reclaims the rest and names each on stderr.
  std::vector<test::ChildRun> next(1);
  next[0].argv = build("b.raw", true, false);
  test::runChildren(next, 1);
  ASSERT_EQ(next[0].exitCode, 0) << next[0].out;
  EXPECT_TRUE(holdsVolume(target(), b_));
  for (const std::string& t : before) {
    const bool kept = t == live || t == ".w.octv.tmp-999999999-0";
    EXPECT_EQ(fs::exists(out() / t), kept) << t;
    EXPECT_EQ(next[0].out.find(t) != std::string::npos, !kept) << t << " in: " << next[0].out;
  }
  std::printf("[ tally    ] the next build removed %zu stale temporaries and kept 2\n", stale);
  EXPECT_EQ(temporaries(out()).size(), 2u);
}

}  // namespace
}  // namespace octvol
