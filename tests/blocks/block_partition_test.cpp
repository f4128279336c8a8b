// Parts for sort-last rendering: a partition of the bricks into boxes, balanced by
// the blocks' cost, ordered front to back for any view (parallel or from an eye);
// and the parts' images, composited in that order, give the one-process image (in
// one process here; the MPI transport is tested in tests/mpi/).
#include "lib/blocks/block_partition.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <glm/geometric.hpp>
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

// From an eye (perspective), every ray meets the parts in their order: for eyes
// outside the grid, inside it, on the cuts themselves (each part box's faces, the
// planes 8 c - 0.5) and within half a voxel of them, a ray's parts sorted by where
// it enters them come in the order frontToBack gives.
TEST(BlockPartition, RaysFromAnEyeMeetThePartsInTheirOrder) {
  const glm::ivec3 grid(9, 6, 11);
  const auto blocks = gridOfBlocks(grid, 3, [](const glm::ivec3& b) { return 1 + (b.y & 1); });
  const glm::dvec3 gridLo(-0.5), gridHi = glm::dvec3(grid * 8) - 0.5;
  std::mt19937_64 rng(11);
  std::uniform_real_distribution<double> u(0, 1);
  std::normal_distribution<double> n01;
  size_t pairs = 0;
  for (int parts : {2, 3, 6, 8}) {
    const BlockPartition p(blocks, wholeClip(grid, 3), 3, grid, parts);
    std::vector<glm::dvec3> lo, hi;
    for (int i = 0; i < parts; ++i) {
      lo.push_back(glm::dvec3(p.box(i).lo * 8) - 0.5);
      hi.push_back(glm::dvec3(p.box(i).hi * 8) - 0.5);
    }
    std::vector<glm::dvec3> eyes = {glm::dvec3(-30, 20, 40), glm::dvec3(100, -5, 44),
                                    glm::dvec3(35, 23.5, 200)};
    for (int e = 0; e < 6; ++e)
      eyes.push_back(gridLo + glm::dvec3(u(rng), u(rng), u(rng)) * (gridHi - gridLo));
    for (int i = 0; i < parts; ++i) {  // on a part's faces: on the cuts beside it
      eyes.push_back(
          glm::dvec3(lo[size_t(i)].x, 0.5 * (lo[size_t(i)].y + hi[size_t(i)].y), hi[size_t(i)].z));
      eyes.push_back(hi[size_t(i)]);
      eyes.push_back(hi[size_t(i)] + 0.25);  // between the cut and the voxel boundary 8 c
    }
    for (const glm::dvec3& eye : eyes) {
      const std::vector<int> order = p.frontToBack(RaySource{{0, 0, 1}, eye});
      ASSERT_EQ(order.size(), size_t(parts));
      std::vector<size_t> position(order.size());
      for (size_t k = 0; k < order.size(); ++k) position[size_t(order[k])] = k;
      for (int r = 0; r < 400; ++r) {
        const glm::dvec3 d =
            r % 2 ? glm::dvec3(n01(rng), n01(rng), n01(rng))
                  : gridLo + glm::dvec3(u(rng), u(rng), u(rng)) * (gridHi - gridLo) - eye;
        std::vector<std::pair<double, int>> hits;
        for (int i = 0; i < parts; ++i) {
          // The ray eye + t d, t >= 0, inside the part's box (half-open, as parts own
          // samples: a ray in its high face is not in it), for more than a
          // graze (an edge or a corner holds no sample of both).
          double t0 = 0, t1 = 1e300;
          for (int a = 0; a < 3; ++a) {
            if (d[a] == 0) {
              if (eye[a] < lo[size_t(i)][a] || eye[a] >= hi[size_t(i)][a]) t1 = -1;
              continue;
            }
            double s0 = (lo[size_t(i)][a] - eye[a]) / d[a], s1 = (hi[size_t(i)][a] - eye[a]) / d[a];
            if (s0 > s1) std::swap(s0, s1);
            t0 = std::max(t0, s0);
            t1 = std::min(t1, s1);
          }
          if ((t1 - t0) * glm::length(d) > 1e-6) hits.push_back({t0, i});
        }
        std::sort(hits.begin(), hits.end());
        for (size_t h = 1; h < hits.size(); ++h, ++pairs)
          EXPECT_LT(position[size_t(hits[h - 1].second)], position[size_t(hits[h].second)])
              << parts << " parts, eye " << eye.x << "," << eye.y << "," << eye.z << ": part "
              << hits[h - 1].second << " is met before part " << hits[h].second;
      }
    }
  }
  EXPECT_GT(pairs, 5000u) << "rays should cross several parts";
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
  float worst(RenderSetup s, bool earlyTermination, bool mip, int parts, double fov = 0) {
    float most = 0;
    for (const CameraSpec& c : test::hardViews(48, 4)) {
      FrameOptions f;
      f.camera = c;
      f.camera.fieldOfViewDeg = fov;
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

// Under perspective the parts are ordered from the eye (Renderer::partOrder), and
// composited in that order they still give the one-process image: exactly but for
// rounding without early termination, within 1/255 with it (each part stops on its
// own); a maximum is exact. 60 degrees puts the eye two radii from the centre, 150
// degrees 3.5% of a radius off the bounding sphere, where rays cross the cuts at
// steep angles.
TEST_F(PartitionedRender, PartsCompositeToTheWholeImageUnderPerspective) {
  for (const auto& [fov, parts] : {std::pair{60.0, 8}, std::pair{150.0, 3}}) {
    SCOPED_TRACE(testing::Message() << "field of view " << fov << ", " << parts << " parts");
    RenderSetup s = test::surfaceSetup(RcMethod::kTemplate);
    EXPECT_LE(worst(s, false, false, parts, fov), 2e-6f);
    EXPECT_LE(worst(s, true, false, parts, fov), 1.0f / 255.0f);
    EXPECT_EQ(worst(s, true, true, parts, fov), 0.0f);
    s.transferFunction = TransferFunction::preset("translucent", 0, 255);
    EXPECT_LE(worst(s, false, false, parts, fov), 2e-6f);
  }
}

}  // namespace
}  // namespace octvol
