// The scratch spool: records come back exactly as appended, from the file and from the
// append buffer alike; the file never has a name in its folder; cursors read in order.
#include "format/spool.h"

#include <gtest/gtest.h>

#include <cstring>
#include <filesystem>
#include <random>

#include "format/error.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

namespace fs = std::filesystem;

// 24-byte records (the 256 KiB append buffer is not a multiple of them), each telling its index
// apart.
struct Record {
  uint64_t index;
  uint64_t a, b;
};

Record recordAt(uint64_t i) { return Record{i, i * 0x9E3779B97F4A7C15ull, ~i}; }

std::vector<Record> records(uint64_t first, uint64_t count) {
  std::vector<Record> r(count);
  for (uint64_t i = 0; i < count; ++i) r[i] = recordAt(first + i);
  return r;
}

bool sameRecords(const std::vector<Record>& got, uint64_t first) {
  for (size_t i = 0; i < got.size(); ++i) {
    const Record want = recordAt(first + i);
    if (std::memcmp(&got[i], &want, sizeof(Record)) != 0) return false;
  }
  return true;
}

// Appends records [0, total) in pieces of varied sizes, one larger than the buffer.
format::Spool filled(const test::TempDir& dir, uint64_t total) {
  format::Spool s(dir.path().string(), sizeof(Record), "the test records");
  const uint64_t sizes[] = {1, 2, 700, 1, 50000, 3, 100000, 17};
  for (size_t i = 0; s.count() < total; ++i) {
    const uint64_t n = std::min(sizes[i % 8], total - s.count());
    const std::vector<Record> r = records(s.count(), n);
    s.append(r.data(), n);
  }
  return s;
}

TEST(Spool, ReadsBackExactRecordsAcrossTheBufferBoundary) {
  test::TempDir dir;
  const uint64_t total = 400000;  // about 9.6 MB: many buffers' worth
  format::Spool s = filled(dir, total);
  EXPECT_EQ(s.count(), total);
  EXPECT_EQ(s.recordBytes(), sizeof(Record));
  EXPECT_EQ(s.bytes(), total * sizeof(Record));
  std::mt19937_64 rng(7);
  for (int i = 0; i < 300; ++i) {
    const uint64_t first = rng() % total;
    const uint64_t count = i % 3 == 0 ? rng() % (total - first) : rng() % 100 + 1;
    std::vector<Record> got(std::min(count, total - first));
    s.read(first, got.size(), got.data());
    ASSERT_TRUE(sameRecords(got, first)) << "records " << first << " + " << got.size();
  }
  std::vector<Record> all(total);
  s.read(0, total, all.data());
  EXPECT_TRUE(sameRecords(all, 0));
  s.read(total, 0, nullptr);  // an empty read at the end is fine
}

TEST(Spool, ReadsRecordsStillInTheAppendBuffer) {
  test::TempDir dir;
  format::Spool s(dir.path().string(), sizeof(Record), "the test records");
  uint64_t appended = 0;
  // Few enough records at a time to stay buffered; read each batch, and a range
  // straddling the file and the buffer, before the next append.
  for (uint64_t n : {1, 5, 1000, 40000, 3, 44000, 2}) {
    const std::vector<Record> r = records(appended, n);
    s.append(r.data(), n);
    appended += n;
    std::vector<Record> got(n);
    s.read(appended - n, n, got.data());
    ASSERT_TRUE(sameRecords(got, appended - n));
    const uint64_t first = appended / 3;
    std::vector<Record> span(appended - first);
    s.read(first, span.size(), span.data());
    ASSERT_TRUE(sameRecords(span, first));
  }
  s.flush();
  std::vector<Record> all(appended);
  s.read(0, appended, all.data());
  EXPECT_TRUE(sameRecords(all, 0));
}

TEST(Spool, LeavesNoNameInItsFolder) {
  test::TempDir dir;
  {
    format::Spool s = filled(dir, 200000);
    s.flush();
    EXPECT_TRUE(fs::is_empty(dir.path()));
    format::Spool moved = std::move(s);
    std::vector<Record> got(10);
    moved.read(199990, 10, got.data());
    EXPECT_TRUE(sameRecords(got, 199990));
    EXPECT_EQ(s.count(), 0u);
  }
  EXPECT_TRUE(fs::is_empty(dir.path()));
}

TEST(Spool, InterleavedCursorsReadTheirRunsInOrder) {
  test::TempDir dir;
  const uint64_t total = 300000;
  format::Spool s = filled(dir, total);
  // Runs of one spool, as a k-way merge reads them, with buffers small and large; the
  // last run ends in the records still buffered.
  struct Run {
    uint64_t first, count;
    size_t buffer;
  };
  const Run runs[] = {{0, 1000, 1},          {1000, 77777, 3}, {78777, 5, 1000},
                      {78782, 150000, 4096}, {228782, 0, 8},   {228782, 71218, 100}};
  std::vector<format::Spool::Cursor> cursors;
  std::vector<uint64_t> next;
  for (const Run& r : runs) {
    cursors.emplace_back(s, r.first, r.count, r.buffer);
    next.push_back(r.first);
  }
  std::mt19937_64 rng(3);
  size_t done = 0;  // runs read to their end
  for (const Run& r : runs) done += r.count == 0;
  while (done < cursors.size()) {
    const size_t c = rng() % cursors.size();
    const Run& r = runs[c];
    if (next[c] == r.first + r.count) continue;
    EXPECT_EQ(cursors[c].remaining(), r.first + r.count - next[c]);
    const void* p = cursors[c].next();
    ASSERT_NE(p, nullptr);
    const Record want = recordAt(next[c]);
    ASSERT_EQ(std::memcmp(p, &want, sizeof(Record)), 0) << "record " << next[c];
    if (++next[c] == r.first + r.count) {
      EXPECT_EQ(cursors[c].next(), nullptr);
      EXPECT_EQ(cursors[c].remaining(), 0u);
      ++done;
    }
  }
  EXPECT_EQ(cursors[4].next(), nullptr);  // the empty run
}

TEST(Spool, RefusalsAreIoErrorsNamingTheFolder) {
  test::TempDir dir;
  const std::string missing = dir.file("no/such/folder");
  try {
    format::Spool s(missing, sizeof(Record), "the test records");
    ADD_FAILURE() << "a spool in a missing folder";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(missing), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("the test records"), std::string::npos) << e.what();
  }
  const test::FileSizeLimit limit(256 * 1024);
  if (!limit.active()) GTEST_SKIP() << "cannot lower the file-size limit";
  format::Spool s(dir.path().string(), sizeof(Record), "the test records");
  const std::vector<Record> r = records(0, 100000);
  try {
    s.append(r.data(), r.size());
    s.flush();
    ADD_FAILURE() << "2.4 MB appended under a 256 KiB file-size limit";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find(dir.path().string()), std::string::npos) << e.what();
    EXPECT_NE(std::string(e.what()).find("ulimit"), std::string::npos) << e.what();
  }
}

TEST(Spool, ReadingPastTheEndIsABug) {
  GTEST_FLAG_SET(death_test_style, "threadsafe");
  test::TempDir dir;
  format::Spool s(dir.path().string(), sizeof(Record), "the test records");
  const std::vector<Record> r = records(0, 10);
  s.append(r.data(), r.size());
  std::vector<Record> got(11);
  EXPECT_DEATH(s.read(0, 11, got.data()), "internal check failed");
  EXPECT_DEATH(s.read(11, 0, got.data()), "internal check failed");
  EXPECT_DEATH(format::Spool::Cursor(s, 5, 6, 4), "internal check failed");
}

}  // namespace
}  // namespace octvol
