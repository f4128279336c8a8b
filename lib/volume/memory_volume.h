// A volume the caller holds in memory (a NumPy array, say) as a VolumeSource, so that
// octbuild's Builder reads it as it reads a file: the Python module's build() goes
// through it.
//
// The source does not own the voxels: the caller keeps them alive and unchanged
// until the source is destroyed.
#pragma once

#include "lib/volume/volume_source.h"

namespace octvol {

class MemoryVolume final : public VolumeSource {
 public:
  // `voxels`: info.voxelCount() voxels of info.type in host order, x fastest, then y,
  // then z. Throws InputError for dims the format cannot hold (validateDims), a
  // spacing it cannot use (spacingProblem), a wide type, or an affine that is not
  // finite or maps a voxel step to nothing; info.description names the volume.
  MemoryVolume(const void* voxels, VolumeInfo info);

  const VolumeInfo& info() const override { return info_; }
  void readSlab(uint32_t z0, uint32_t nz, void* dst) override;

 private:
  const uint8_t* voxels_;
  VolumeInfo info_;
};

}  // namespace octvol
