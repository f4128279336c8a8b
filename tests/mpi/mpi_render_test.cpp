// Sort-last rendering over MPI, run under `mpirun -np N` (ctest runs N = 1, 2, 3, 4
// and 8): the image rank 0 composites equals the one-process image on the hard
// views, for every raycasting path, both compositing schedules, early termination on
// and off and MIP; a rank's failure stops every rank with its error; a damaged brick
// read by one rank fails the whole run.
#include <gtest/gtest.h>
#include <mpi.h>

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>

#include "format/error.h"
#include "format/reader.h"
#include "lib/build/builder.h"
#include "lib/mpi/image_compositor.h"
#include "lib/mpi/mpi_render_job.h"
#include "lib/mpi/rank_failure.h"
#include "lib/rc/renderer.h"
#include "lib/render/render_job.h"
#include "tests/memory_source.h"
#include "tests/scenes.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

int rankOf() {
  int r = 0;
  MPI_Comm_rank(MPI_COMM_WORLD, &r);
  return r;
}
int ranks() {
  int n = 1;
  MPI_Comm_size(MPI_COMM_WORLD, &n);
  return n;
}

// Every rank builds the same small file in its own folder (a shared file system
// holds one copy; the bytes are the same).
class MpiRender : public testing::Test {
 protected:
  void SetUp() override {
    path_ = dir_.file("parts.octv");
    test::buildPartsScene(path_, 1);
    file_ = format::OctvFile::open(path_);
  }
  // The composite of every rank's part on rank 0, and rank 0's own one-process image.
  float worst(RenderSetup s, bool earlyTermination, bool mip, mpi::CompositeSchedule schedule) {
    float most = 0;
    const TransferFunction tf = s.transferFunction;
    Renderer whole(*file_, s);
    s.share = BlockShare{rankOf(), ranks()};
    Renderer part(*file_, s);
    mpi::ImageCompositor compositor(MPI_COMM_WORLD, schedule);
    std::vector<CameraSpec> views = test::hardViews(48, 4);
    // Fewer rows than ranks: empty bands and swap regions.
    CameraSpec flat = views.back();
    flat.width = 48, flat.height = 3;
    views.push_back(flat);
    for (const CameraSpec& c : views) {
      FrameOptions f;
      f.camera = c;
      f.earlyTermination = earlyTermination;
      f.mip = mip;
      Image mine = part.render(f), composited;
      mpi::CompositeStats st;
      compositor.composite(mine, part.partOrder(c), mip, composited, st);
      if (rankOf() != 0) continue;
      if (mip)
        for (size_t i = 0; i < composited.data().size(); i += 4)
          classifyMaximum(tf, composited.data()[i], composited.data()[i + 3],
                          &composited.data()[i]);
      most = std::max(most, test::maxDifference(whole.render(f), composited));
    }
    return most;
  }
  test::TempDir dir_;
  std::string path_;
  std::unique_ptr<format::OctvFile> file_;
};

constexpr mpi::CompositeSchedule kSchedules[] = {mpi::CompositeSchedule::kDirectSend,
                                                 mpi::CompositeSchedule::kBinarySwap};

TEST_F(MpiRender, EveryPathMatchesOneProcessOnTheHardViews) {
  for (RcMethod m : {RcMethod::kTemplate, RcMethod::kBrute, RcMethod::kReference})
    for (mpi::CompositeSchedule sc : kSchedules) {
      const RenderSetup s = test::surfaceSetup(m);
      const float off = worst(s, false, false, sc), on = worst(s, true, false, sc);
      if (rankOf() != 0) continue;
      EXPECT_LE(off, 2e-6f) << rcMethodName(m) << " " << mpi::scheduleName(sc);
      EXPECT_LE(on, 1.0f / 255.0f) << rcMethodName(m) << " " << mpi::scheduleName(sc);
    }
}

// All the blocks in one brick: every other rank's part is empty and renders nothing.
TEST_F(MpiRender, PartsWithNoBlocks) {
  const glm::u32vec3 d(64, 64, 64);
  std::vector<uint8_t> v(size_t(d.x) * d.y * d.z, 0);
  for (uint32_t z = 0; z < d.z; ++z)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t x = 0; x < d.x; ++x) {
        const double r = std::sqrt(
            double((x - 8.0) * (x - 8.0) + (y - 8.0) * (y - 8.0) + (z - 7.0) * (z - 7.0)));
        if (r < 5) v[x + size_t(d.x) * (y + size_t(d.y) * z)] = uint8_t(250 - 40 * r);
      }
  test::MemorySource src(v, d, VoxelType::kUInt8);
  BuildOptions opt;
  opt.brickLog2 = 4;
  opt.levels = 1;
  opt.overwrite = true;
  path_ = dir_.file("corner.octv");
  buildOctreeVolume(src, path_, opt);
  file_ = format::OctvFile::open(path_);
  const RenderSetup s = test::surfaceSetup(RcMethod::kTemplate);
  for (mpi::CompositeSchedule sc : kSchedules) {
    const float off = worst(s, false, false, sc), on = worst(s, true, false, sc);
    if (rankOf() != 0) continue;
    EXPECT_LE(off, 2e-6f) << mpi::scheduleName(sc);
    EXPECT_LE(on, 1.0f / 255.0f) << mpi::scheduleName(sc);
  }
}

TEST_F(MpiRender, TranslucentAndMaximumIntensity) {
  RenderSetup s = test::surfaceSetup(RcMethod::kTemplate);
  s.transferFunction = TransferFunction::preset("translucent", 0, 255);
  for (mpi::CompositeSchedule sc : kSchedules) {
    const float off = worst(s, false, false, sc), on = worst(s, true, false, sc),
                mip = worst(s, true, true, sc);
    if (rankOf() != 0) continue;
    EXPECT_LE(off, 2e-6f) << mpi::scheduleName(sc);
    EXPECT_LE(on, 1.0f / 255.0f) << mpi::scheduleName(sc);
    EXPECT_EQ(mip, 0.0f) << mpi::scheduleName(sc);  // a maximum is exact
  }
}

// The whole run: rank 0's image file equals the one-process run's within 1/255,
// with a turntable, a subvolume and supersampling, both written over the same
// --background (opaque: alpha 1 everywhere).
TEST_F(MpiRender, TheRunWritesTheOneProcessImages) {
  RenderOptions o;
  o.file = path_;
  o.output = dir_.file("frame.exr");
  o.frames = 3;
  o.supersample = 2;
  o.subvolumeLo = glm::ivec3(3, 0, 5);
  o.subvolumeHi = glm::ivec3(60, 50, 58);
  o.frame.camera.width = o.frame.camera.height = 40;
  o.background = Background::opaque(0.2f, 0.4f, 0.6f);
  o.quiet = true;
  o.statsJson = dir_.file("stats.json");
  mpi::renderFramesMpi(o, mpi::CompositeSchedule::kAuto, MPI_COMM_WORLD);
  if (rankOf() != 0) return;
  RenderOptions one = o;
  one.output = dir_.file("one.exr");
  one.statsJson.clear();
  renderFrames(one);
  for (int f = 0; f < 3; ++f) {
    const Image mpiFrame = readImage(framePath(o.output, f, 3));
    EXPECT_LE(test::maxDifference(mpiFrame, readImage(framePath(one.output, f, 3))), 1.0f / 255.0f)
        << "frame " << f;
    const float* corner = mpiFrame.pixel(0, 0);  // outside the subvolume's blocks
    EXPECT_EQ(std::vector<float>(corner, corner + 4), (std::vector<float>{0.2f, 0.4f, 0.6f, 1.0f}));
    for (size_t i = 3; i < mpiFrame.data().size(); i += 4) ASSERT_EQ(mpiFrame.data()[i], 1.0f);
  }
  std::ifstream in(o.statsJson);
  const nlohmann::json j = nlohmann::json::parse(in);
  EXPECT_EQ(j.at("ranks").get<int>(), ranks());
  EXPECT_EQ(j.at("per_rank").size(), size_t(ranks()));
  // Without --memory the ranks of one machine (all of them here) share its default budget.
  EXPECT_EQ(j.at("memory_budget_bytes").get<uint64_t>(), defaultMemoryBudget() / uint64_t(ranks()));
}

// --progressive: coarser levels first, then the chosen one, as one process draws them.
TEST(MpiProgressive, PreviewsThenTheChosenLevel) {
  test::TempDir dir;
  const glm::u32vec3 d(96, 80, 72);
  const std::vector<uint8_t> v = test::blobs(d, 5, {.count = 6, .minRadius = 4});
  test::MemorySource src(v, d, VoxelType::kUInt8);
  BuildOptions opt;
  opt.brickLog2 = 4;
  opt.overwrite = true;  // levels auto: 96 -> 48 -> 24 -> 12
  const std::string path = dir.file("pyramid.octv");
  buildOctreeVolume(src, path, opt);
  RenderOptions o;
  o.file = path;
  o.output = dir.file("mpi.png");
  o.progressive = true;
  o.lod.level = 0;
  o.frame.camera.width = o.frame.camera.height = 64;
  o.quiet = true;
  o.statsJson = dir.file("mpi.json");
  mpi::renderFramesMpi(o, mpi::CompositeSchedule::kAuto, MPI_COMM_WORLD);
  if (rankOf() != 0) return;
  RenderOptions one = o;
  one.output = dir.file("one.png");
  one.statsJson = dir.file("one.json");
  renderFrames(one);
  // PNGs: within one 8-bit step (plus the float rounding of reading it back).
  EXPECT_LE(test::maxDifference(readImage(o.output), readImage(one.output)), 1.0f / 255.0f + 1e-6f);
  std::ifstream a(o.statsJson), b(one.statsJson);
  const nlohmann::json ja = nlohmann::json::parse(a), jb = nlohmann::json::parse(b);
  ASSERT_TRUE(ja.contains("progressive"));
  ASSERT_EQ(ja["progressive"].size(), jb["progressive"].size());
  for (size_t k = 0; k < ja["progressive"].size(); ++k)
    EXPECT_EQ(ja["progressive"][k]["level"], jb["progressive"][k]["level"]);
}

TEST(MpiFailure, OneRanksErrorStopsEveryRank) {
  const int last = ranks() - 1;
  try {
    mpi::together(MPI_COMM_WORLD, [&] {
      if (rankOf() == last) throw FormatError("brick 7 is damaged");
    });
    ADD_FAILURE() << "no rank threw";  // not FAIL(): every rank must reach the next call
  } catch (const FormatError& e) {
    const std::string what = e.what();
    EXPECT_NE(what.find("brick 7 is damaged"), std::string::npos) << what;
    if (rankOf() != last) {
      EXPECT_NE(what.find("rank " + std::to_string(last) + " of " + std::to_string(ranks())),
                std::string::npos)
          << what;
    }
  }
  // And no rank failing is no error.
  EXPECT_NO_THROW(mpi::together(MPI_COMM_WORLD, [] {}));
}

// A brick whose bytes are damaged is read by the rank whose part holds it (and its
// neighbours, for their aprons): the run fails on every rank with exit-worthy
// FormatError, and rank 0 writes no image.
TEST_F(MpiRender, ADamagedBrickFailsEveryRank) {
  uint64_t offset = 0;
  uint32_t bytes = 0;
  for (const format::BrickRef& b : file_->bricks())
    if (b.bytes > bytes) offset = b.offset, bytes = b.bytes;
  ASSERT_GT(bytes, 8u);
  file_.reset();
  {
    std::fstream f(path_, std::ios::in | std::ios::out | std::ios::binary);
    f.seekp(std::streamoff(offset + bytes / 2));
    const char junk[4] = {'\x5a', '\x5a', '\x5a', '\x5a'};
    f.write(junk, 4);
  }
  RenderOptions o;
  o.file = path_;
  o.output = dir_.file("damaged.png");
  o.frame.camera.width = o.frame.camera.height = 32;
  o.quiet = true;
  EXPECT_THROW(mpi::renderFramesMpi(o, mpi::CompositeSchedule::kAuto, MPI_COMM_WORLD), FormatError);
  EXPECT_FALSE(std::filesystem::exists(o.output));
}

}  // namespace
}  // namespace octvol

int main(int argc, char** argv) {
  int provided = 0;
  MPI_Init_thread(&argc, &argv, MPI_THREAD_FUNNELED, &provided);  // as octrender-mpi
  testing::InitGoogleTest(&argc, argv);
  // Every rank must run the same tests in the same order (they call MPI together).
  if (testing::GTEST_FLAG(shuffle)) {
    std::fprintf(stderr,
                 "octvol_mpi_tests: --gtest_shuffle would run the ranks' tests in "
                 "different orders and hang; run without it\n");
    MPI_Finalize();
    return 1;
  }
  // Only rank 0 prints GoogleTest's report; every rank's result sets the exit code.
  if (octvol::rankOf() != 0) {
    testing::TestEventListeners& l = testing::UnitTest::GetInstance()->listeners();
    delete l.Release(l.default_result_printer());
  }
  const int failed = RUN_ALL_TESTS();
  int any = failed;
  MPI_Allreduce(&failed, &any, 1, MPI_INT, MPI_MAX, MPI_COMM_WORLD);
  MPI_Finalize();
  return any;
}
