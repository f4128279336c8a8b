// Writing a volume as a single-file NIfTI-1 (.nii, or .nii.gz when the name ends .gz).
//
// The writer pulls the voxels in z-slabs from a callback, so the volume is never in
// memory whole: memory follows one slab, and a .nii.gz is one zlib gzip stream
// deflated as the slabs arrive. The file is written beside the target and renamed
// over it when complete (format/atomic_output.h), so a failed write leaves nothing.
//
// The world transform goes into both of NIfTI's: the sform exactly (srow_x/y/z),
// and the qform (quaternion, qfac, qoffset) when the transform is a rotation, or a
// rotation and a flip, times the spacing; otherwise the qform is left out
// (qform_code 0) rather than written as an approximation. Both codes are 2
// ("aligned_anat"): the coordinates are the input's world, which we cannot vouch is
// the scanner's (code 1); a reader that wants a code names its space by it, and
// "aligned" claims no more than we know. Without a transform both codes are 0, and
// readers fall back to the pixdim diagonal (nibabel then centres the volume).
#pragma once

#include <cstdint>
#include <functional>
#include <glm/mat4x4.hpp>
#include <glm/vec3.hpp>
#include <optional>
#include <string>

#include "format/layout.h"
#include "lib/volume/volume_source.h"

namespace octvol {

// What the header says about the voxels.
struct NiftiWriteHeader {
  glm::u32vec3 dims{0};  // each 1..32767 (NIfTI-1 stores dims as int16)
  format::VoxelType type = format::VoxelType::kUInt8;
  glm::dvec3 spacing{1.0};  // pixdim[1..3]; positive and finite
  double sclSlope = 1.0;    // physical = stored * sclSlope + sclInter
  double sclInter = 0.0;
  SpaceUnit spaceUnit = SpaceUnit::kUnknown;  // xyzt_units (no time unit)
  // Index to world, RAS+, voxel centres at integer indices (as VolumeInfo::affine);
  // unset: no orientation is written.
  std::optional<glm::dmat4> affine;
  std::string description;  // descrip: its first 79 bytes
  bool labels = false;      // a label map: intent_code NIFTI_INTENT_LABEL (1002)
};

struct NiftiWriteOptions {
  bool overwrite = false;                    // replace an existing target
  ByteOrder byteOrder = ByteOrder::kLittle;  // of the header and the voxels
  int gzipLevel = 6;                         // 1..9, for a .gz target
  // Slices the callback is asked for at a time (the last slab may be thinner);
  // 0: as many as fit in 64 MiB, at least one.
  uint32_t slabSlices = 0;
  std::function<void(double)> progress;  // fraction done after each slab
};

// Fills `dst` with slices [z0, z0 + nz) of voxels of the header's type, in host
// order, x fastest: nz * dims.x * dims.y voxels. Called with increasing, adjacent
// slabs from z0 = 0; `dst` is valid for the call only.
using NiftiSlabFill = std::function<void(uint32_t z0, uint32_t nz, void* dst)>;

// Writes `path`. Throws InputError for a header NIfTI-1 cannot hold (dims over
// 32767, spacing not positive and finite, a transform with NaN or Inf, a singular
// 3x3 part or a bottom row other than 0 0 0 1, values beyond float's range),
// UsageError for a gzip level outside 1..9, IoError (from format/atomic_output.h
// too) when the target may not be written or writing fails; whatever `fill` throws
// propagates. In every case but success the target is left as it was.
void writeNifti1(const std::string& path, const NiftiWriteHeader& header, const NiftiSlabFill& fill,
                 const NiftiWriteOptions& options);

// The quaternion form of `affine`'s 3x3 part for a voxel size `spacing`: whether it
// has one (the columns have the spacing's lengths and are orthogonal, to float
// precision), and if so (b, c, d) with a >= 0 and qfac (+1 or -1) as nifti1.h defines
// them. Exposed for the tests.
struct NiftiQuaternion {
  bool valid = false;
  glm::dvec3 bcd{0.0};
  double qfac = 1.0;
};
NiftiQuaternion niftiQuaternion(const glm::dmat4& affine, const glm::dvec3& spacing);

}  // namespace octvol
