// Brick compression and checking: one zstd frame per brick, XXH3-64 over the frame.
//
// The frame is exactly what HDF5's zstd filter (id 32015) writes and reads, so the
// chunks of /voxels stay readable by any HDF5 tool with the plugin; the checksum in
// the brick index lets the reader reject a damaged brick before decompressing it.
// Both functions are thread-safe (each thread keeps its own zstd context).
#pragma once

#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

namespace octvol::format {

struct CompressedBrick {
  std::vector<uint8_t> bytes;  // one zstd frame, content size and content checksum set
  uint64_t checksum = 0;       // XXH3-64 of bytes
};

// Compresses src into out (its buffer is reused across calls).
void compressBrick(const void* src, size_t srcBytes, int level, CompressedBrick& out);

// Checks `frame` against `checksum`, then decompresses it into dst, which must come
// out exactly dstBytes long. Throws FormatError naming `where` on any mismatch.
void decompressBrick(const uint8_t* frame, size_t frameBytes, uint64_t checksum, void* dst,
                     size_t dstBytes, const std::string& where);

uint64_t checksum64(const void* data, size_t bytes);

// The largest frame a brick of srcBytes can compress to (ZSTD_compressBound).
size_t maxFrameBytes(size_t srcBytes);

}  // namespace octvol::format
