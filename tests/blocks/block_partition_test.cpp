// Parts for sort-last rendering: a partition of the bricks into boxes, balanced by
// the blocks' cost, ordered front to back for any view; and the parts' images,
// composited in that order, give the one-process image (in one process here; the
// MPI transport is tested in tests/mpi/).
#include "lib/blocks/block_partition.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <numeric>
#include <random>

#include "format/reader.h"
#include "lib/build/builder.h"
#include "lib/image/composite.h"
#include "lib/rc/renderer.h"
#include "tests/memory_source.h"
#include "tests/scenes.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

std::vector<format::BlockRecord> gridOfBlocks(const glm::ivec3& bricks, int brickLog2,
                                              const std::function<int(const glm::ivec3&)>& per) {
  std::vector<format::BlockRecord> out;
  for (int z = 0; z < bricks.z; ++z)
    for (int y = 0; y < bricks.y; ++y)
      for (int x = 0; x < bricks.x; ++x)
        for (int k = 0; k < per({x, y, z}); ++k) {
          format::BlockRecord r{};
          r.x = uint32_t(x << brickLog2);
          r.y = uint32_t(y << brickLog2);
          r.z = uint32_t(z << brickLog2);
          r.log2Size = uint8_t(brickLog2);
          out.push_back(r);
        }
  return out;
}

ClipBox wholeClip(const glm::ivec3& bricks, int brickLog2) {
  return {glm::vec3(-0.5f), glm::vec3(bricks << brickLog2) - 0.5f};
}

TEST(BlockPartition, EveryBrickInExactlyOnePartAndCostsAddUp) {
  const glm::ivec3 grid(5, 3, 7);
  for (int parts : {1, 2, 3, 4, 5, 7, 8, 13}) {
    const auto blocks = gridOfBlocks(grid, 3, [](const glm::ivec3& b) { return (b.x + b.z) % 3; });
    const BlockPartition p(blocks, wholeClip(grid, 3), 3, grid, parts);
    ASSERT_EQ(p.parts(), parts);
    for (int z = 0; z < grid.z; ++z)
      for (int y = 0; y < grid.y; ++y)
        for (int x = 0; x < grid.x; ++x) {
          int holders = 0, holder = -1;
          for (int i = 0; i < parts; ++i)
            if (p.box(i).contains({x, y, z})) ++holders, holder = i;
          ASSERT_EQ(holders, 1) << "brick " << x << "," << y << "," << z << " parts " << parts;
          EXPECT_EQ(p.partOf({x, y, z}), holder);
        }
    double sum = 0;
    for (int i = 0; i < parts; ++i) sum += p.cost(i);
    EXPECT_DOUBLE_EQ(sum, double(blocks.size()) * (512.0 + BlockPartition::kBlockCost));
  }
}

// Balanced by what is there, not by space: all the blocks in one corner are still
// shared out evenly.
TEST(BlockPartition, BalancesTheBlocksNotTheSpace) {
  const glm::ivec3 grid(16, 16, 16);
  const auto blocks = gridOfBlocks(grid, 4, [](const glm::ivec3& b) {
    return b.x < 4 && b.y < 4 && b.z < 4 ? 1 : 0;  // 64 bricks in one corner of 4096
  });
  for (int parts : {2, 4, 8}) {
    const BlockPartition p(blocks, wholeClip(grid, 4), 4, grid, parts);
    double most = 0, total = 0;
    for (int i = 0; i < parts; ++i) most = std::max(most, p.cost(i)), total += p.cost(i);
    EXPECT_DOUBLE_EQ(most, total / parts) << parts << " parts";
  }
}

// Any two parts are separated by a cut, and the order puts first the one on the
// side that rays along the direction enter first.
TEST(BlockPartition, OrderPutsTheEnteredSideFirst) {
  const glm::ivec3 grid(9, 6, 11);
  const auto blocks = gridOfBlocks(grid, 3, [](const glm::ivec3& b) { return 1 + (b.y & 1); });
  std::mt19937 rng(7);
  std::normal_distribution<double> n01;
  for (int parts : {2, 3, 6, 8}) {
    const BlockPartition p(blocks, wholeClip(grid, 3), 3, grid, parts);
    for (int t = 0; t < 50; ++t) {
      glm::dvec3 d(n01(rng), n01(rng), n01(rng));
      if (t < 6) d = glm::dvec3(0), d[t / 2] = t % 2 ? -1 : 1;
      const std::vector<int> order = p.frontToBack(RaySource{d, std::nullopt});
      ASSERT_EQ(order.size(), size_t(parts));
      for (size_t i = 0; i < order.size(); ++i)
        for (size_t j = i + 1; j < order.size(); ++j) {
          const BrickBox &a = p.box(order[i]), &b = p.box(order[j]);
          if (a.empty() || b.empty()) continue;
          bool separated = false;
          for (int ax = 0; ax < 3; ++ax)
            separated = separated || (a.hi[ax] <= b.lo[ax] && d[ax] >= 0) ||
                        (b.hi[ax] <= a.lo[ax] && d[ax] <= 0);
          EXPECT_TRUE(separated) << "parts " << order[i] << " before " << order[j];
        }
    }
  }
}

TEST(BlockPartition, ABoxOfOneBrickLeavesTheOtherPartsEmpty) {
  const glm::ivec3 grid(1, 1, 1);
  const auto blocks = gridOfBlocks(grid, 5, [](const glm::ivec3&) { return 1; });
  const BlockPartition p(blocks, wholeClip(grid, 5), 5, grid, 3);
  EXPECT_FALSE(p.box(0).empty());
  EXPECT_TRUE(p.box(1).empty());
  EXPECT_TRUE(p.box(2).empty());
  EXPECT_EQ(p.frontToBack(RaySource{{1, 1, 1}, std::nullopt}).size(), 3u);
}

// Renders part by part and composites the parts in the view's order.
Image compositeOfParts(const format::OctvFile& file, RenderSetup s, const FrameOptions& f,
                       int parts) {
  Image out;
  std::vector<Image> images{size_t(parts)};
  std::vector<int> order;
  for (int i = 0; i < parts; ++i) {
    s.share = BlockShare{i, parts};
    Renderer r(file, s);
    images[size_t(i)] = r.render(f);
    if (i == 0) order = r.partOrder(f.camera);
  }
  out = images[size_t(order[0])];
  const size_t pixels = size_t(out.width()) * out.height();
  for (size_t k = 1; k < order.size(); ++k) {
    const float* other = images[size_t(order[k])].data().data();
    if (f.mip)
      combineMaximum(out.data().data(), other, pixels);
    else
      compositeUnder(out.data().data(), other, pixels);
  }
  if (f.mip)
    for (size_t p = 0; p < pixels; ++p) {
      float* px = &out.data()[4 * p];
      classifyMaximum(s.transferFunction, px[0], px[3], px);
    }
  return out;
}

class PartitionedRender : public testing::Test {
 protected:
  void SetUp() override {
    path_ = dir_.file("parts.octv");
    test::buildPartsScene(path_, 0);
    file_ = format::OctvFile::open(path_);
  }
  // The largest difference from the one-process image over the hard views.
  float worst(RenderSetup s, bool earlyTermination, bool mip, int parts) {
    float most = 0;
    for (const CameraSpec& c : test::hardViews(48, 4)) {
      FrameOptions f;
      f.camera = c;
      f.earlyTermination = earlyTermination;
      f.mip = mip;
      Renderer one(*file_, s);
      const Image a = one.render(f), b = compositeOfParts(*file_, s, f, parts);
      most = std::max(most, test::maxDifference(a, b));
    }
    return most;
  }
  test::TempDir dir_;
  std::string path_;
  std::unique_ptr<format::OctvFile> file_;
};

TEST_F(PartitionedRender, PartsCompositeToTheWholeImage) {
  for (RcMethod m : {RcMethod::kTemplate, RcMethod::kBrute, RcMethod::kReference})
    for (int parts : {2, 3, 8}) {
      RenderSetup s = test::surfaceSetup(m);
      EXPECT_LE(worst(s, false, false, parts), 2e-6f) << rcMethodName(m) << " " << parts;
      EXPECT_LE(worst(s, true, false, parts), 1.0f / 255.0f) << rcMethodName(m) << " " << parts;
    }
}

TEST_F(PartitionedRender, TranslucentAndMaximumIntensity) {
  RenderSetup s = test::surfaceSetup(RcMethod::kTemplate);
  s.transferFunction = TransferFunction::preset("translucent", 0, 255);
  for (int parts : {2, 4}) {
    EXPECT_LE(worst(s, false, false, parts), 2e-6f) << parts;
    EXPECT_LE(worst(s, true, false, parts), 1.0f / 255.0f) << parts;
    EXPECT_EQ(worst(s, true, true, parts), 0.0f) << parts;  // a maximum is exact
  }
}

}  // namespace
}  // namespace octvol
