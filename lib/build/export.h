// Giving the voxels back: the lossless inverse of octbuild, to a raw file or into memory.
#pragma once

#include <functional>
#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>
#include <optional>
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

// Writes every voxel of `file` as a single-file NIfTI-1: .nii, or .nii.gz when
// `outPath` ends in .gz (see lib/build/nifti_writer.h). The header takes the file's
// dims, type, spacing and scaling, `affine` (index to world, RAS+; unset writes no
// orientation) and `unit`; header and voxels in `byteOrder`. Read, checked and
// atomic as exportRaw; a volume over 32767 voxels on an axis is refused (InputError).
void exportNifti(const format::OctvFile& file, const std::string& outPath,
                 const ExportOptions& options, const std::optional<glm::dmat4>& affine,
                 SpaceUnit unit);
// Voxels [lo, hi) of `file` (one level: file.levelOf(k) for another) into `dst`, x
// fastest, then y, then z, in the stored type and the host's byte order:
// (hi - lo).x * (hi - lo).y * (hi - lo).z voxels. Decompresses only the bricks the box
// meets, in parallel; every brick's checksum is verified (FormatError names a bad
// brick). The caller owns `dst`; expects lo < hi <= file.dims() on every axis.
void readVoxels(const format::OctvFile& file, const glm::u32vec3& lo, const glm::u32vec3& hi,
                void* dst);

}  // namespace octvol
