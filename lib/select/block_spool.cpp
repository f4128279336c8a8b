#include "lib/select/block_spool.h"

#include <algorithm>
#include <queue>

#include "format/error.h"

namespace octvol {

BlockSpool::BlockSpool(const std::string& scratchFolder)
    : blocks_(scratchFolder, sizeof(format::BlockRecord), "the block selections"),
      entries_(scratchFolder, sizeof(Entry), "the block selections' regions") {}

void BlockSpool::addSlab(std::vector<RegionBlocks>& regions) {
  if (regions.empty()) return;
  std::sort(regions.begin(), regions.end(),
            [](const RegionBlocks& a, const RegionBlocks& b) { return a.key < b.key; });
  runStarts_.push_back(entries_.count());
  std::vector<Entry> entries;
  entries.reserve(regions.size());
  for (const RegionBlocks& r : regions) {
    OCTVOL_CHECK(!r.blocks.empty());
    entries.push_back({r.key, blocks_.count(), r.blocks.size()});
    blocks_.append(r.blocks.data(), r.blocks.size());
  }
  entries_.append(entries.data(), entries.size());
}

void BlockSpool::produce(const format::StreamedTable::Sink& sink) {
  // A cursor per run, each reading ahead a few entries; a heap picks the smallest key.
  struct Cursor {
    uint64_t next, end;
    std::vector<Entry> buffer;
    size_t at = 0;
  };
  const size_t runs = runStarts_.size();
  const size_t ahead = std::clamp<size_t>(
      (size_t(16) << 20) / (sizeof(Entry) * std::max<size_t>(runs, 1)), 16, 4096);
  std::vector<Cursor> cursors(runs);
  auto refill = [&](Cursor& c) {
    const uint64_t n = std::min<uint64_t>(ahead, c.end - c.next);
    c.buffer.resize(n);
    if (n) entries_.read(c.next, n, c.buffer.data());
    c.next += n;
    c.at = 0;
  };
  using Head = std::pair<uint64_t, size_t>;  // key, run
  std::priority_queue<Head, std::vector<Head>, std::greater<Head>> heap;
  for (size_t r = 0; r < runs; ++r) {
    cursors[r].next = runStarts_[r];
    cursors[r].end = r + 1 < runs ? runStarts_[r + 1] : entries_.count();
    refill(cursors[r]);
    if (!cursors[r].buffer.empty()) heap.push({cursors[r].buffer[0].key, r});
  }
  std::vector<format::BlockRecord> out;
  uint64_t lastKey = 0, emitted = 0;
  while (!heap.empty()) {
    const size_t r = heap.top().second;
    heap.pop();
    Cursor& c = cursors[r];
    const Entry e = c.buffer[c.at++];
    OCTVOL_CHECK(emitted == 0 || e.key > lastKey);  // each region once
    lastKey = e.key;
    const size_t at = out.size();
    out.resize(at + e.count);
    blocks_.read(e.first, e.count, out.data() + at);
    emitted += e.count;
    if (out.size() >= 65536) {
      sink(out.data(), out.size());
      out.clear();
    }
    if (c.at == c.buffer.size()) refill(c);
    if (c.at < c.buffer.size()) heap.push({c.buffer[c.at].key, r});
  }
  if (!out.empty()) sink(out.data(), out.size());
  OCTVOL_CHECK(emitted == blocks_.count());
}

}  // namespace octvol
