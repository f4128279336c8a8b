// The reader checks what it must at open and per brick, and reports damage as
// FormatError: never a crash, a hang, or a wrong voxel without an error.
#include "format/reader.h"

#include <gtest/gtest.h>
#include <xxhash.h>

#include <cstring>

#include "format/error.h"
#include "format/version.h"
#include "lib/build/builder.h"
#include "tests/memory_source.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

class ReaderTest : public testing::Test {
 protected:
  void SetUp() override {
    const glm::u32vec3 d(40, 36, 70);
    voxels_ = test::randomBytes(size_t(d.x) * d.y * d.z, 3);
    for (size_t i = 0; i < voxels_.size() / 2; ++i) voxels_[i] = 0;  // fill bricks too
    test::MemorySource src(voxels_, d, VoxelType::kUInt8);
    BuildOptions opt;
    opt.ranges = {parseRangeSpec("a=100:200")};
    buildOctreeVolume(src, path(), opt);
    bytes_ = test::readFile(path());
  }
  std::string path() const { return dir_.file("good.octv"); }
  std::string write(const std::vector<uint8_t>& b, const std::string& name) const {
    test::writeFile(dir_.file(name), b);
    return dir_.file(name);
  }
  // Reads every table entry and every brick, as a renderer might.
  static void readEverything(const format::OctvFile& f) {
    std::vector<uint8_t> buf(f.brickBytes());
    for (uint64_t i = 0; i < f.bricks().size(); ++i) f.readBrick(i, buf.data());
    for (const auto& s : f.selections()) (void)f.blocks(s);
    std::vector<uint32_t> stack{0};
    while (!stack.empty()) {
      uint32_t n = stack.back();
      stack.pop_back();
      for (int c = 0; c < 8; ++c)
        if (uint32_t k = f.child(n, c); k != format::kNoChildren) stack.push_back(k);
    }
  }
  // Makes table t's checksum match its (edited) bytes again, then the header's.
  void rewriteTableChecksum(std::vector<uint8_t>& b, format::TableIndex t) const {
    format::FileHeader h;
    std::memcpy(&h, b.data(), sizeof(h));
    const format::TableRef* refs[] = {&h.nodes, &h.bricks, &h.selections, &h.blocks, &h.provenance};
    uint64_t sum = XXH3_64bits(b.data() + refs[t]->offset, refs[t]->bytes);
    std::memcpy(b.data() + offsetof(format::FileHeader, tableChecksums) + 8 * size_t(t), &sum, 8);
    rewriteChecksum(b);
  }
  void rewriteChecksum(std::vector<uint8_t>& b) const {
    uint64_t sum = XXH3_64bits(b.data(), offsetof(format::FileHeader, checksum));
    std::memcpy(b.data() + offsetof(format::FileHeader, checksum), &sum, 8);
  }

  test::TempDir dir_;
  std::vector<uint8_t> voxels_;
  std::vector<uint8_t> bytes_;
};

TEST_F(ReaderTest, GoodFileReadsBack) {
  auto f = format::OctvFile::open(path());
  EXPECT_EQ(f->dims(), glm::u32vec3(40, 36, 70));
  EXPECT_EQ(f->header().major, format::kMajorVersion);
  ASSERT_NE(f->findSelection("a"), nullptr);
  EXPECT_EQ(f->findSelection("b"), nullptr);
  EXPECT_NO_THROW(readEverything(*f));
  EXPECT_NE(f->provenance().find("\"tool\":\"octbuild\""), std::string_view::npos);
}

TEST_F(ReaderTest, NotOurFile) {
  EXPECT_THROW(format::OctvFile::open(write(test::randomBytes(5000, 1), "rand")), FormatError);
  EXPECT_THROW(format::OctvFile::open(write({}, "empty")), FormatError);
  EXPECT_THROW(format::OctvFile::open(dir_.file("missing")), IoError);
}

TEST_F(ReaderTest, TruncatedAtManyLengthsIsAnError) {
  for (size_t len = 0; len < bytes_.size(); len += 1 + len / 3) {
    std::vector<uint8_t> b(bytes_.begin(), bytes_.begin() + long(len));
    EXPECT_THROW(format::OctvFile::open(write(b, "t.octv")), FormatError) << "length " << len;
  }
}

TEST_F(ReaderTest, FutureMajorVersionIsRefusedByName) {
  std::vector<uint8_t> b = bytes_;
  uint16_t major = 7, minor = 3;
  std::memcpy(b.data() + offsetof(format::FileHeader, major), &major, 2);
  std::memcpy(b.data() + offsetof(format::FileHeader, minor), &minor, 2);
  rewriteChecksum(b);
  try {
    format::OctvFile::open(write(b, "future.octv"));
    FAIL() << "opened a future major version";
  } catch (const FormatError& e) {
    EXPECT_NE(std::string(e.what()).find("7.3"), std::string::npos) << e.what();
  }
}

TEST_F(ReaderTest, HeaderDamageIsCaughtByItsChecksum) {
  for (size_t off = 8; off < sizeof(format::FileHeader); off += 7) {
    std::vector<uint8_t> b = bytes_;
    b[off] ^= 0x5A;
    EXPECT_THROW(format::OctvFile::open(write(b, "h.octv")), FormatError) << "offset " << off;
  }
}

TEST_F(ReaderTest, HostileTableRefsAreRefusedAtOpen) {
  const size_t refs[] = {offsetof(format::FileHeader, nodes), offsetof(format::FileHeader, bricks),
                         offsetof(format::FileHeader, selections),
                         offsetof(format::FileHeader, blocks)};
  const uint64_t hostile[] = {~0ull, 1ull << 62, 3, 0};
  for (size_t ref : refs)
    for (int field = 0; field < 3; ++field)
      for (uint64_t v : hostile) {
        std::vector<uint8_t> b = bytes_;
        uint64_t old;
        std::memcpy(&old, b.data() + ref + 8 * field, 8);
        if (old == v) continue;
        std::memcpy(b.data() + ref + 8 * field, &v, 8);
        rewriteChecksum(b);
        try {
          auto f = format::OctvFile::open(write(b, "hostile.octv"));
          readEverything(*f);  // if it opened, reading must still fail cleanly or succeed
        } catch (const FormatError&) {
        }
      }
}

TEST_F(ReaderTest, FlippedBytesInTheDataAreReportedNotRendered) {
  auto good = format::OctvFile::open(path());
  const format::BrickRef* stored = nullptr;
  for (const auto& r : good->bricks())
    if (!(r.flags & format::kBrickFill)) stored = &r;
  ASSERT_NE(stored, nullptr);
  const uint64_t index = uint64_t(stored - good->bricks().data());
  for (uint32_t k = 0; k < stored->bytes; k += 1 + stored->bytes / 40) {
    std::vector<uint8_t> b = bytes_;
    b[stored->offset + k] ^= 0x01;
    auto f = format::OctvFile::open(write(b, "flip.octv"));
    std::vector<uint8_t> buf(f->brickBytes());
    EXPECT_THROW(f->readBrick(index, buf.data()), FormatError) << "byte " << k;
  }
}

TEST_F(ReaderTest, NodeChildrenThatLoopAreRefused) {
  auto good = format::OctvFile::open(path());
  ASSERT_NE(good->nodes()[0].firstChild, format::kNoChildren);
  std::vector<uint8_t> b = bytes_;
  const uint64_t nodes = good->header().nodes.offset;
  for (uint32_t bad : {0u, 1u << 30}) {  // points at itself, past the table
    std::memcpy(b.data() + nodes + offsetof(format::Node, firstChild), &bad, 4);
    // Caught by the table checksum (format 1.1) and, with that made to match, when
    // the children are asked for (what protects 1.0 files).
    EXPECT_THROW(format::OctvFile::open(write(b, "loop.octv")), FormatError);
    rewriteTableChecksum(b, format::kTableNodes);
    try {
      auto f = format::OctvFile::open(write(b, "loop.octv"));
      readEverything(*f);
      ADD_FAILURE() << "a looping octree was read";
    } catch (const FormatError& e) {
      EXPECT_NE(std::string(e.what()).find("/octree/nodes"), std::string::npos) << e.what();
    }
  }
}

TEST_F(ReaderTest, DamagedTablesAreRefusedAtOpenNamingTheTable) {
  auto good = format::OctvFile::open(path());
  const format::FileHeader& h = good->header();
  const std::pair<const format::TableRef*, const char*> tables[] = {
      {&h.nodes, "/octree/nodes"},
      {&h.bricks, "/octree/bricks"},
      {&h.selections, "/selections/table"},
      {&h.blocks, "/selections/blocks"},
      {&h.provenance, "/provenance"}};
  for (const auto& [ref, name] : tables) {
    ASSERT_GT(ref->bytes, 0u) << name;
    for (uint64_t at : {uint64_t(0), ref->bytes / 2, ref->bytes - 1}) {
      std::vector<uint8_t> b = bytes_;
      b[ref->offset + at] ^= 0x10;
      try {
        format::OctvFile::open(write(b, "table.octv"));
        ADD_FAILURE() << "opened with byte " << at << " of " << name << " flipped";
      } catch (const FormatError& e) {
        const std::string m = e.what();
        EXPECT_NE(m.find(name), std::string::npos) << m;
        EXPECT_NE(m.find("damaged"), std::string::npos) << m;
        EXPECT_NE(m.find("table.octv"), std::string::npos) << m;
      }
    }
  }
}

}  // namespace
}  // namespace octvol
