// Where HDF5 put every chunk of a dataset, read from the file's own chunk index in one
// pass, instead of one HDF5 query per chunk.
//
// Why: HDF5 1.10 (Debian 12) answers H5Dget_chunk_info_by_coord by iterating the whole
// chunk B-tree, so asking for every brick of a file costs chunks^2: 200 s of a 32 GiB
// build went there. HDF5 1.10 has no chunk iterator (H5Dchunk_iter came in 1.14).
//
// What it reads: the dataset's object header (version 1, as the .octv writer makes
// it: no libver bounds set) for its layout message (version 3, chunked), and the
// version 1 B-tree of raw-data chunks that message points to, each leaf entry giving a
// chunk's offset, stored size, filter mask and address. The layout of these
// structures is the HDF5 File Format Specification's (sections III.B, IV.A.2.i,
// IV.A.2.v). Anything else (another header or layout version, a signature or node
// type that does not match) makes it return false, and the caller falls back to
// HDF5's own query.
#pragma once

#include <cstdint>
#include <functional>
#include <string>

namespace octvol::format {

struct ChunkLocation {
  uint64_t offset[3];   // of the chunk's first element, in elements, slowest axis first
  uint64_t address;     // of its bytes, from the HDF5 base address (the superblock)
  uint32_t bytes;       // stored (compressed) size
  uint32_t filterMask;  // filters skipped
};

// Calls `each` for every chunk of the 3-D chunked dataset whose object header lies at
// `objectHeader` (H5O_info_t::addr) in the closed HDF5 file at `path`, whose base
// address is `base` bytes into the file (the user block). Returns false (having
// called `each` for none or some) when the structures are not the ones described
// above; throws IoError when the file cannot be read.
bool forEachChunk(const std::string& path, uint64_t base, uint64_t objectHeader,
                  const std::function<void(const ChunkLocation&)>& each);

}  // namespace octvol::format
