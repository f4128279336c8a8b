// One rule for every file any tool writes (issue 17): an output that is one of the
// run's inputs, or another of its outputs, is refused, whatever the names say (a
// link, "./", a hard link), --force or not; an existing file is replaced only with
// --force (octrender's images and --stats-json included); "-" is refused, not written
// as a file named "-"; a full disk or a file-size limit is exit 4 with nothing left
// and no crash; a 240-byte file name, legal, is written. Each case runs the real tool.
#include <gtest/gtest.h>
#include <unistd.h>

#include <filesystem>
#include <string>
#include <vector>

#include "tests/test_util.h"

namespace octvol {
namespace {

namespace fs = std::filesystem;

std::string q(const std::string& s) { return "'" + s + "'"; }

class RunFiles : public ::testing::Test {
 protected:
  void SetUp() override {
    raw_ = dir_.file("v.raw");
    test::writeFile(raw_, test::randomBytes(20 * 18 * 16, 7));
    volume_ = dir_.file("v.octv");
    ASSERT_EQ(octbuild(q(raw_) + " --dims 20,18,16 -q -o " + q(volume_)).exitCode, 0);
    volumeBytes_ = test::readFile(volume_);
    rawBytes_ = test::readFile(raw_);
  }
  test::RunResult octbuild(const std::string& args) {
    return test::run(test::tool("octbuild") + " " + args);
  }
  test::RunResult render(const std::string& args) {
    return test::run(test::tool("octrender") + " render " + q(volume_) + " --size 16x16 " + args);
  }
  // The inputs are as they were, and the folder holds no temporary.
  void expectInputsIntact() {
    EXPECT_EQ(test::readFile(volume_), volumeBytes_) << "the volume was changed";
    EXPECT_EQ(test::readFile(raw_), rawBytes_) << "the raw input was changed";
    for (const auto& e : fs::directory_iterator(dir_.path()))
      EXPECT_EQ(e.path().filename().string().find(".tmp-"), std::string::npos) << e.path();
  }

  test::TempDir dir_;
  std::string raw_, volume_;
  std::vector<uint8_t> volumeBytes_, rawBytes_;
};

// Every way of naming an input as an output, for every tool that writes, is refused
// with the usage exit code and a message naming the input; --force does not change it.
TEST_F(RunFiles, AnOutputThatIsAnInputIsRefusedForceOrNot) {
  fs::create_symlink(volume_, dir_.file("link.octv"));
  fs::create_hard_link(volume_, dir_.file("hard.octv"));
  fs::create_symlink(raw_, dir_.file("link.raw"));
  const std::string dotted = (dir_.path() / "." / "v.octv").string();
  const std::string png = q(dir_.file("a.png"));
  std::vector<std::string> cases;
  for (const std::string& v : {volume_, dir_.file("link.octv"), dir_.file("hard.octv"), dotted}) {
    cases.push_back(test::tool("octrender") + " render " + q(volume_) + " --size 16x16 -o " + png +
                    " --stats-json " + q(v));
    cases.push_back(test::tool("octrender") + " render " + q(volume_) + " --size 16x16 -o " +
                    q(v + ".png") + " --compare " + q(v + ".png"));
    cases.push_back(test::tool("octbuild") + " export " + q(volume_) + " -o " + q(v));
  }
  for (const std::string& r : {raw_, dir_.file("link.raw")}) {
    cases.push_back(test::tool("octbuild") + " " + q(raw_) + " --dims 20,18,16 -q -o " +
                    q(dir_.file("w.octv")) + " --stats-json " + q(r));
    cases.push_back(test::tool("octbuild") + " " + q(raw_) + " --dims 20,18,16 -q -o " + q(r));
  }
  for (const std::string& c : cases)
    for (const char* force : {"", " --force"}) {
      SCOPED_TRACE(c + force);
      const test::RunResult r = test::run(c + force);
      EXPECT_EQ(r.exitCode, 1) << r.out;
      EXPECT_NE(r.out.find("writing it would destroy what the run reads"), std::string::npos)
          << r.out;
      expectInputsIntact();
    }
  EXPECT_FALSE(fs::exists(dir_.file("a.png")));
  EXPECT_FALSE(fs::exists(dir_.file("w.octv")));
}

// Two outputs of one run naming the same file are refused before any work.
TEST_F(RunFiles, TwoOutputsOfOneRunNeedTwoFiles) {
  const std::string png = dir_.file("a.png");
  for (const std::string& stats : {png, (dir_.path() / "." / "a.png").string()}) {
    const test::RunResult r = render("-o " + q(png) + " --stats-json " + q(stats));
    EXPECT_EQ(r.exitCode, 1) << r.out;
    EXPECT_NE(r.out.find("each output needs a file of its own"), std::string::npos) << r.out;
  }
  const test::RunResult r = octbuild(q(raw_) + " --dims 20,18,16 -q -o " + q(dir_.file("w.octv")) +
                                     " --stats-json " + q(dir_.file("w.octv")));
  EXPECT_EQ(r.exitCode, 1) << r.out;
  EXPECT_FALSE(fs::exists(png));
  EXPECT_FALSE(fs::exists(dir_.file("w.octv")));
}

// An existing image, frame, --stats-json or sample is replaced only with --force.
TEST_F(RunFiles, ExistingOutputsAreReplacedOnlyWithForce) {
  const std::string png = dir_.file("a.png"), stats = dir_.file("s.json");
  const std::string sample = dir_.file("s.raw");
  const std::vector<std::pair<std::string, std::string>> cases = {
      {"render",
       test::tool("octrender") + " render " + q(volume_) + " --size 16x16 -q -o " + q(png)},
      {"stats", test::tool("octrender") + " render " + q(volume_) + " --size 16x16 -q -o " +
                    q(dir_.file("b.png")) + " --stats-json " + q(stats)},
      {"frame", test::tool("octrender") + " render " + q(volume_) + " --size 16x16 -q -o " +
                    q(dir_.file("t.png")) + " --frames 3"},
      {"sample", test::tool("octsample") + " demo --dims 8,8,8 -q -o " + q(sample)},
      {"truth", test::tool("octsample") + " truth ml --size 8x8 -q -o " + q(dir_.file("tr.png"))},
      {"progressive", test::tool("octrender") + " render " + q(volume_) +
                          " --size 16x16 -q --progressive -o " + q(dir_.file("p.png"))}};
  const std::vector<std::string> existing = {
      png, stats, dir_.file("t_0001.png"), sample, dir_.file("tr.png"), dir_.file("p.png")};
  for (size_t i = 0; i < cases.size(); ++i) {
    SCOPED_TRACE(cases[i].first);
    test::writeFile(existing[i], std::vector<uint8_t>{'o', 'l', 'd'});
    if (cases[i].first == "stats") fs::remove(dir_.file("b.png"));
    test::RunResult r = test::run(cases[i].second);
    EXPECT_EQ(r.exitCode, 4) << r.out;
    EXPECT_NE(r.out.find("exists; pass --force to replace it"), std::string::npos) << r.out;
    EXPECT_EQ(test::readFile(existing[i]), (std::vector<uint8_t>{'o', 'l', 'd'}));
    // A frame that exists stops the whole turntable before frame 0 is drawn.
    if (cases[i].first == "frame") {
      EXPECT_FALSE(fs::exists(dir_.file("t_0000.png")));
    }
    r = test::run(cases[i].second + " --force");
    EXPECT_EQ(r.exitCode, 0) << r.out;
    EXPECT_GT(test::readFile(existing[i]).size(), 3u) << "not replaced with --force";
  }
  expectInputsIntact();
}

// "-o -" is refused by every tool; no file named "-" appears.
TEST_F(RunFiles, StandardOutputIsRefusedNotWrittenAsAFileNamedDash) {
  const std::string cd = "cd " + q(dir_.path().string()) + " && ";
  for (const std::string& c :
       {test::tool("octrender") + " render " + q(volume_) + " --size 16x16 -o -",
        test::tool("octrender") + " render " + q(volume_) + " --size 16x16 -o a.png --stats-json -",
        test::tool("octbuild") + " " + q(raw_) + " --dims 20,18,16 -q -o -",
        test::tool("octbuild") + " export " + q(volume_) + " -o -",
        test::tool("octsample") + " demo -q -o -"}) {
    SCOPED_TRACE(c);
    const test::RunResult r = test::run(cd + c);
    EXPECT_EQ(r.exitCode, 1) << r.out;
    EXPECT_NE(r.out.find("standard output is not supported"), std::string::npos) << r.out;
    EXPECT_FALSE(fs::exists(dir_.file("-")));
  }
}

// A 240-byte file name is legal: its temporary must fit the 255-byte limit too. A
// 256-byte name is refused by name, not by an HDF5 error stack.
TEST_F(RunFiles, LongFileNamesAreWrittenAndTooLongOnesExplained) {
  const std::string stem(236, 'n');
  for (const std::string ext : {".octv", ".raw"}) {
    const std::string out = dir_.file(stem.substr(0, 240 - ext.size()) + ext);
    const test::RunResult r = ext == ".octv"
                                  ? octbuild(q(raw_) + " --dims 20,18,16 -q -o " + q(out))
                                  : octbuild("export " + q(volume_) + " -q -o " + q(out));
    EXPECT_EQ(r.exitCode, 0) << r.out;
    EXPECT_TRUE(fs::exists(out));
  }
  const std::string png = dir_.file(std::string(251, 'p') + ".png");  // 255 bytes
  test::RunResult r = render("-q -o " + q(png));
  EXPECT_EQ(r.exitCode, 0) << r.out;
  EXPECT_TRUE(fs::exists(png));
  const std::string tooLong = dir_.file(std::string(251, 'x') + ".octv");  // 256 bytes
  r = octbuild(q(raw_) + " --dims 20,18,16 -q -o " + q(tooLong));
  EXPECT_EQ(r.exitCode, 4) << r.out;
  EXPECT_NE(r.out.find("bytes long; file systems allow at most 255"), std::string::npos) << r.out;
  EXPECT_EQ(r.out.find("H5"), std::string::npos) << "an HDF5 stack instead of the reason";
  expectInputsIntact();
}

// Wherever the disk fills during a build (here: a file-size limit, which fails writes
// as a full disk does, at sizes from the first brick to the last table), octbuild
// says why and exits 4: never a crash in HDF5's shutdown, never exit 3, and nothing
// is left. The same for export, a render's image and --stats-json, and octsample.
TEST_F(RunFiles, AFullDiskIsAnIoErrorWhereverItStrikes) {
  const std::vector<uint8_t> big = test::randomBytes(96 * 96 * 64, 3);
  test::writeFile(dir_.file("big.raw"), big);
  fs::create_directory(dir_.file("out"));
  const std::string out = dir_.file("out/b.octv");
  const uint64_t full = [&] {
    const test::RunResult r =
        octbuild(q(dir_.file("big.raw")) + " --dims 96,96,64 -q -o " + q(dir_.file("whole.octv")));
    EXPECT_EQ(r.exitCode, 0) << r.out;
    return uint64_t(fs::file_size(dir_.file("whole.octv")));
  }();
  int tried = 0;
  for (uint64_t kib = 1; kib * 1024 < full; kib = kib * 3 / 2 + 1) {
    SCOPED_TRACE(std::to_string(kib) + " KiB of " + std::to_string(full));
    const test::RunResult r =
        test::run("ulimit -f " + std::to_string(kib) + "; " + test::tool("octbuild") + " " +
                  q(dir_.file("big.raw")) + " --dims 96,96,64 -q -o " + q(out));
    EXPECT_EQ(r.exitCode, 4) << r.out;
    EXPECT_NE(r.out.find("File too large"), std::string::npos) << r.out;
    EXPECT_TRUE(fs::is_empty(dir_.file("out"))) << "a partial output or temporary was left";
    ++tried;
  }
  EXPECT_GE(tried, 8);
  for (const std::string& c :
       {test::tool("octbuild") + " export " + q(dir_.file("whole.octv")) + " -q -o " +
            q(dir_.file("out/e.raw")),
        test::tool("octrender") + " render " + q(dir_.file("whole.octv")) + " -q -o " +
            q(dir_.file("out/r.png")),
        test::tool("octrender") + " render " + q(volume_) + " --size 8x8 -q -o " +
            q(dir_.file("r.png")) + " --stats-json " + q(dir_.file("out/s.json")),
        test::tool("octsample") + " knot -q -o " + q(dir_.file("out/k.raw")),
        test::tool("octsample") + " knot -q -o " + q(dir_.file("out/k.nii.gz"))}) {
    SCOPED_TRACE(c);
    const test::RunResult r = test::run("ulimit -f 1; " + c);
    EXPECT_EQ(r.exitCode, 4) << r.out;
    EXPECT_NE(r.out.find("File too large"), std::string::npos) << r.out;
    EXPECT_TRUE(fs::is_empty(dir_.file("out"))) << "a partial output or temporary was left";
  }
}

}  // namespace
}  // namespace octvol
