// octrender render end to end, through the built binaries, on a small two-blob volume
// built by octbuild: PNG/EXR/TIFF output and sizes, turntables, --stats and
// --stats-json, the three methods (rc, rc-brute and rc on one thread byte-identical),
// transfer-function files, and what each bad argument says and that it leaves no
// image or temporary behind; then the evaluation's pieces: --supersample, --compare,
// the memory figures, and octrender compare.
#include <gtest/gtest.h>
#include <sys/wait.h>

#include <algorithm>
#include <array>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <set>
#include <string>
#include <vector>

#include "format/layout.h"
#include "lib/image/downsample.h"
#include "lib/image/image.h"
#include "lib/image/metrics.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

namespace fs = std::filesystem;

std::string shq(const std::string& s) { return "'" + s + "'"; }

// Runs each command like test::run, two at a time (the tools start in about 0.4 s of CPU,
// so independent runs go side by side to keep the file quick).
std::vector<test::RunResult> runConcurrently(const std::vector<std::string>& cmds) {
  constexpr size_t kAtOnce = 2;
  std::vector<test::RunResult> results(cmds.size());
  for (size_t first = 0; first < cmds.size(); first += kAtOnce) {
    const size_t end = std::min(cmds.size(), first + kAtOnce);
    std::vector<FILE*> pipes;
    for (size_t i = first; i < end; ++i) pipes.push_back(popen((cmds[i] + " 2>&1").c_str(), "r"));
    for (size_t i = first; i < end; ++i) {
      FILE* p = pipes[i - first];
      if (!p) continue;
      std::array<char, 4096> buf;
      size_t n;
      while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) results[i].out.append(buf.data(), n);
      const int status = pclose(p);
      if (WIFEXITED(status))
        results[i].exitCode = WEXITSTATUS(status);
      else if (WIFSIGNALED(status))
        results[i].exitCode = 128 + WTERMSIG(status);
    }
  }
  return results;
}

// Names of everything in `dir`, hidden entries included.
std::set<std::string> entries(const fs::path& dir) {
  std::set<std::string> out;
  for (const auto& e : fs::directory_iterator(dir)) out.insert(e.path().filename().string());
  return out;
}

uint32_t bigEndian32(const std::vector<uint8_t>& b, size_t at) {
  return uint32_t(b[at]) << 24 | uint32_t(b[at + 1]) << 16 | uint32_t(b[at + 2]) << 8 |
         uint32_t(b[at + 3]);
}

// Checks the PNG signature and that IHDR comes first; returns {width, height}.
std::pair<uint32_t, uint32_t> pngSize(const std::string& path) {
  const std::vector<uint8_t> b = test::readFile(path);
  static const uint8_t kSig[8] = {0x89, 'P', 'N', 'G', '\r', '\n', 0x1A, '\n'};
  EXPECT_GE(b.size(), 33u) << path;
  if (b.size() < 33) return {0, 0};
  EXPECT_TRUE(std::equal(kSig, kSig + 8, b.begin())) << path << " has no PNG signature";
  EXPECT_EQ(std::string(b.begin() + 12, b.begin() + 16), "IHDR") << path;
  return {bigEndian32(b, 16), bigEndian32(b, 20)};
}

// Share of pixels with some colour over the default background, opaque black (or,
// written over a transparent one, with some colour and opacity): the blobs are in
// view, the corners are not.
double coveredFraction(const Image& img) {
  size_t covered = 0;
  for (uint32_t y = 0; y < img.height(); ++y)
    for (uint32_t x = 0; x < img.width(); ++x) {
      const float* p = img.pixel(x, y);
      covered += p[3] > 0.0f && p[0] + p[1] + p[2] > 0.0f;
    }
  return double(covered) / (double(img.width()) * img.height());
}

// A 40x36x32 uint8 volume: a bright ball (200), a dimmer one (120), and noise below 40
// around them; converted once with a single selection 'vis' for [40, 255].
constexpr uint32_t kNx = 40, kNy = 36, kNz = 32;

class OctrenderCli : public ::testing::Test {
 protected:
  static void SetUpTestSuite() {
    dir_ = std::make_unique<test::TempDir>();
    std::vector<uint8_t> v = test::randomBytes(size_t(kNx) * kNy * kNz, 101);
    for (uint32_t z = 0; z < kNz; ++z)
      for (uint32_t y = 0; y < kNy; ++y)
        for (uint32_t x = 0; x < kNx; ++x) {
          uint8_t& c = v[(size_t(z) * kNy + y) * kNx + x];
          c %= 30;
          auto d2 = [&](int cx, int cy, int cz) {
            return (int(x) - cx) * (int(x) - cx) + (int(y) - cy) * (int(y) - cy) +
                   (int(z) - cz) * (int(z) - cz);
          };
          if (d2(13, 12, 12) < 64) c = 200;
          if (d2(28, 24, 20) < 49) c = 120;
        }
    test::writeFile(dir_->file("in.raw"), v);
    volume_ = dir_->file("v.octv");
    build_ = test::run(shq(test::tool("octbuild")) + " " + shq(dir_->file("in.raw")) +
                       " --dims 40,36,32 --range vis=40:255 -q -o " + shq(volume_));
  }
  static void TearDownTestSuite() { dir_.reset(); }

  void SetUp() override {
    ASSERT_EQ(build_.exitCode, 0) << build_.out;
    out_ = tmp_.path() / "out";
    fs::create_directory(out_);
  }

  // Renders the suite's volume to out/NAME with `args`; returns the run.
  test::RunResult render(const std::string& name, const std::string& args) const {
    return test::run(renderCommand(name, args));
  }
  std::string renderCommand(const std::string& name, const std::string& args) const {
    return shq(test::tool("octrender")) + " render " + shq(volume_) + " -o " + shq(at(name)) + " " +
           args;
  }
  std::string at(const std::string& name) const { return (out_ / name).string(); }

  static std::unique_ptr<test::TempDir> dir_;
  static std::string volume_;
  static test::RunResult build_;
  test::TempDir tmp_;
  fs::path out_;
};

std::unique_ptr<test::TempDir> OctrenderCli::dir_;
std::string OctrenderCli::volume_;
test::RunResult OctrenderCli::build_;

// ---- Outputs ----

TEST_F(OctrenderCli, RendersAPngOfTheDefaultSize) {
  test::RunResult r = render("out.png", "");
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_EQ(pngSize(at("out.png")), std::make_pair(512u, 512u));
  EXPECT_GT(fs::file_size(at("out.png")), 2000u);
  const Image img = readImage(at("out.png"));
  const double covered = coveredFraction(img);
  EXPECT_GT(covered, 0.02) << "nothing rendered";
  EXPECT_LT(covered, 0.9) << "background covered";
  EXPECT_EQ(entries(out_), (std::set<std::string>{"out.png"}));
}

TEST_F(OctrenderCli, WritesExrAndTiff) {
  const std::vector<std::string> names = {"o.exr", "o.tif"};
  std::vector<std::string> cmds;
  for (const std::string& n : names) cmds.push_back(renderCommand(n, "--size 40x30"));
  const std::vector<test::RunResult> runs = runConcurrently(cmds);
  for (size_t i = 0; i < names.size(); ++i) {
    const std::string& name = names[i];
    SCOPED_TRACE(name);
    ASSERT_EQ(runs[i].exitCode, 0) << runs[i].out;
    const std::vector<uint8_t> b = test::readFile(at(name));
    ASSERT_GE(b.size(), 8u);
    if (name == "o.exr") {
      // 0x762f3101, stored little-endian.
      EXPECT_EQ(std::vector<uint8_t>(b.begin(), b.begin() + 4),
                (std::vector<uint8_t>{0x76, 0x2f, 0x31, 0x01}));
    } else {
      const std::string magic(b.begin(), b.begin() + 4);
      EXPECT_TRUE(magic == std::string("II*\0", 4) || magic == std::string("MM\0*", 4))
          << "not a TIFF";
    }
    const Image img = readImage(at(name));
    EXPECT_EQ(img.width(), 40u);
    EXPECT_EQ(img.height(), 30u);
    EXPECT_GT(coveredFraction(img), 0.02);
  }
  EXPECT_EQ(entries(out_), (std::set<std::string>{"o.exr", "o.tif"}));
}

TEST_F(OctrenderCli, TurntableWritesOneNumberedFilePerFrameOfTheGivenSize) {
  test::RunResult r = render("turn.png", "--frames 3 --orbit 90 --size 64x48");
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_EQ(entries(out_),
            (std::set<std::string>{"turn_0000.png", "turn_0001.png", "turn_0002.png"}));
  for (const char* f : {"turn_0000.png", "turn_0001.png", "turn_0002.png"})
    EXPECT_EQ(pngSize(at(f)), std::make_pair(64u, 48u)) << f;
  // The frames are different views.
  EXPECT_NE(test::readFile(at("turn_0000.png")), test::readFile(at("turn_0001.png")));
}

// A frame whose path cannot be written (here a folder) is refused before any frame
// renders: the I/O exit code, a message naming the frame, no frame, no temporary, no
// stats file. (A write that fails mid-run is FrameWriter's: tests/render.)
TEST_F(OctrenderCli, ATurntableFrameThatCannotBeWrittenFailsWithTheIoExitCode) {
  fs::create_directory(out_ / "turn_0002.png");
  const std::string stats = tmp_.file("s.json");
  test::RunResult r = render("turn.png", "--frames 5 --size 24x16 --stats-json " + shq(stats));
  EXPECT_EQ(r.exitCode, 4) << r.out;
  EXPECT_NE(r.out.find("turn_0002.png"), std::string::npos) << r.out;
  EXPECT_EQ(entries(out_), (std::set<std::string>{"turn_0002.png"}));
  EXPECT_FALSE(fs::exists(stats));
}

// ---- Statistics ----

TEST_F(OctrenderCli, StatsPrintTheTimeSplitAndWriteJson) {
  const std::string json = tmp_.file("s.json");
  test::RunResult r = render("s.png", "--size 48x48 --stats --stats-json " + shq(json));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  for (const char* word : {"template", "shading tables", "projection", "sampling", "frames: 1 in"})
    EXPECT_NE(r.out.find(word), std::string::npos) << word << " in: " << r.out;

  nlohmann::json j = nlohmann::json::parse(test::readFile(json), nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << "not JSON";
  ASSERT_TRUE(j["frames"].is_array());
  ASSERT_EQ(j["frames"].size(), 1u);
  const nlohmann::json& f = j["frames"][0];
  ASSERT_TRUE(f["wall_ms"].is_number()) << f.dump();
  EXPECT_GT(f["wall_ms"].get<double>(), 0.0);
  ASSERT_TRUE(f["samples"].is_number()) << f.dump();
  EXPECT_GT(f["samples"].get<double>(), 0.0);
  // The file's, on the writer thread, apart from the frame's wall time.
  ASSERT_TRUE(f["write_ms"].is_number()) << f.dump();
  EXPECT_GT(f["write_ms"].get<double>(), 0.0);
  EXPECT_GE(j["frames_wall_ms"].get<double>(), j["write_ms"].get<double>());
  ASSERT_TRUE(f["shading_ms"].is_number()) << f.dump();
  EXPECT_GT(f["shading_ms"].get<double>(), 0.0);
  EXPECT_EQ(j["method"], "rc");
  EXPECT_EQ(entries(out_), (std::set<std::string>{"s.png"}));
}

// ---- Methods and threads ----

// One batch: the three methods on 2 threads, and rc again on 1 thread.
TEST_F(OctrenderCli, MethodsAgreeAndRcMatchesRcBruteAndOneThreadByteForByte) {
  const std::string view = "--size 80x60 --azimuth 75 --elevation -30 -q";
  const std::vector<std::string> names = {"rc", "rc-brute", "reference", "rc-1thread"};
  const std::vector<test::RunResult> runs = runConcurrently({
      renderCommand("rc.png", view + " --method rc --threads 2"),
      renderCommand("rc-brute.png", view + " --method rc-brute --threads 2"),
      renderCommand("reference.png", view + " --method reference --threads 2"),
      renderCommand("rc-1thread.png", view + " --method rc --threads 1"),
  });
  for (size_t i = 0; i < names.size(); ++i) {
    SCOPED_TRACE(names[i]);
    ASSERT_EQ(runs[i].exitCode, 0) << runs[i].out;
    EXPECT_EQ(pngSize(at(names[i] + ".png")), std::make_pair(80u, 60u));
  }
  const std::vector<uint8_t> rcBytes = test::readFile(at("rc.png"));
  EXPECT_EQ(rcBytes, test::readFile(at("rc-brute.png"))) << "rc and rc-brute differ";
  EXPECT_EQ(rcBytes, test::readFile(at("rc-1thread.png"))) << "--threads 1 and 2 differ";
  // The whole-volume raycaster sees the same scene.
  const Image rc = readImage(at("rc.png"));
  const Image ref = readImage(at("reference.png"));
  EXPECT_GT(coveredFraction(rc), 0.02);
  EXPECT_GT(coveredFraction(ref), 0.02);
  EXPECT_GT(compareImages(rc, ref).psnr, 25.0);
}

// --exact-shading reaches every raycasting path: rc and rc-brute still agree bit for
// bit, and the image moves from the table's by less than 1/255.
TEST_F(OctrenderCli, ExactShadingKeepsThePathsIdenticalAndMovesLittle) {
  const std::string view = "--size 80x60 --azimuth 75 --elevation -30 --depth-cue 0.2 -q";
  const std::vector<test::RunResult> runs = runConcurrently({
      renderCommand("table.exr", view + " --method rc"),
      renderCommand("rc.exr", view + " --method rc --exact-shading"),
      renderCommand("rc-brute.exr", view + " --method rc-brute --exact-shading"),
  });
  for (const auto& r : runs) ASSERT_EQ(r.exitCode, 0) << r.out;
  const Image exact = readImage(at("rc.exr"));
  EXPECT_EQ(exact.data(), readImage(at("rc-brute.exr")).data()) << "rc and rc-brute differ";
  const ImageDifference d = compareImages(readImage(at("table.exr")), exact);
  EXPECT_GT(d.maxAbs, 0.0);
  EXPECT_LE(d.maxAbs, 1.0 / 255);
}

// ---- Transfer-function files ----

TEST_F(OctrenderCli, AValidTransferFunctionFileRenders) {
  const std::string tf = tmp_.file("good.tf");
  const std::string text =
      "# Two shells: the dim ball faintly, the bright one nearly opaque.\r\n"
      "octvol-tf 1\n"
      "\n"
      "interpolation quadratic   # C1 ease\n"
      "#  value red green blue alpha\n"
      "   100   0.2 0.4  0.9  0.0\n"
      "   120\t0.2 0.4  0.9  0.3\n"
      "   150   0.9 0.9  0.8  0.0\n"
      "   190   0.9 0.9  0.8  0.9\n"
      "   255   1   1    1    0.9\n";
  test::writeFile(tf, text.data(), text.size());
  test::RunResult r = render("tf.png", "--size 64x64 --tf " + shq(tf));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_EQ(pngSize(at("tf.png")), std::make_pair(64u, 64u));
  EXPECT_GT(coveredFraction(readImage(at("tf.png"))), 0.02);
}

// ---- Bad arguments: a code, a message that names the problem, nothing left ----

struct BadCase {
  const char* what;
  std::string volume;  // the input file
  std::string output;  // relative to out/
  std::string args;
  int exitCode;
  std::vector<std::string> keywords;
};

TEST_F(OctrenderCli, BadArgumentsFailCleanlyWithAMessage) {
  const std::string badTf = tmp_.file("bad.tf");
  const std::string badText =
      "octvol-tf 1\n"
      "interpolation linear\n"
      "40 0.5 0.5 0.5 lots\n"  // line 3: alpha is not a number
      "255 1 1 1 1\n";
  test::writeFile(badTf, badText.data(), badText.size());
  const std::string noise = tmp_.file("noise.octv");
  test::writeFile(noise, test::randomBytes(20000, 103));
  const std::string v = volume_;
  const std::string tiny = " --size 16x16";

  const std::vector<BadCase> cases = {
      {"unknown selection", v, "selection.png", tiny + " --selection nope", 1, {"nope", "vis"}},
      {"TF that does not parse",
       v,
       "badtf.png",
       tiny + " --tf " + shq(badTf),
       1,
       {"bad.tf:3", "lots"}},
      {"missing TF file",
       v,
       "missingtf.png",
       tiny + " --tf " + shq(tmp_.file("missing.tf")),
       4,
       {"missing.tf"}},
      {"zero width", v, "zero.png", " --size 0x10", 1, {"--size", "0x10"}},
      {"too large", v, "huge.png", " --size 20000x20000", 1, {"--size", "20000x20000"}},
      {"unknown method", v, "method.png", tiny + " --method fast", 1, {"--method", "fast"}},
      {"unknown extension", v, "x.jpg", tiny, 1, {"x.jpg", "extension"}},
      {"missing output folder", v, "nodir/a.png", tiny, 4, {"nodir"}},
      {"not an .octv file", noise, "noise.png", tiny, 3, {"noise.octv", "not an octvol file"}},
      {"--tf and --preset",
       v,
       "both.png",
       tiny + " --tf " + shq(badTf) + " --preset bone",
       1,
       {"--tf", "--preset"}},
      {"subvolume outside",
       v,
       "subvolume.png",
       tiny + " --subvolume 100,100,100:200,200,200",
       1,
       {"--subvolume", "40x36x32"}},
      {"rays denser than pixels", v, "rays.png", tiny + " --ray-spacing 0.5", 1, {"--ray-spacing"}},
      {"ray spacing not a number",
       v,
       "rays2.png",
       tiny + " --ray-spacing fast",
       1,
       {"--ray-spacing", "fast"}},
      {"negative refinement", v, "refine.png", tiny + " --refine -1", 1, {"--refine"}},
      {"a level the file lacks", v, "lod.png", tiny + " --lod 5", 1, {"--lod 5", "levels 0..1"}},
      {"level not a number", v, "lod2.png", tiny + " --lod fine", 1, {"--lod", "fine"}},
      {"a bias with a fixed level",
       v,
       "bias.png",
       tiny + " --lod 0 --lod-bias 2",
       1,
       {"--lod-bias"}},
      {"a bias that is not positive", v, "bias2.png", tiny + " --lod-bias 0", 1, {"--lod-bias"}},
      {"sparse rays by texture mapping",
       v,
       "tmrays.png",
       tiny + " --method tm --ray-spacing 2",
       1,
       {"--ray-spacing", "raycaster"}},
      {"unknown background",
       v,
       "pink.png",
       tiny + " --background pink",
       1,
       {"--background 'pink'", "#rrggbb", "transparent"}},
      {"background component past 1",
       v,
       "bright.png",
       tiny + " --background 2,0,0",
       1,
       {"--background '2,0,0'", "0..1"}},
  };
  std::vector<std::string> cmds;
  for (const BadCase& c : cases)
    cmds.push_back(shq(test::tool("octrender")) + " render " + shq(c.volume) + " -o " +
                   shq((out_ / c.output).string()) + c.args);
  const std::vector<test::RunResult> runs = runConcurrently(cmds);
  for (size_t i = 0; i < cases.size(); ++i) {
    const BadCase& c = cases[i];
    const test::RunResult& r = runs[i];
    SCOPED_TRACE(c.what);
    EXPECT_EQ(r.exitCode, c.exitCode) << r.out;
    EXPECT_NE(r.out.find("error"), std::string::npos) << r.out;
    for (const std::string& k : c.keywords)
      EXPECT_NE(r.out.find(k), std::string::npos) << k << " in: " << r.out;
    EXPECT_FALSE(fs::exists(out_ / c.output)) << c.output << " was created";
  }
  // Nothing at all in the output folder: no image, no '.'-temporary, no new folder.
  for (const std::string& e : entries(out_)) ADD_FAILURE() << "left in out/: " << e;
}

// Texture mapping: tm on 1 and 2 rasterizer threads gives the same floats, tm-brute
// the same image, --stats the Table 2 split and the error against the reference.
TEST_F(OctrenderCli, TextureMappingIsTheSameOnAnyThreadCountAndReportsItsError) {
  const std::string view = "--size 72x64 --azimuth 50 --elevation 25 -q";
  const std::vector<test::RunResult> runs = runConcurrently({
      renderCommand("tm1.exr", view + " --method tm --threads 1"),
      renderCommand("tm2.exr", view + " --method tm --threads 2"),
      renderCommand("brute.exr", view + " --method tm-brute --texture-memory 0.05"),
      renderCommand("ref.exr", view + " --method reference"),
      renderCommand("post1.exr", view + " --method tm --texture-format value --threads 1"),
      renderCommand("post2.exr", view + " --method tm --texture-format value --threads 2"),
      renderCommand("all.exr", view + " --method reference --no-early-termination"),
  });
  for (const auto& r : runs) ASSERT_EQ(r.exitCode, 0) << r.out;
  const Image one = readImage(at("tm1.exr")), two = readImage(at("tm2.exr"));
  EXPECT_EQ(compareImages(one, two).maxAbs, 0.0) << "--threads 1 and 2 differ";
  EXPECT_LE(compareImages(one, readImage(at("brute.exr"))).maxAbs, 1e-4);
  EXPECT_GT(coveredFraction(one), 0.02);
  EXPECT_GT(compareImages(one, readImage(at("ref.exr"))).psnr, 25.0);
  // Post-classified: the same on any thread count, and the reference's image.
  const Image post = readImage(at("post1.exr"));
  EXPECT_EQ(compareImages(post, readImage(at("post2.exr"))).maxAbs, 0.0) << "value: -j1 and -j2";
  EXPECT_LE(compareImages(post, readImage(at("all.exr"))).maxAbs, 1e-3);

  const std::string json = tmp_.file("tm.json");
  test::RunResult r = render("tm.png",
                             "--size 48x48 --method tm --texture-memory 0.05 --frames 2 "
                             "--stats --stats-json " +
                                 shq(json));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  for (const char* word :
       {"pasting", "binding and blending", "evictions", "against the reference", "PSNR"})
    EXPECT_NE(r.out.find(word), std::string::npos) << word << " in: " << r.out;
  nlohmann::json j = nlohmann::json::parse(test::readFile(json), nullptr, false);
  ASSERT_FALSE(j.is_discarded());
  ASSERT_EQ(j["frames"].size(), 2u);
  EXPECT_GT(j["frames"][1]["evictions"].get<double>(), 0.0) << "a 50 KB budget must evict";
  EXPECT_GT(j["frames"][1]["reference_psnr_db"].get<double>(), 25.0);
}

TEST_F(OctrenderCli, TextureMappingFlagsAreChecked) {
  const std::string tiny = " --size 16x16";
  const std::vector<BadCase> cases = {
      {"budget for rc",
       volume_,
       "a.png",
       tiny + " --texture-memory 4",
       1,
       {"--texture-memory", "tm"}},
      {"negative budget",
       volume_,
       "b.png",
       tiny + " --method tm --texture-memory -3",
       1,
       {"--texture-memory"}},
      {"unknown texture format",
       volume_,
       "c.png",
       tiny + " --method tm --texture-format rgba32",
       1,
       {"--texture-format", "rgba32"}},
      {"MIP by texture mapping", volume_, "d.png", tiny + " --method tm --mip", 1, {"--mip", "rc"}},
      {"exact shading by texture mapping",
       volume_,
       "e.png",
       tiny + " --method tm --exact-shading",
       1,
       {"--exact-shading", "rc"}},
  };
  std::vector<std::string> cmds;
  for (const BadCase& c : cases) cmds.push_back(renderCommand(c.output, c.args));
  const std::vector<test::RunResult> runs = runConcurrently(cmds);
  for (size_t i = 0; i < cases.size(); ++i) {
    SCOPED_TRACE(cases[i].what);
    EXPECT_EQ(runs[i].exitCode, cases[i].exitCode) << runs[i].out;
    for (const std::string& k : cases[i].keywords)
      EXPECT_NE(runs[i].out.find(k), std::string::npos) << k << " in: " << runs[i].out;
  }
  for (const std::string& e : entries(out_)) ADD_FAILURE() << "left in out/: " << e;
}

// ---- Evaluation: supersampling, --compare, memory figures, octrender compare ----

nlohmann::json readJson(const std::string& path) {
  const std::vector<uint8_t> bytes = test::readFile(path);
  return nlohmann::json::parse(bytes.begin(), bytes.end(), nullptr, false);
}

// --progressive: the first frame is written from the coarser level first, then from
// the chosen one (the image a plain run gives); the stats say when each was complete.
TEST_F(OctrenderCli, ProgressiveWritesACoarserLevelFirstThenTheChosenOne) {
  const std::string json = tmp_.file("prog.json");
  const std::vector<test::RunResult> runs = runConcurrently({
      renderCommand("prog.exr", "--size 48x40 --lod 0 --progressive --stats-json " + shq(json)),
      renderCommand("plain.exr", "--size 48x40 --lod 0 -q"),
      renderCommand("coarse.exr", "--size 48x40 --lod 1 -q"),
  });
  for (const auto& r : runs) ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_NE(runs[0].out.find("level 1 drawn and written"), std::string::npos) << runs[0].out;
  EXPECT_EQ(readImage(at("prog.exr")).data(), readImage(at("plain.exr")).data());
  EXPECT_NE(readImage(at("coarse.exr")).data(), readImage(at("plain.exr")).data());
  const nlohmann::json j = readJson(json);
  ASSERT_TRUE(j.contains("progressive")) << j.dump();
  ASSERT_EQ(j["progressive"].size(), 2u);
  EXPECT_EQ(j["progressive"][0]["level"], 1);
  EXPECT_EQ(j["progressive"][1]["level"], 0);
  EXPECT_LT(j["progressive"][0]["ms"].get<double>(), j["progressive"][1]["ms"].get<double>());
  EXPECT_EQ(j["lod"], "0");
  EXPECT_EQ(j["lod_level"], 0);
  EXPECT_EQ(j["lod_levels"], 2);
  // --lod auto: level 0 at 48x40 (a voxel is 0.64 pixels, level 1's 1.28), level 1 at
  // 24x20.
  const std::string autoJson = tmp_.file("auto.json"), smallJson = tmp_.file("small.json");
  const std::vector<test::RunResult> autos = runConcurrently({
      renderCommand("auto.exr", "--size 48x40 -q --stats-json " + shq(autoJson)),
      renderCommand("small.exr", "--size 24x20 -q --stats-json " + shq(smallJson)),
      renderCommand("small1.exr", "--size 24x20 -q --lod 1"),
  });
  for (const auto& r : autos) ASSERT_EQ(r.exitCode, 0) << r.out;
  const nlohmann::json a = readJson(autoJson), b = readJson(smallJson);
  EXPECT_EQ(a["lod"], "auto");
  EXPECT_EQ(a["lod_level"], 0);
  EXPECT_NEAR(a["voxel_pixels"].get<double>(), 0.64, 0.01);
  EXPECT_EQ(readImage(at("auto.exr")).data(), readImage(at("plain.exr")).data());
  EXPECT_EQ(b["lod_level"], 1);
  EXPECT_NEAR(b["voxel_pixels"].get<double>(), 0.64, 0.01);
  EXPECT_EQ(readImage(at("small.exr")).data(), readImage(at("small1.exr")).data());

  // A progressive run draws the level the brick budget holds whole, and says so; an
  // exact one draws the same level whatever the budget.
  const std::string budgetJson = tmp_.file("budget.json"), exactJson = tmp_.file("exact.json");
  const std::vector<test::RunResult> budget = runConcurrently({
      renderCommand("budget.exr",
                    "--size 48x40 --memory 0.02 --progressive --stats-json " + shq(budgetJson)),
      renderCommand("exact.exr", "--size 48x40 --memory 0.02 -q --stats-json " + shq(exactJson)),
  });
  for (const auto& r : budget) ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_NE(budget[0].out.find("exceed the memory budget"), std::string::npos) << budget[0].out;
  EXPECT_EQ(readJson(budgetJson)["lod_level"], 1);
  EXPECT_EQ(readJson(budgetJson)["lod_rule_level"], 0);
  EXPECT_EQ(readJson(exactJson)["lod_level"], 0);
  EXPECT_EQ(readImage(at("exact.exr")).data(), readImage(at("plain.exr")).data());
}

// --ray-spacing: the sparse rays and the pixels cast again are in the stats; rc and
// rc-brute cast the same rays; refinement 0 ... 255 moves the image little on a
// 40x36x32 volume drawn at 160x160 (3 pixels a voxel).
TEST_F(OctrenderCli, SparseRaysReachEveryRaycastingPathAndTheStats) {
  const std::string view = "--size 160x160 --azimuth 40 --elevation 15 -q";
  const std::vector<test::RunResult> runs = runConcurrently({
      renderCommand("one.exr", view),
      renderCommand("rc.exr",
                    view + " --ray-spacing auto --refine 2 --stats-json " + shq(at("rc.json"))),
      renderCommand("rc-brute.exr", view + " --method rc-brute --ray-spacing auto --refine 2"),
      renderCommand("blend.exr", view + " --ray-spacing auto --refine 255"),
  });
  for (const auto& r : runs) ASSERT_EQ(r.exitCode, 0) << r.out;
  const Image rc = readImage(at("rc.exr"));
  EXPECT_EQ(rc.data(), readImage(at("rc-brute.exr")).data()) << "rc and rc-brute differ";
  const nlohmann::json f = readJson(at("rc.json"))["frames"][0];
  EXPECT_GT(f["ray_spacing"].get<double>(), 2.0);
  EXPECT_GT(f["sparse_rays"].get<uint64_t>(), 0u);
  EXPECT_LT(f["sparse_rays"].get<uint64_t>(), 160u * 160u / 4);
  EXPECT_GT(f["pixel_rays"].get<uint64_t>(), 0u);
  const Image one = readImage(at("one.exr"));
  const ImageDifference refined = compareImages(rc, one),
                        blended = compareImages(readImage(at("blend.exr")), one);
  EXPECT_LE(refined.rmse, blended.rmse);
  EXPECT_LT(blended.rmse, 0.05);
}

// --supersample N renders N*W x N*H with the same camera and box-filters it: exactly
// the downsampled large render, pan included (the large render's pan is N times).
TEST_F(OctrenderCli, SupersampleIsTheDownsampledLargeRenderExactly) {
  // At full resolution: --lod auto would draw the 40x30 frame from a coarser level.
  const std::string view = " --azimuth 40 --elevation 15 --step 0.5 --lod 0 -q";
  const std::string json = tmp_.file("ss.json");
  const std::vector<test::RunResult> runs = runConcurrently({
      renderCommand("ss.exr", "--method reference --size 40x30 --supersample 2 --pan 1.5,-2" +
                                  view + " --stats-json " + shq(json)),
      renderCommand("big.exr", "--method reference --size 80x60 --pan 3,-4" + view),
      renderCommand("rc-ss.exr", "--method rc --size 40x30 --supersample 3" + view),
      renderCommand("rc-big.exr", "--method rc --size 120x90" + view),
  });
  for (const auto& r : runs) ASSERT_EQ(r.exitCode, 0) << r.out;
  const Image ss = readImage(at("ss.exr"));
  ASSERT_EQ(ss.width(), 40u);
  ASSERT_EQ(ss.height(), 30u);
  EXPECT_GT(coveredFraction(ss), 0.02);
  EXPECT_EQ(ss.data(), downsample(readImage(at("big.exr")), 2).data());
  EXPECT_EQ(readImage(at("rc-ss.exr")).data(), downsample(readImage(at("rc-big.exr")), 3).data());
  // Supersampling changes the image: the plain 40x30 render differs.
  ASSERT_EQ(render("plain.exr", "--method reference --size 40x30 --pan 1.5,-2" + view).exitCode, 0);
  EXPECT_GT(compareImages(ss, readImage(at("plain.exr"))).maxAbs, 0.01);

  const nlohmann::json j = readJson(json);
  ASSERT_FALSE(j.is_discarded());
  EXPECT_EQ(j["supersample"], 2);
  EXPECT_EQ(j["image_bytes"], 80 * 60 * 16) << "the float image rendered into is the large one";
  // Samples are those of the large render: about 4 times the plain one's.
  const std::string plainJson = tmp_.file("plain.json");
  ASSERT_EQ(render("plain2.exr", "--method reference --size 40x30 --pan 1.5,-2" + view +
                                     " --stats-json " + shq(plainJson))
                .exitCode,
            0);
  const double ratio = j["frames"][0]["samples"].get<double>() /
                       readJson(plainJson)["frames"][0]["samples"].get<double>();
  EXPECT_NEAR(ratio, 4.0, 0.3);
}

TEST_F(OctrenderCli, SupersampleFlagIsChecked) {
  const std::vector<BadCase> cases = {
      {"zero", volume_, "a.png", " --size 16x16 --supersample 0", 1, {"--supersample", "1..8"}},
      {"nine", volume_, "b.png", " --size 16x16 --supersample 9", 1, {"--supersample"}},
      {"too large",
       volume_,
       "c.png",
       " --size 4000x16 --supersample 5",
       1,
       {"--supersample", "16384"}},
  };
  std::vector<std::string> cmds;
  for (const BadCase& c : cases) cmds.push_back(renderCommand(c.output, c.args));
  const std::vector<test::RunResult> runs = runConcurrently(cmds);
  for (size_t i = 0; i < cases.size(); ++i) {
    SCOPED_TRACE(cases[i].what);
    EXPECT_EQ(runs[i].exitCode, cases[i].exitCode) << runs[i].out;
    for (const std::string& k : cases[i].keywords)
      EXPECT_NE(runs[i].out.find(k), std::string::npos) << k << " in: " << runs[i].out;
  }
  for (const std::string& e : entries(out_)) ADD_FAILURE() << "left in out/: " << e;
}

TEST_F(OctrenderCli, CompareReportsEachFramesErrorAgainstAnImage) {
  const std::string view = " --size 48x40 --azimuth 60 --elevation 20";
  ASSERT_EQ(render("truth.exr", "--method reference --no-early-termination -q" + view).exitCode, 0);
  const std::string truth = at("truth.exr");
  const std::string same = tmp_.file("same.json"), rc = tmp_.file("rc.json");
  const std::vector<test::RunResult> runs = runConcurrently({
      renderCommand("same.exr", "--method reference --no-early-termination --compare " +
                                    shq(truth) + view + " --stats-json " + shq(same)),
      renderCommand("rc.png", "--method rc --step 1.5 --frames 2 --orbit 10 --compare " +
                                  shq(truth) + view + " --stats-json " + shq(rc)),
      renderCommand("quiet.png", "--compare " + shq(truth) + view + " -q"),
  });
  for (const auto& r : runs) ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_NE(runs[0].out.find("frame 0 against"), std::string::npos) << runs[0].out;
  EXPECT_NE(runs[0].out.find("PSNR inf dB"), std::string::npos) << runs[0].out;
  EXPECT_EQ(runs[2].out, "") << "-q prints nothing";

  const nlohmann::json s = readJson(same);
  ASSERT_FALSE(s.is_discarded());
  const nlohmann::json& f = s["frames"][0];
  EXPECT_EQ(f["compare_rmse"], 0.0);
  EXPECT_EQ(f["compare_psnr_db"], 999.0);
  EXPECT_EQ(f["compare_ssim"], 1.0);
  EXPECT_EQ(f["compare_max_abs"], 0.0);

  // rc at a longer step against the reference: close, not identical (other samples),
  // and the second frame is another view, so it differs more.
  const nlohmann::json r = readJson(rc);
  ASSERT_EQ(r["frames"].size(), 2u);
  const double psnr0 = r["frames"][0]["compare_psnr_db"].get<double>();
  EXPECT_GT(psnr0, 30.0);
  EXPECT_LT(psnr0, 999.0);
  EXPECT_LT(r["frames"][1]["compare_psnr_db"].get<double>(), psnr0);
  for (const char* key : {"compare_rmse", "compare_ssim", "compare_max_abs"})
    EXPECT_TRUE(r["frames"][1][key].is_number()) << key;
}

TEST_F(OctrenderCli, CompareRefusesAnotherSizeOrAMissingImage) {
  ASSERT_EQ(render("small.png", "--size 20x10 -q").exitCode, 0);
  const std::vector<BadCase> cases = {
      {"other size",
       volume_,
       "a.png",
       " --size 30x10 --compare " + shq(at("small.png")),
       1,
       {"--compare", "20x10", "30x10"}},
      {"missing",
       volume_,
       "b.png",
       " --size 20x10 --compare " + shq(tmp_.file("none.exr")),
       4,
       {"none.exr"}},
  };
  std::vector<std::string> cmds;
  for (const BadCase& c : cases) cmds.push_back(renderCommand(c.output, c.args));
  const std::vector<test::RunResult> runs = runConcurrently(cmds);
  for (size_t i = 0; i < cases.size(); ++i) {
    SCOPED_TRACE(cases[i].what);
    EXPECT_EQ(runs[i].exitCode, cases[i].exitCode) << runs[i].out;
    for (const std::string& k : cases[i].keywords)
      EXPECT_NE(runs[i].out.find(k), std::string::npos) << k << " in: " << runs[i].out;
    EXPECT_FALSE(fs::exists(at(cases[i].output)));
  }
}

// --background: the PNG's corners (which the volume does not cover) are the colour
// given, opaque; transparent keeps alpha 0 there; the volume's own pixels are the same
// premultiplied colour over black as in the transparent file. --compare of two
// renders of the same view written over different backgrounds still compares what
// is written, over this run's background.
TEST_F(OctrenderCli, BackgroundFillsWhatTheVolumeLeavesUncovered) {
  const std::string view = " --size 40x30 --azimuth 60";
  const std::vector<test::RunResult> runs = runConcurrently({
      renderCommand("black.png", view),
      renderCommand("white.png", view + " --background white"),
      renderCommand("hex.png", view + " --background '#336699'"),
      renderCommand("clear.png", view + " --background transparent"),
      renderCommand("clear.exr", view + " --background transparent"),
  });
  for (const auto& r : runs) ASSERT_EQ(r.exitCode, 0) << r.out;
  const Image black = readImage(at("black.png")), white = readImage(at("white.png")),
              hex = readImage(at("hex.png")), clear = readImage(at("clear.png"));
  auto pixel = [](const Image& im, uint32_t x, uint32_t y) {
    return std::vector<float>(im.pixel(x, y), im.pixel(x, y) + 4);
  };
  EXPECT_EQ(pixel(black, 0, 0), (std::vector<float>{0, 0, 0, 1}));
  EXPECT_EQ(pixel(white, 0, 0), (std::vector<float>{1, 1, 1, 1}));
  const std::vector<float> corner = pixel(hex, 39, 29),
                           want = {0x33 / 255.0f, 0x66 / 255.0f, 0x99 / 255.0f, 1};
  for (int c = 0; c < 4; ++c) EXPECT_NEAR(corner[size_t(c)], want[size_t(c)], 1e-6f) << c;
  EXPECT_EQ(pixel(clear, 0, 0), (std::vector<float>{0, 0, 0, 0}));
  EXPECT_GT(coveredFraction(black), 0.02);
  EXPECT_LT(coveredFraction(black), 0.9);
  // Over black the colour is the premultiplied colour: the transparent file's, within
  // its 8-bit rounding; every alpha 1.
  const ImageDifference rgb = compareImages(black, clear, 1.0 / 255.0, /*includeAlpha=*/false);
  EXPECT_LE(rgb.maxAbs, 1.5 / 255.0);
  for (size_t i = 3; i < white.data().size(); i += 4) ASSERT_EQ(white.data()[i], 1.0f);

  // The transparent EXR composited over white is what this white run writes.
  test::RunResult r =
      render("white2.png", view + " --background white --compare " + shq(at("clear.exr")) +
                               " --stats-json " + shq(tmp_.file("w.json")));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  const nlohmann::json j = readJson(tmp_.file("w.json"));
  EXPECT_EQ(j["frames"][0]["compare_max_abs"].get<double>(), 0.0);
}

// The progress line: nothing when stderr is not a terminal, and on a terminal nothing
// for a render under a second; a longer one, even of one frame, shows how far its
// tiles are. `script` gives the run a terminal.
TEST_F(OctrenderCli, ProgressShowsOnATerminalOnlyForRendersOverASecond) {
  if (test::run("command -v script").exitCode != 0) GTEST_SKIP() << "no script(1)";
  // A long frame: a large image, fine steps, one thread, every ray to its end.
  const std::string slow =
      " --size 1024x1024 --step 0.05 --preset translucent -j 1 "
      "--no-early-termination --force";
  auto onTerminal = [&](const std::string& name, const std::string& args) {
    return test::run("script -qec " + shq(renderCommand(name, args) + " 2>&1 >/dev/null") +
                     " /dev/null");
  };
  const test::RunResult quick = onTerminal("quick.png", "--size 16x16");
  ASSERT_EQ(quick.exitCode, 0) << quick.out;
  EXPECT_EQ(quick.out.find('%'), std::string::npos) << "a bar for a quick render: " << quick.out;
  const auto start = std::chrono::steady_clock::now();
  const test::RunResult longer = onTerminal("slow.png", slow);
  const double seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  ASSERT_EQ(longer.exitCode, 0) << longer.out;
  if (seconds < 1.6) GTEST_SKIP() << "the render took only " << seconds << " s";
  EXPECT_NE(longer.out.find("octrender " + at("slow.png") + " ["), std::string::npos) << longer.out;
  EXPECT_NE(longer.out.find("(rendering)"), std::string::npos) << longer.out;
  EXPECT_NE(longer.out.find("100%"), std::string::npos) << longer.out;
  // Not a terminal: the same render prints nothing at all on stderr.
  const test::RunResult piped = test::run(renderCommand("piped.png", slow) + " 2>&1 >/dev/null");
  ASSERT_EQ(piped.exitCode, 0) << piped.out;
  EXPECT_EQ(piped.out, "");
}

// Table 3's figures: the node table, the float image, and the templates of the last
// frame (none for the brute-force twins and the reference).
TEST_F(OctrenderCli, StatsJsonHasTheMemoryFigures) {
  const std::vector<std::string> methods = {"rc", "rc-brute", "reference", "tm", "tm-brute"};
  std::vector<std::string> cmds;
  for (const std::string& m : methods)
    cmds.push_back(renderCommand(m + ".png", "--size 40x24 -q --method " + m + " --stats-json " +
                                                 shq(tmp_.file(m + ".json"))));
  cmds.push_back(shq(test::tool("octrender")) + " info --json " + shq(volume_));
  const std::vector<test::RunResult> runs = runConcurrently(cmds);
  for (const auto& r : runs) ASSERT_EQ(r.exitCode, 0) << r.out;
  const nlohmann::json info = nlohmann::json::parse(runs.back().out, nullptr, false);
  ASSERT_FALSE(info.is_discarded()) << runs.back().out;
  for (const std::string& m : methods) {
    SCOPED_TRACE(m);
    const nlohmann::json j = readJson(tmp_.file(m + ".json"));
    ASSERT_FALSE(j.is_discarded());
    // The node table of the level drawn (--lod auto picks a coarser one at 40x24).
    const nlohmann::json& level = info["levels"][j["lod_level"].get<size_t>()];
    const uint64_t nodeBytes = level["nodes"].get<uint64_t>() * sizeof(format::Node);
    EXPECT_EQ(j["octree_bytes"].get<uint64_t>(), nodeBytes);
    EXPECT_GT(j["lod_level"].get<int>(), 0) << "a 40x36x32 volume at 40x24 pixels";
    EXPECT_EQ(j["image_bytes"], 40 * 24 * 16);
    EXPECT_EQ(j["supersample"], 1);
    const uint64_t templates = j["template_bytes"].get<uint64_t>();
    EXPECT_EQ(templates, j["frames"][0]["template_bytes"].get<uint64_t>());
    if (m == "rc" || m == "tm")
      EXPECT_GT(templates, 0u);
    else
      EXPECT_EQ(templates, 0u);
  }
}

TEST_F(OctrenderCli, CompareCommandPrintsTheMetricsOfTwoImages) {
  ASSERT_EQ(render("a.exr", "--size 32x24 -q --azimuth 10").exitCode, 0);
  ASSERT_EQ(render("b.exr", "--size 32x24 -q --azimuth 14").exitCode, 0);
  ASSERT_EQ(render("c.exr", "--size 24x24 -q").exitCode, 0);
  const std::string cmp = shq(test::tool("octrender")) + " compare ";
  const std::string a = shq(at("a.exr")), b = shq(at("b.exr"));

  test::RunResult same = test::run(cmp + a + " " + a);
  EXPECT_EQ(same.exitCode, 0) << same.out;
  for (const char* word : {"RMSE        0.000000", "PSNR        inf dB", "SSIM        1.00000",
                           "max abs     0.000000", "over 1/255  0.000% of pixels"})
    EXPECT_NE(same.out.find(word), std::string::npos) << word << " in: " << same.out;

  test::RunResult json = test::run(cmp + a + " " + b + " --json");
  ASSERT_EQ(json.exitCode, 0) << json.out;
  const nlohmann::json j = nlohmann::json::parse(json.out, nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << json.out;
  const ImageDifference d = compareImages(readImage(at("a.exr")), readImage(at("b.exr")));
  EXPECT_DOUBLE_EQ(j["rmse"].get<double>(), d.rmse);
  EXPECT_DOUBLE_EQ(j["psnr_db"].get<double>(), d.psnr);
  EXPECT_DOUBLE_EQ(j["ssim"].get<double>(), d.ssim);
  EXPECT_DOUBLE_EQ(j["max_abs"].get<double>(), d.maxAbs);
  EXPECT_DOUBLE_EQ(j["fraction_over"].get<double>(), d.fractionOver);
  EXPECT_GT(d.rmse, 0.0);
  EXPECT_EQ(j["channels"], "rgba");
  EXPECT_EQ(j["width"], 32);

  // --rgb: an image and the same colours with alpha halved differ only in alpha.
  Image half = readImage(at("a.exr"));
  for (size_t i = 3; i < half.data().size(); i += 4) half.data()[i] *= 0.5f;
  writeImage(half, at("half.exr"));
  const nlohmann::json rgba =
      nlohmann::json::parse(test::run(cmp + a + " " + shq(at("half.exr")) + " --json").out);
  const nlohmann::json rgb =
      nlohmann::json::parse(test::run(cmp + a + " " + shq(at("half.exr")) + " --json --rgb").out);
  EXPECT_GT(rgba["rmse"].get<double>(), 0.0);
  EXPECT_EQ(rgb["rmse"].get<double>(), 0.0);
  EXPECT_EQ(rgb["channels"], "rgb");

  // A PGM (grey, no alpha) against the same grey as PNG: equal within an 8-bit step.
  const uint8_t grey[8] = {0, 40, 80, 120, 160, 200, 240, 255};
  std::string pgm = "P5\n4 2\n255\n";
  pgm.append(reinterpret_cast<const char*>(grey), sizeof grey);
  test::writeFile(at("g.pgm"), pgm.data(), pgm.size());
  Image g(4, 2);
  for (uint32_t i = 0; i < 8; ++i) {
    float* p = g.pixel(i % 4, i / 4);
    p[0] = p[1] = p[2] = float(grey[i]) / 255.0f;
    p[3] = 1.0f;
  }
  writeImage(g, at("g.png"));
  test::RunResult pg = test::run(cmp + shq(at("g.pgm")) + " " + shq(at("g.png")) + " --json");
  ASSERT_EQ(pg.exitCode, 0) << pg.out;
  EXPECT_LT(nlohmann::json::parse(pg.out)["max_abs"].get<double>(), 1e-6);

  // Sizes that differ: exit 1 naming both; a missing file: exit 4 naming it.
  test::RunResult sizes = test::run(cmp + a + " " + shq(at("c.exr")));
  EXPECT_EQ(sizes.exitCode, 1) << sizes.out;
  for (const char* word : {"32x24", "24x24", "c.exr"})
    EXPECT_NE(sizes.out.find(word), std::string::npos) << word << " in: " << sizes.out;
  test::RunResult missing = test::run(cmp + a + " " + shq(tmp_.file("nothing.png")));
  EXPECT_EQ(missing.exitCode, 4) << missing.out;
  EXPECT_NE(missing.out.find("nothing.png"), std::string::npos) << missing.out;
  test::RunResult notImage = test::run(cmp + shq(volume_) + " " + a);
  EXPECT_EQ(notImage.exitCode, 4) << notImage.out;
  EXPECT_NE(notImage.out.find("v.octv"), std::string::npos) << notImage.out;

  test::RunResult help = test::run(shq(test::tool("octrender")) + " --help");
  EXPECT_NE(help.out.find("octrender compare"), std::string::npos) << help.out;
  EXPECT_NE(help.out.find("--supersample"), std::string::npos) << help.out;
}

}  // namespace
}  // namespace octvol
