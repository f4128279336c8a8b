// The stored octree: every node's min/max is exactly its subtree's, homogeneous
// subtrees are single nodes, children follow their parent.
#include "lib/octree/node_table.h"

#include <gtest/gtest.h>

#include <cmath>
#include <limits>

#include "format/reader.h"
#include "lib/build/builder.h"
#include "tests/memory_source.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

template <class T>
void checkTree(const std::vector<T>& v, const glm::u32vec3& d, VoxelType type) {
  test::TempDir dir;
  test::MemorySource src(v, d, type);
  BuildOptions opt;
  opt.nan = NanPolicy::kEmpty;
  buildOctreeVolume(src, dir.file("t.octv"), opt);
  auto f = format::OctvFile::open(dir.file("t.octv"));
  const auto nodes = f->nodes();
  const uint32_t leaf = 1u << f->header().leafLog2;
  struct Item {
    uint32_t index;
    glm::u32vec3 origin;
    uint32_t size;
  };
  std::vector<Item> stack{{0, glm::u32vec3(0), 1u << f->header().rootLog2}};
  size_t visited = 0;
  while (!stack.empty()) {
    const Item it = stack.back();
    stack.pop_back();
    ++visited;
    const format::Node& n = nodes[it.index];
    float mn = std::numeric_limits<float>::infinity(), mx = -mn;
    uint64_t inVolume = 0, nans = 0;
    for (uint32_t z = it.origin.z; z < std::min(it.origin.z + it.size, d.z); ++z)
      for (uint32_t y = it.origin.y; y < std::min(it.origin.y + it.size, d.y); ++y)
        for (uint32_t x = it.origin.x; x < std::min(it.origin.x + it.size, d.x); ++x) {
          const float s = float(v[x + size_t(d.x) * (y + size_t(d.y) * z)]);
          ++inVolume;
          if (std::isnan(s))
            ++nans;
          else
            mn = std::min(mn, s), mx = std::max(mx, s);
        }
    if (inVolume == 0) {
      EXPECT_TRUE(n.flags & format::kNodeOutside);
      EXPECT_EQ(n.firstChild, format::kNoChildren);
      continue;
    }
    EXPECT_FALSE(n.flags & format::kNodeOutside);
    if (nans == inVolume) {
      EXPECT_TRUE(n.flags & format::kNodeAllNaN);
    } else {
      EXPECT_EQ(n.min, mn) << "node " << it.index;
      EXPECT_EQ(n.max, mx) << "node " << it.index;
    }
    EXPECT_EQ(bool(n.flags & format::kNodeHasNaN), nans > 0);
    const bool homogeneous = nans == 0 && mn == mx;
    EXPECT_EQ(bool(n.flags & format::kNodeHomogeneous), homogeneous);
    if (homogeneous || it.size == leaf || nans == inVolume) {
      EXPECT_EQ(n.firstChild, format::kNoChildren) << "a leaf of the sparse tree has children";
      continue;
    }
    ASSERT_NE(n.firstChild, format::kNoChildren) << "a mixed node above leaf size is a leaf";
    EXPECT_GT(n.firstChild, it.index);
    const uint32_t h = it.size / 2;
    for (int c = 0; c < 8; ++c)
      stack.push_back(
          {f->child(it.index, c), it.origin + glm::u32vec3(c & 1, c >> 1 & 1, c >> 2 & 1) * h, h});
  }
  EXPECT_EQ(visited, nodes.size()) << "nodes unreachable from the root";
}

TEST(NodeTable, MinMaxExactOnRandomSparseVolume) {
  const glm::u32vec3 d(45, 70, 33);
  std::vector<uint8_t> v = test::randomBytes(size_t(d.x) * d.y * d.z, 8);
  for (size_t i = 0; i < v.size(); ++i)
    if (i % 7 != 0 || (i / d.x) % d.y < 30) v[i] = 0;
  checkTree(v, d, VoxelType::kUInt8);
}

TEST(NodeTable, HomogeneousVolumeIsOneNodePerLevelAtMost) {
  const glm::u32vec3 d(64, 64, 64);
  std::vector<int16_t> v(size_t(64) * 64 * 64, int16_t(-7));
  checkTree(v, d, VoxelType::kInt16);
  test::TempDir dir;
  test::MemorySource src(v, d, VoxelType::kInt16);
  buildOctreeVolume(src, dir.file("h.octv"), {});
  auto f = format::OctvFile::open(dir.file("h.octv"));
  EXPECT_EQ(f->nodes().size(), 1u);
  EXPECT_TRUE(f->nodes()[0].flags & format::kNodeHomogeneous);
}

TEST(NodeTable, NonCubicAndNaN) {
  const glm::u32vec3 d(3, 100, 9);
  std::vector<float> v(size_t(d.x) * d.y * d.z);
  for (size_t i = 0; i < v.size(); ++i) v[i] = float(i % 17) * 0.5f;
  for (size_t i = 0; i < 200; ++i) v[i] = std::nanf("");  // a wholly NaN corner
  checkTree(v, d, VoxelType::kFloat32);
}

TEST(NodeTable, LeafRangeMerge) {
  LeafRange a{1, 2, 0}, b{-3, 0, 2},
      c{std::numeric_limits<float>::infinity(), -std::numeric_limits<float>::infinity(), 2};
  LeafRange m = a;
  m.merge(b);
  EXPECT_EQ(m.min, -3);
  EXPECT_EQ(m.max, 2);
  EXPECT_EQ(m.nan, 1);
  LeafRange n = c;
  n.merge(c);
  EXPECT_EQ(n.nan, 2);
  EXPECT_FALSE(n.hasValue());
}

}  // namespace
}  // namespace octvol
