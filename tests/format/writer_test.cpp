// Writes are atomic: nothing half-written at the target, no stray temporaries,
// and an existing target replaced only when asked. Tables handed over in pieces
// (StreamedTable) give the same bytes as tables handed over whole.
#include "format/writer.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <cstring>
#include <ctime>
#include <filesystem>
#include <glm/geometric.hpp>
#include <stdexcept>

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

// ---- Streamed tables ---------------------------------------------------------------

// Piece sizes, in records, cycled through by a producer: single records, a few, many.
const std::vector<uint64_t> kPieces = {1, 3, 1, 250, 7, 1, 4096, 2, 1, 31};

// Hands `records` over in pieces of kPieces' sizes, starting at `phase` in the cycle;
// `extra` records more (or fewer, when negative) than `records` holds.
template <class T>
format::StreamedTable streamOf(const std::vector<T>& records, size_t phase = 0, int64_t extra = 0) {
  format::StreamedTable s;
  s.count = records.size();
  s.produce = [&records, phase, extra](const format::StreamedTable::Sink& sink) {
    const uint64_t total = uint64_t(int64_t(records.size()) + std::min<int64_t>(extra, 0));
    uint64_t at = 0;
    for (size_t i = phase; at < total; ++i) {
      const uint64_t n = std::min(kPieces[i % kPieces.size()], total - at);
      sink(records.data() + at, n);
      at += n;
    }
    for (int64_t i = 0; i < extra; ++i) sink(records.data(), 1);
  };
  return s;
}

// Whether two files written between `t0` and `t1` (seconds since 1970) are the same
// bytes but for HDF5's object modification times (4-byte seconds, which differ when the
// two writes fall in different seconds): every 4 bytes that read as a time in [t0, t1]
// in both files are left out of the comparison. No table record of these tests reads as
// such a time, so a record out of place still shows.
bool sameBytesBesideTimes(std::vector<uint8_t> a, std::vector<uint8_t> b, time_t t0, time_t t1) {
  if (a.size() != b.size()) return false;
  auto isTime = [&](const std::vector<uint8_t>& f, size_t i) {
    uint32_t v;
    std::memcpy(&v, f.data() + i, 4);
    return v >= uint64_t(t0) && v <= uint64_t(t1);
  };
  for (size_t i = 0; i + 4 <= a.size(); ++i)
    if (a[i] != b[i] && isTime(a, i) && isTime(b, i)) {
      std::memset(a.data() + i, 0, 4);
      std::memset(b.data() + i, 0, 4);
    }
  return a == b;
}

// One level's records as a reader sees them, and what a Writer needs to write them again.
struct LevelCopy {
  format::VolumeLayout layout;
  std::vector<format::Node> nodes;
  std::vector<format::SelectionRecord> selections;
  std::vector<format::BlockRecord> blocks;
  struct Brick {
    glm::u32vec3 at;
    format::CompressedBrick frame;
    bool constant = false;
  };
  std::vector<Brick> bricks;
};

// Every level of `path`, its bricks' frames copied out of the file.
std::vector<LevelCopy> copyLevels(const std::string& path) {
  auto file = format::OctvFile::open(path);
  const std::vector<uint8_t> bytes = test::readFile(path);
  std::vector<LevelCopy> levels;
  for (int k = 0; k < file->levelCount(); ++k) {
    const format::OctvFile& f = file->levelOf(k);
    const format::FileHeader& h = f.header();
    LevelCopy c;
    c.layout.dims = f.dims();
    c.layout.type = f.voxelType();
    c.layout.spacing = {h.spacing[0], h.spacing[1], h.spacing[2]};
    c.layout.sclSlope = h.sclSlope;
    c.layout.sclInter = h.sclInter;
    c.layout.background = h.background;
    c.layout.brickLog2 = h.brickLog2;
    c.layout.leafLog2 = h.leafLog2;
    c.layout.rootLog2 = h.rootLog2;
    c.layout.zstdLevel = int(h.zstdLevel);
    if (k > 0) c.layout.reduction = file->reduction(k);
    c.nodes.assign(f.nodes().begin(), f.nodes().end());
    c.selections.assign(f.selections().begin(), f.selections().end());
    for (const format::SelectionRecord& s : c.selections) {
      EXPECT_EQ(s.blockBegin, c.blocks.size());  // the selections' runs tile the table
      const auto run = f.blocks(s);
      c.blocks.insert(c.blocks.end(), run.begin(), run.end());
    }
    const glm::u32vec3 g = f.brickGrid();
    for (uint64_t i = 0; i < f.bricks().size(); ++i) {
      const format::BrickRef& b = f.bricks()[i];
      if (b.flags & format::kBrickFill) continue;
      LevelCopy::Brick brick;
      brick.at = {uint32_t(i % g.x), uint32_t(i / g.x % g.y), uint32_t(i / g.x / g.y)};
      brick.frame.bytes.assign(bytes.begin() + int64_t(b.offset),
                               bytes.begin() + int64_t(b.offset + b.bytes));
      brick.frame.checksum = b.checksum;
      brick.constant = b.flags & format::kBrickConstant;
      c.bricks.push_back(std::move(brick));
    }
    levels.push_back(std::move(c));
  }
  return levels;
}

// Writes `levels` to `path`, each level's nodes and blocks whole or streamed.
void writeLevels(const std::string& path, const std::vector<LevelCopy>& levels, bool streamed,
                 const std::string& provenance) {
  std::vector<format::VolumeLayout> layouts;
  for (const LevelCopy& c : levels) layouts.push_back(c.layout);
  format::Writer w(path, layouts, false);
  for (size_t k = 0; k < levels.size(); ++k)
    for (const LevelCopy::Brick& b : levels[k].bricks)
      w.putBrick(int(k), b.at, b.frame, b.constant);
  std::vector<format::Tables> tables(levels.size());
  for (size_t k = 0; k < levels.size(); ++k) {
    format::Tables& t = tables[k];
    const LevelCopy& c = levels[k];
    t.selections = c.selections;
    if (streamed) {
      t.streamedNodes = streamOf(c.nodes, k);
      t.streamedBlocks = streamOf(c.blocks, k + 3);
    } else {
      t.nodes = c.nodes;
      t.blocks = c.blocks;
    }
    if (!c.nodes.empty()) {
      t.valueMin = c.nodes[0].min;
      t.valueMax = c.nodes[0].max;
    }
  }
  tables[0].provenanceJson = provenance;
  w.finish(tables);
  w.commit();
}

// A small pyramid built by octbuild's library call: three levels, two selections.
std::string buildPyramid(const test::TempDir& dir) {
  const glm::u32vec3 d(80, 72, 64);
  std::vector<uint8_t> v(size_t(d.x) * d.y * d.z);
  for (uint32_t z = 0; z < d.z; ++z)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t x = 0; x < d.x; ++x) {
        const double r = glm::length(glm::dvec3(x, y, z) - glm::dvec3(40, 36, 32));
        v[x + size_t(d.x) * (y + size_t(d.y) * z)] =
            r < 30 ? uint8_t(40 + (x * 7 + y * 3 + z) % 200) : 0;
      }
  test::MemorySource src(v, d, VoxelType::kUInt8);
  BuildOptions opt;
  opt.levels = 3;
  opt.ranges = {parseRangeSpec("low=30:120"), parseRangeSpec("high=120:255")};
  const std::string path = dir.file("built.octv");
  buildOctreeVolume(src, path, opt);
  return path;
}

TEST(WriterStreamed, PyramidFileIsByteIdenticalAndReadsBack) {
  test::TempDir dir;
  const std::vector<LevelCopy> levels = copyLevels(buildPyramid(dir));
  ASSERT_EQ(levels.size(), 3u);
  for (const LevelCopy& c : levels) {
    EXPECT_GT(c.nodes.size(), 1u);
    EXPECT_GT(c.blocks.size(), 1u);
  }
  EXPECT_GT(levels[0].blocks.size(), kPieces[0] + kPieces[1] + kPieces[2] + kPieces[3]);

  const std::string provenance = R"({"tool":"writer_test"})";
  const time_t t0 = std::time(nullptr);
  writeLevels(dir.file("whole.octv"), levels, false, provenance);
  writeLevels(dir.file("streamed.octv"), levels, true, provenance);
  EXPECT_TRUE(sameBytesBesideTimes(test::readFile(dir.file("whole.octv")),
                                   test::readFile(dir.file("streamed.octv")), t0,
                                   std::time(nullptr)));

  auto file = format::OctvFile::open(dir.file("streamed.octv"));
  ASSERT_EQ(file->levelCount(), 3);
  EXPECT_EQ(file->provenance(), provenance);
  for (int k = 0; k < 3; ++k) {
    const format::OctvFile& f = file->levelOf(k);
    const LevelCopy& c = levels[size_t(k)];
    ASSERT_EQ(f.nodes().size(), c.nodes.size());
    EXPECT_EQ(std::memcmp(f.nodes().data(), c.nodes.data(), c.nodes.size() * sizeof(format::Node)),
              0);
    std::vector<format::BlockRecord> blocks;
    for (const format::SelectionRecord& s : f.selections()) {
      const auto run = f.blocks(s);
      blocks.insert(blocks.end(), run.begin(), run.end());
    }
    ASSERT_EQ(blocks.size(), c.blocks.size());
    EXPECT_EQ(
        std::memcmp(blocks.data(), c.blocks.data(), c.blocks.size() * sizeof(format::BlockRecord)),
        0);
    std::vector<uint8_t> a(f.brickBytes());
    for (const LevelCopy::Brick& b : c.bricks) f.readBrick(f.brickIndex(b.at), a.data());
  }
}

// Tables larger than the writer's 4 MiB buffer, of records no two alike, so that a piece
// written at a wrong place, twice or not at all changes the file: the pieces include one
// larger than the buffer, and a table of level 1 is streamed with no records.
TEST(WriterStreamed, LargeTablesAreByteIdentical) {
  test::TempDir dir;
  format::VolumeLayout l0 = smallLayout();
  l0.dims = {40, 40, 40};
  l0.rootLog2 = 6;
  format::VolumeLayout l1 = l0;
  l1.dims = {20, 20, 20};
  l1.rootLog2 = 5;
  std::vector<format::Node> nodes(700001);
  for (size_t i = 0; i < nodes.size(); ++i)
    nodes[i] = format::Node{float(i), float(i) + 0.5f, uint32_t(i * 3), uint32_t(i % 7)};
  std::vector<format::BlockRecord> blocks(300007);
  for (size_t i = 0; i < blocks.size(); ++i)
    blocks[i] = format::BlockRecord{uint32_t(i), uint32_t(i * 5), uint32_t(~i), uint8_t(i), {}};
  const std::vector<format::BlockRecord> none;
  // Pieces: single records, a few, one of 6 MiB, then the rest in small ones.
  auto pieces = [](const auto& records) {
    format::StreamedTable s;
    s.count = records.size();
    s.produce = [&records](const format::StreamedTable::Sink& sink) {
      const uint64_t sizes[] = {1, 1, 2, 5, (6u << 20) / sizeof(records[0]), 1, 999};
      uint64_t at = 0;
      for (size_t i = 0; at < records.size(); ++i) {
        const uint64_t n = std::min<uint64_t>(i < 7 ? sizes[i] : 4321, records.size() - at);
        sink(records.data() + at, n);
        at += n;
      }
    };
    return s;
  };
  const time_t t0 = std::time(nullptr);
  for (bool streamed : {false, true}) {
    format::Writer w(dir.file(streamed ? "streamed.octv" : "whole.octv"), {l0, l1}, false);
    std::vector<format::Tables> t(2);
    t[0].provenanceJson = "{}";
    if (streamed) {
      t[0].streamedNodes = pieces(nodes);
      t[0].streamedBlocks = pieces(blocks);
      t[1].streamedNodes = streamOf(nodes);
      t[1].streamedBlocks = pieces(none);
    } else {
      t[0].nodes = nodes;
      t[0].blocks = blocks;
      t[1].nodes = nodes;
    }
    w.finish(t);
    w.commit();
  }
  const std::vector<uint8_t> whole = test::readFile(dir.file("whole.octv"));
  EXPECT_GT(whole.size(), 2 * nodes.size() * sizeof(format::Node));
  EXPECT_TRUE(sameBytesBesideTimes(whole, test::readFile(dir.file("streamed.octv")), t0,
                                   std::time(nullptr)));
}

// A producer that hands over other than `count` records, or throws: finish() fails,
// and nothing is left in the folder.
TEST(WriterStreamed, WrongCountOrThrowingProducerLeavesNothing) {
  test::TempDir dir;
  const std::vector<LevelCopy> levels = copyLevels(buildPyramid(dir));
  std::filesystem::remove(dir.file("built.octv"));
  for (const LevelCopy& c : levels) {
    ASSERT_GT(c.nodes.size(), 4u);  // so that a producer hands over at least three pieces
    ASSERT_GT(c.blocks.size(), 4u);
  }
  struct ProducerFailed : std::runtime_error {
    using std::runtime_error::runtime_error;
  };
  for (int level : {0, 2})
    for (int which = 0; which < 2; ++which)
      for (int64_t extra : {-1, 1, 1000, 0}) {
        SCOPED_TRACE("level " + std::to_string(level) + (which ? " blocks" : " nodes") + " extra " +
                     std::to_string(extra));
        {
          std::vector<format::VolumeLayout> layouts;
          for (const LevelCopy& c : levels) layouts.push_back(c.layout);
          format::Writer w(dir.file("x.octv"), layouts, false);
          std::vector<format::Tables> t(levels.size());
          for (size_t k = 0; k < levels.size(); ++k) {
            t[k].nodes = levels[k].nodes;
            t[k].blocks = levels[k].blocks;
            t[k].selections = levels[k].selections;
          }
          format::Tables& bad = t[size_t(level)];
          format::StreamedTable& s = which ? bad.streamedBlocks : bad.streamedNodes;
          if (which) {
            s = streamOf(levels[size_t(level)].blocks, 0, extra);
            bad.blocks.clear();
          } else {
            s = streamOf(levels[size_t(level)].nodes, 0, extra);
            bad.nodes.clear();
          }
          if (extra == 0) {
            // Throws on the third piece, after two have been taken.
            auto inner = s.produce;
            s.produce = [inner](const format::StreamedTable::Sink& sink) {
              int pieces = 0;
              inner([&](const void* records, uint64_t count) {
                if (++pieces == 3) throw ProducerFailed("no more records");
                sink(records, count);
              });
            };
            EXPECT_THROW(w.finish(t), ProducerFailed);
          } else {
            try {
              w.finish(t);
              ADD_FAILURE() << "finish() took a table of the wrong length";
            } catch (const FormatError& e) {
              EXPECT_NE(std::string(e.what()).find("internal"), std::string::npos) << e.what();
              EXPECT_NE(std::string(e.what()).find(which ? "blocks" : "nodes"), std::string::npos)
                  << e.what();
            }
          }
          EXPECT_FALSE(fs::exists(dir.file("x.octv")));
        }
        EXPECT_TRUE(fs::is_empty(dir.path()));
      }
}

}  // namespace
}  // namespace octvol
