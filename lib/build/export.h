// Giving the voxels back: the lossless inverse of octbuild.
#pragma once

#include <functional>
#include <string>

#include "format/reader.h"
#include "lib/volume/volume_source.h"

namespace octvol {

struct ExportOptions {
  ByteOrder byteOrder = ByteOrder::kLittle;
  bool overwrite = false;
  std::function<void(double)> progress;  // fraction done after each brick layer
};

// Writes every voxel of `file` to `outPath` as raw bytes, x fastest, then y, z, in
// the stored type: byte for byte the input octbuild read (in its byte order, if
// `byteOrder` matches). Decompresses one brick layer at a time, in parallel;
// every brick's checksum is verified. Atomic: the output appears only when complete.
void exportRaw(const format::OctvFile& file, const std::string& outPath,
               const ExportOptions& options);

}  // namespace octvol
