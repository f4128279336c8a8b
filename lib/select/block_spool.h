// The blocks of one selection, gathered region by region while octbuild streams and
// handed back in octree depth-first order, never held whole.
//
// Regions are the aligned cubes that block selection works in (RegionSelector), and a
// selection's blocks are stored region after region in the order of the regions'
// Morton keys (depth-first, children 0..7). A slab yields a layer of regions, whose
// Morton keys interleave with every other layer's, so each slab's regions go to a
// scratch file as one run sorted by key, and the runs are merged at the end: memory
// is a small buffer per run (one run per slab), whatever the volume.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "format/layout.h"
#include "format/spool.h"
#include "format/writer.h"

namespace octvol {

// The blocks of one region for one range, with the region's Morton key.
struct RegionBlocks {
  uint64_t key = 0;
  std::vector<format::BlockRecord> blocks;
};

class BlockSpool {
 public:
  explicit BlockSpool(const std::string& scratchFolder);

  // One slab's regions that hold blocks, in any order (sorted here).
  void addSlab(std::vector<RegionBlocks>& regions);
  uint64_t count() const { return blocks_.count(); }
  // Every block, in depth-first order, in consecutive pieces.
  void produce(const format::StreamedTable::Sink& sink);

 private:
  // One region of a run: its key and its blocks' place in blocks_.
  struct Entry {
    uint64_t key;
    uint64_t first;
    uint64_t count;
  };
  format::Spool blocks_;             // BlockRecord
  format::Spool entries_;            // Entry, run after run
  std::vector<uint64_t> runStarts_;  // first Entry of each run
};

}  // namespace octvol
