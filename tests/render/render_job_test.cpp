// renderFrames() from a RenderOptions built in the test, without the command line:
// each frame of a supersampled turntable is the renderer's own downsampled image,
// the report and the progress arrive on the console the caller passed, and a bad
// path fails before anything is rendered or written. The frames' files, written on
// the writer's thread, are those of single-frame runs; a frame that cannot be
// written, or an error in the frame loop, ends the run with that error, the frames
// before it complete and no temporary left.
#include "lib/render/render_job.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <stdexcept>
#include <string>
#include <utility>
#include <vector>

#include "format/error.h"
#include "format/reader.h"
#include "lib/build/builder.h"
#include "lib/image/background.h"
#include "lib/image/downsample.h"
#include "lib/image/image.h"
#include "lib/render/frame_renderer.h"
#include "lib/render/supersample.h"
#include "tests/memory_source.h"
#include "tests/scenes.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

namespace fs = std::filesystem;

// Records what renderFrames() reports, and how often it asked the display to step
// aside for a line.
struct ProgressLog : RenderProgress {
  std::vector<std::pair<int, int>> done;
  std::vector<int> started;
  int stepAsides = 0;
  void framesDone(int d, int total) override { done.emplace_back(d, total); }
  void stepAside() override { ++stepAsides; }
  void frameStarted(int frame, int) override {
    EXPECT_EQ(frameWork.total(), 0u) << "reset before each frame";
    started.push_back(frame);
  }
};

// A display that fails once told `at` frames are written: an error in the frame
// loop while the writer has frames in hand.
struct FailingProgress : RenderProgress {
  int failAt;
  explicit FailingProgress(int written) : failAt(written) {}
  void framesDone(int d, int) override {
    if (d == failAt) throw std::runtime_error("the display failed");
  }
};

bool samePoints(const TransferFunction& a, const TransferFunction& b) {
  if (a.points().size() != b.points().size() || a.interpolation() != b.interpolation())
    return false;
  for (size_t i = 0; i < a.points().size(); ++i) {
    const TfPoint &p = a.points()[i], &q = b.points()[i];
    if (p.value != q.value || p.r != q.r || p.g != q.g || p.b != q.b || p.a != q.a) return false;
  }
  return true;
}

std::vector<std::string> entries(const fs::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : fs::directory_iterator(dir)) names.push_back(e.path().filename().string());
  std::sort(names.begin(), names.end());
  return names;
}

std::string readAll(std::FILE* f) {
  std::string text;
  std::rewind(f);
  char buf[4096];
  for (size_t n; (n = std::fread(buf, 1, sizeof buf, f)) > 0;) text.append(buf, n);
  return text;
}

class RenderJob : public testing::Test {
 protected:
  void SetUp() override {
    const glm::u32vec3 dims(40, 36, 32);
    const std::vector<uint8_t> voxels = test::blobs(dims, 7, {.count = 4, .minRadius = 3});
    test::MemorySource src(voxels, dims, VoxelType::kUInt8);
    BuildOptions opt;
    opt.ranges = {parseRangeSpec("vis=40:255")};
    buildOctreeVolume(src, dir_.file("v.octv"), opt);
    fs::create_directory(dir_.path() / "out");
  }
  std::string out(const std::string& name) const { return (dir_.path() / "out" / name).string(); }

  test::TempDir dir_;
};

TEST_F(RenderJob, FramesAreTheRenderersDownsampledImagesAndTheReportComesToTheConsole) {
  RenderOptions o;
  o.file = dir_.file("v.octv");
  o.output = out("t.exr");
  o.frame.camera.width = 24;
  o.frame.camera.height = 20;
  o.frame.camera.pan = glm::dvec2(1.5, -2);
  o.frames = 3;
  o.orbitDeg = 90;
  o.supersample = 2;
  o.stats = true;
  o.statsJson = dir_.file("s.json");
  std::FILE* lines = std::tmpfile();
  ASSERT_NE(lines, nullptr);
  ProgressLog progress;
  std::vector<std::string> notes;
  RenderConsole console;
  console.out = lines;
  console.note = [&notes](const std::string& s) { notes.push_back(s); };
  console.progress = &progress;
  renderFrames(o, console);
  const std::string text = readAll(lines);
  std::fclose(lines);

  auto file = format::OctvFile::open(o.file);
  RenderSetup setup;
  setup.transferFunction =
      TransferFunction::preset("surface", file->header().valueMin, file->header().valueMax);
  Renderer renderer(*file, setup);
  for (int f = 0; f < 3; ++f) {
    SCOPED_TRACE(f);
    FrameOptions frame = o.frame;
    frame.camera = supersampledCamera(o.frame.camera, 2);
    frame.camera.azimuthDeg = o.frame.camera.azimuthDeg + 30.0 * f;
    // Written over the default background, opaque black.
    const Image want = compositedOver(downsample(renderer.render(frame), 2), o.background);
    char name[32];
    std::snprintf(name, sizeof name, "t_%04d.exr", f);
    EXPECT_EQ(readImage(out(name)).data(), want.data());
    EXPECT_NE(text.find("frame " + std::to_string(f) + ": "), std::string::npos) << text;
  }
  EXPECT_NE(text.find("setup: open"), std::string::npos) << text;
  ASSERT_EQ(notes.size(), 1u);  // --stats names the selection
  EXPECT_NE(notes[0].find("vis"), std::string::npos) << notes[0];
  EXPECT_EQ(progress.done, (std::vector<std::pair<int, int>>{{0, 3}, {1, 3}, {2, 3}, {3, 3}}));
  EXPECT_EQ(progress.started, (std::vector<int>{0, 1, 2}));
  EXPECT_GT(progress.frameWork.total(), 0u) << "the last frame's tiles";
  EXPECT_EQ(progress.frameWork.done(), progress.frameWork.total());
  EXPECT_GE(progress.stepAsides, 5) << "before the note, three frame lines and the setup line";

  const nlohmann::json j = nlohmann::json::parse(test::readFile(o.statsJson));
  EXPECT_EQ(j["method"], "rc");
  EXPECT_EQ(j["supersample"], 2);
  EXPECT_EQ(j["image_bytes"], 48 * 40 * 16);
  ASSERT_EQ(j["frames"].size(), 3u);
  EXPECT_GT(j["frames"][2]["samples"].get<double>(), 0.0);
}

TEST_F(RenderJob, QuietPrintsNothingAndABadPathFailsBeforeAnyFrame) {
  RenderOptions o;
  o.file = dir_.file("v.octv");
  o.output = out("q.png");
  o.frame.camera.width = o.frame.camera.height = 16;
  o.stats = true;
  o.quiet = true;
  std::FILE* lines = std::tmpfile();
  ASSERT_NE(lines, nullptr);
  int notes = 0;
  RenderConsole console;
  console.out = lines;
  console.note = [&notes](const std::string&) { ++notes; };
  renderFrames(o, console);
  EXPECT_EQ(readAll(lines), "");
  std::fclose(lines);
  EXPECT_EQ(notes, 0);
  EXPECT_TRUE(fs::exists(out("q.png")));

  ProgressLog progress;
  console.progress = &progress;
  RenderOptions bad = o;
  bad.output = out("b.png");
  bad.statsJson = dir_.file("missing/s.json");
  EXPECT_THROW(renderFrames(bad, console), IoError);
  bad.statsJson.clear();
  bad.output = out("b.jpg");
  EXPECT_THROW(renderFrames(bad, console), UsageError);
  bad.output = out("b.png");
  bad.compare = dir_.file("none.exr");
  EXPECT_THROW(renderFrames(bad, console), IoError);
  for (const auto& [done, total] : progress.done) EXPECT_EQ(done, 0) << "a frame was rendered";
  std::vector<std::string> left;
  for (const auto& e : fs::directory_iterator(dir_.path() / "out"))
    left.push_back(e.path().filename().string());
  EXPECT_EQ(left, std::vector<std::string>{"q.png"}) << "no image, no temporary";
}

// A turntable's files are byte for byte those of one-frame runs at the same azimuths.
TEST_F(RenderJob, TurntableFilesAreThoseOfSingleFrameRuns) {
  RenderOptions o;
  o.file = dir_.file("v.octv");
  o.output = out("t.png");
  o.frame.camera.width = 40;
  o.frame.camera.height = 32;
  o.frames = 5;
  o.orbitDeg = 360;
  o.statsJson = dir_.file("s.json");
  renderFrames(o);
  const nlohmann::json j = nlohmann::json::parse(test::readFile(o.statsJson));
  ASSERT_EQ(j["frames"].size(), 5u);
  for (const nlohmann::json& f : j["frames"]) {
    EXPECT_GT(f["wall_ms"].get<double>(), 0.0);
    EXPECT_GT(f["write_ms"].get<double>(), 0.0);
    EXPECT_GE(f["write_wait_ms"].get<double>(), 0.0);
  }
  EXPECT_GE(j["frames_wall_ms"].get<double>(), j["write_wait_ms"].get<double>());

  for (int f = 0; f < 5; ++f) {
    SCOPED_TRACE(f);
    RenderOptions one = o;
    one.frames = 1;
    one.frame.camera.azimuthDeg = o.frame.camera.azimuthDeg + 72.0 * f;
    one.output = out("one.png");
    one.statsJson.clear();
    one.force = true;  // one.png is this loop's own, rewritten each time
    renderFrames(one);
    char name[32];
    std::snprintf(name, sizeof name, "t_%04d.png", f);
    EXPECT_EQ(test::readFile(out(name)), test::readFile(out("one.png")));
  }
}

// Frame 2's path is a folder: the run throws an IoError naming it before any frame
// renders, with no frame, temporary or stats file written. (A write that fails while
// the frames render is FrameWriter's: frame_writer_test.cpp.)
TEST_F(RenderJob, AFrameThatCannotBeWrittenEndsTheRunWithItsErrorAndNoTemporary) {
  fs::create_directory(out("t_0002.png"));
  RenderOptions o;
  o.file = dir_.file("v.octv");
  o.output = out("t.png");
  o.frame.camera.width = o.frame.camera.height = 24;
  o.frames = 6;
  o.statsJson = dir_.file("s.json");
  ProgressLog progress;
  RenderConsole console;
  console.progress = &progress;
  try {
    renderFrames(o, console);
    ADD_FAILURE() << "no error";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("t_0002.png"), std::string::npos) << e.what();
  }
  EXPECT_EQ(entries(dir_.path() / "out"), (std::vector<std::string>{"t_0002.png"}));
  EXPECT_TRUE(fs::is_directory(out("t_0002.png")));
  EXPECT_FALSE(fs::exists(o.statsJson));
  EXPECT_TRUE(progress.done.empty()) << "no frame was rendered";
}

// An error in the frame loop (here the progress display's) while the writer holds a
// frame: renderFrames() returns with that error once the frames handed over are
// written; nothing waits forever and nothing is half-written.
TEST_F(RenderJob, AnErrorInTheFrameLoopEndsTheRunOnceTheWriterHasFinished) {
  RenderOptions o;
  o.file = dir_.file("v.octv");
  o.output = out("t.png");
  o.frame.camera.width = o.frame.camera.height = 24;
  o.frames = 6;
  FailingProgress progress(1);
  RenderConsole console;
  console.progress = &progress;
  EXPECT_THROW(renderFrames(o, console), std::runtime_error);
  // Handing frame 1 over waits for frame 0's file, so the display hears of it then.
  EXPECT_EQ(entries(dir_.path() / "out"), (std::vector<std::string>{"t_0000.png", "t_0001.png"}));
  for (const char* name : {"t_0000.png", "t_0001.png"})
    EXPECT_EQ(readImage(out(name)).width(), 24u) << name;
}

// The frames' files are composited over --background (in every format, alpha 1),
// or with a transparent one hold the renderer's premultiplied image; --compare
// composites its image over the same background, so a file written by the same run
// compares identical whatever the background.
TEST_F(RenderJob, FilesAreWrittenOverTheBackgroundAndCompareAsWritten) {
  RenderOptions o;
  o.file = dir_.file("v.octv");
  o.frame.camera.width = 32;
  o.frame.camera.height = 28;
  auto file = format::OctvFile::open(o.file);
  FrameRenderer renderer(o, *file, renderSetup(o, *file));
  Image rendered;
  renderer.render(0, rendered);
  size_t uncovered = 0;
  for (size_t i = 3; i < rendered.data().size(); i += 4) uncovered += rendered.data()[i] == 0;
  ASSERT_GT(uncovered, 0u) << "the test needs pixels the volume does not cover";
  for (const char* background : {"black", "white", "0.2,0.4,0.6", "transparent"}) {
    SCOPED_TRACE(background);
    o.background = parseBackground(background);
    o.output = out(std::string(background) + ".exr");
    o.compare.clear();
    renderFrames(o);
    const Image written = readImage(o.output);
    EXPECT_EQ(written.data(), compositedOver(rendered, o.background).data());
    for (size_t i = 3; i < written.data().size(); i += 4)
      ASSERT_EQ(written.data()[i], o.background.transparent ? rendered.data()[i] : 1.0f);
    // The same frame against its own file, and against the transparent one.
    o.compare = o.output;
    o.output = out(std::string(background) + "-again.exr");
    o.statsJson = out(std::string(background) + ".json");
    renderFrames(o);
    const nlohmann::json j = nlohmann::json::parse(test::readFile(o.statsJson));
    EXPECT_EQ(j["frames"][0]["compare_rmse"].get<double>(), 0.0);
    o.statsJson.clear();
  }
}

// Without --tf or --preset, MIP draws the grey ramp over the file's value range:
// each pixel the grey of the largest value its ray meets (r = g = b, opaque),
// brighter where that value is larger; compositing still draws "surface".
TEST_F(RenderJob, MipDefaultsToAGreyRampOverTheValueRange) {
  // Values rising along x (0 at x = 0 to 230 at x = 46), the same along y and z:
  // rays along z meet one value each, larger further along x.
  const glm::u32vec3 dims(47, 12, 10);
  std::vector<uint8_t> voxels(size_t(dims.x) * dims.y * dims.z);
  for (size_t i = 0; i < voxels.size(); ++i) voxels[i] = uint8_t(5 * (i % dims.x));
  test::MemorySource src(voxels, dims, VoxelType::kUInt8);
  buildOctreeVolume(src, dir_.file("ramp.octv"), BuildOptions{});

  RenderOptions o;
  o.file = dir_.file("ramp.octv");
  o.frame.mip = true;
  o.frame.shading = false;
  o.frame.camera.width = 64;
  o.frame.camera.height = 64;
  o.frame.camera.direction = glm::dvec3(0, 0, 1);
  o.frame.camera.up = glm::dvec3(0, 1, 0);
  o.background = Background::none();
  o.output = out("mip.exr");
  renderFrames(o);
  EXPECT_TRUE(samePoints(renderSetup(o, *format::OctvFile::open(o.file)).transferFunction,
                         TransferFunction::preset("mip", 0, 230)));
  const Image mip = readImage(o.output);
  // Along the middle row: covered pixels grey and opaque, their grey monotonic in x
  // (one way or the other, as the camera's x runs) from near black to near white.
  const uint32_t y = o.frame.camera.height / 2;
  std::vector<float> greys;
  for (uint32_t x = 0; x < mip.width(); ++x) {
    const float* p = mip.pixel(x, y);
    if (p[3] == 0) continue;
    EXPECT_EQ(p[3], 1.0f) << x;
    EXPECT_EQ(p[0], p[1]) << x;
    EXPECT_EQ(p[1], p[2]) << x;
    greys.push_back(p[0]);
  }
  ASSERT_GE(greys.size(), 30u);
  const bool rising = greys.back() > greys.front();
  for (size_t i = 1; i < greys.size(); ++i)
    EXPECT_TRUE(rising ? greys[i] >= greys[i - 1] : greys[i] <= greys[i - 1]) << i;
  EXPECT_LT(std::min(greys.front(), greys.back()), 0.1f);
  EXPECT_GT(std::max(greys.front(), greys.back()), 0.9f);

  // A preset still wins; without MIP the default is surface's beige.
  o.preset = "surface";
  EXPECT_TRUE(samePoints(renderSetup(o, *format::OctvFile::open(o.file)).transferFunction,
                         TransferFunction::preset("surface", 0, 230)));
  o.preset.clear();
  o.frame.mip = false;
  EXPECT_TRUE(samePoints(renderSetup(o, *format::OctvFile::open(o.file)).transferFunction,
                         TransferFunction::preset("surface", 0, 230)));
}

}  // namespace
}  // namespace octvol
