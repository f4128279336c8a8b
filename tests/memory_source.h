// A VolumeSource over voxels held in memory, for tests that build .octv files.
#pragma once

#include <cstring>
#include <vector>

#include "lib/volume/volume_source.h"

namespace octvol::test {

class MemorySource : public VolumeSource {
 public:
  template <class T>
  MemorySource(const std::vector<T>& voxels, const glm::u32vec3& dims, VoxelType type)
      : bytes_(reinterpret_cast<const uint8_t*>(voxels.data()),
               reinterpret_cast<const uint8_t*>(voxels.data()) + voxels.size() * sizeof(T)) {
    info_.dims = dims;
    info_.type = type;
    info_.description = "memory";
  }
  const VolumeInfo& info() const override { return info_; }
  // For tests that describe the volume further (spacing, affine, a wide type).
  VolumeInfo& mutableInfo() { return info_; }
  void readSlab(uint32_t z0, uint32_t nz, void* dst) override {
    std::memcpy(dst, bytes_.data() + size_t(z0) * info_.sliceBytes(), nz * info_.sliceBytes());
  }
  const std::vector<uint8_t>& bytes() const { return bytes_; }

 private:
  std::vector<uint8_t> bytes_;
  VolumeInfo info_;
};

}  // namespace octvol::test
