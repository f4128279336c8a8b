// format::forEachChunk reads the chunk B-tree itself: it must find every chunk HDF5
// itself reports, at the same address and size, over a tree several levels deep, and
// say so (false) rather than guess when pointed at something that is not a chunked
// dataset's header.
#include "format/chunk_index.h"

#include <gtest/gtest.h>
#include <hdf5.h>

#include <map>
#include <tuple>

#include "format/layout.h"
#include "lib/build/builder.h"
#include "tests/memory_source.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

using Offset = std::tuple<uint64_t, uint64_t, uint64_t>;

// A volume whose 8^3 bricks are mostly stored: thousands of chunks, a B-tree of several levels.
std::string buildManyBricks(const test::TempDir& dir) {
  const glm::u32vec3 d(120, 96, 80);
  std::vector<uint8_t> v(size_t(d.x) * d.y * d.z);
  for (size_t i = 0; i < v.size(); ++i)
    v[i] = uint8_t((i * 2654435761u >> 9) % 7 == 0 ? 0 : i % 251);
  test::MemorySource src(v, d, VoxelType::kUInt8);
  BuildOptions opt;
  opt.brickLog2 = 3;
  opt.levels = 1;
  const std::string path = dir.file("many.octv");
  buildOctreeVolume(src, path, opt);
  return path;
}

TEST(ChunkIndex, FindsWhatHdf5Reports) {
  test::TempDir dir;
  const std::string path = buildManyBricks(dir);
  hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  hid_t ds = H5Dopen2(file, "voxels", H5P_DEFAULT);
  ASSERT_GE(ds, 0);
  H5O_info_t info;
  ASSERT_GE(H5Oget_info2(ds, &info, H5O_INFO_BASIC), 0);
  hsize_t chunks = 0;
  hid_t space = H5Dget_space(ds);
  ASSERT_GE(H5Dget_num_chunks(ds, space, &chunks), 0);
  H5Sclose(space);
  std::map<Offset, format::ChunkLocation> found;
  ASSERT_TRUE(format::forEachChunk(path, format::kUserBlockSize, info.addr,
                                   [&](const format::ChunkLocation& c) {
                                     found[{c.offset[0], c.offset[1], c.offset[2]}] = c;
                                   }));
  EXPECT_GT(chunks, 1000u);
  EXPECT_EQ(found.size(), chunks);
  size_t checked = 0;
  for (const auto& [offset, c] : found) {
    hsize_t at[3] = {std::get<0>(offset), std::get<1>(offset), std::get<2>(offset)};
    unsigned mask = 99;
    haddr_t addr = HADDR_UNDEF;
    hsize_t size = 0;
    ASSERT_GE(H5Dget_chunk_info_by_coord(ds, at, &mask, &addr, &size), 0);
    EXPECT_EQ(c.address, addr);
    EXPECT_EQ(c.bytes, size);
    EXPECT_EQ(c.filterMask, mask);
    if (++checked == 400) break;  // each query walks the whole tree: a sample is enough
  }
  H5Dclose(ds);
  H5Fclose(file);
}

TEST(ChunkIndex, RefusesWhatIsNotAChunkedDatasetHeader) {
  test::TempDir dir;
  const std::string path = buildManyBricks(dir);
  hid_t file = H5Fopen(path.c_str(), H5F_ACC_RDONLY, H5P_DEFAULT);
  ASSERT_GE(file, 0);
  hid_t nodes = H5Dopen2(file, "octree/nodes", H5P_DEFAULT);  // contiguous, not chunked
  H5O_info_t info;
  ASSERT_GE(H5Oget_info2(nodes, &info, H5O_INFO_BASIC), 0);
  size_t calls = 0;
  auto count = [&](const format::ChunkLocation&) { ++calls; };
  EXPECT_FALSE(format::forEachChunk(path, format::kUserBlockSize, info.addr, count));
  EXPECT_FALSE(format::forEachChunk(path, format::kUserBlockSize, info.addr + 8, count));
  EXPECT_FALSE(format::forEachChunk(path, 0, info.addr, count));  // wrong base: no superblock
  EXPECT_EQ(calls, 0u);
  H5Dclose(nodes);
  H5Fclose(file);
}

}  // namespace
}  // namespace octvol
