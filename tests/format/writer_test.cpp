// Writes are atomic: nothing half-written at the target, no stray temporaries,
// and an existing target replaced only when asked.
#include "format/writer.h"

#include <gtest/gtest.h>

#include <filesystem>

#include "format/error.h"
#include "format/reader.h"
#include "lib/build/builder.h"
#include "tests/memory_source.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

namespace fs = std::filesystem;

format::VolumeLayout smallLayout() {
  format::VolumeLayout l;
  l.dims = {10, 10, 10};
  l.rootLog2 = 5;
  return l;
}

TEST(Writer, AbandonedWriterLeavesNothing) {
  test::TempDir dir;
  {
    format::Writer w(dir.file("x.octv"), smallLayout(), false);
    std::vector<uint8_t> brick(32 * 32 * 32, 7);
    format::CompressedBrick frame;
    format::compressBrick(brick.data(), brick.size(), 3, frame);
    w.putBrick({0, 0, 0}, frame, true);
  }  // destroyed before finish/commit, as on an exception
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

TEST(Writer, FinishedButUncommittedLeavesNothing) {
  test::TempDir dir;
  {
    format::Writer w(dir.file("x.octv"), smallLayout(), false);
    format::Tables t;
    t.nodes.push_back(format::Node{0, 0, format::kNoChildren, format::kNodeHomogeneous});
    w.finish(t);
  }
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

TEST(Writer, ExistingTargetNeedsOverwrite) {
  test::TempDir dir;
  test::writeFile(dir.file("x.octv"), std::vector<uint8_t>{1, 2, 3});
  EXPECT_THROW(format::Writer(dir.file("x.octv"), smallLayout(), false), IoError);
  EXPECT_EQ(test::readFile(dir.file("x.octv")), (std::vector<uint8_t>{1, 2, 3}));
  const glm::u32vec3 d(10, 10, 10);
  std::vector<uint8_t> v(1000, 9);
  test::MemorySource src(v, d, VoxelType::kUInt8);
  BuildOptions opt;
  EXPECT_THROW(buildOctreeVolume(src, dir.file("x.octv"), opt), IoError);
  opt.overwrite = true;
  buildOctreeVolume(src, dir.file("x.octv"), opt);
  EXPECT_NO_THROW(format::OctvFile::open(dir.file("x.octv")));
  EXPECT_EQ(std::distance(fs::directory_iterator(dir.path()), fs::directory_iterator()), 1);
}

TEST(Writer, UnwritablePlacesAreIoErrors) {
  test::TempDir dir;
  EXPECT_THROW(format::Writer(dir.file("no/such/folder/x.octv"), smallLayout(), false), IoError);
  EXPECT_THROW(format::Writer(dir.path().string(), smallLayout(), true), IoError);
}

TEST(Writer, ReplacingKeepsOpenReadersOnTheOldFile) {
  test::TempDir dir;
  const glm::u32vec3 d(16, 16, 16);
  std::vector<uint8_t> a(4096, 1), b(4096, 2);
  test::MemorySource sa(a, d, VoxelType::kUInt8), sb(b, d, VoxelType::kUInt8);
  BuildOptions opt;
  opt.overwrite = true;
  buildOctreeVolume(sa, dir.file("v.octv"), opt);
  auto before = format::OctvFile::open(dir.file("v.octv"));
  buildOctreeVolume(sb, dir.file("v.octv"), opt);
  auto after = format::OctvFile::open(dir.file("v.octv"));
  EXPECT_EQ(before->header().valueMax, 1.0);
  EXPECT_EQ(after->header().valueMax, 2.0);
  std::vector<uint8_t> buf(before->brickBytes());
  before->readBrick(0, buf.data());
  EXPECT_EQ(buf[0], 1);
}

}  // namespace
}  // namespace octvol
