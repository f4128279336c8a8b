#include "lib/volume/memory_volume.h"

#include <cmath>
#include <cstring>
#include <glm/matrix.hpp>
#include <utility>

#include "format/error.h"

namespace octvol {

MemoryVolume::MemoryVolume(const void* voxels, VolumeInfo info)
    : voxels_(static_cast<const uint8_t*>(voxels)), info_(std::move(info)) {
  if (info_.wide != WideType::kNone)
    throw InputError(info_.description + ": " + wideTypeName(info_.wide) +
                     " voxels are not stored by .octv; convert them to uint8, uint16, int16 or "
                     "float32 first");
  validateDims(info_.dims, info_.type, info_.description);
  if (const std::string why = spacingProblem(info_.spacing, info_.dims); !why.empty())
    throw InputError(info_.description + ": " + why);
  if (info_.affine) {
    const glm::dmat4& m = *info_.affine;
    for (int c = 0; c < 4; ++c)
      for (int r = 0; r < 4; ++r)
        if (!std::isfinite(m[c][r]))
          throw InputError(info_.description + ": the affine holds a value that is not finite");
    if (m[0][3] != 0 || m[1][3] != 0 || m[2][3] != 0 || m[3][3] != 1)
      throw InputError(info_.description + ": the affine's last row must be 0, 0, 0, 1");
    if (glm::determinant(glm::dmat3(m)) == 0)
      throw InputError(info_.description +
                       ": the affine is singular (voxels along some axis map to one point)");
  }
}

void MemoryVolume::readSlab(uint32_t z0, uint32_t nz, void* dst) {
  OCTVOL_CHECK(uint64_t(z0) + nz <= info_.dims.z);
  std::memcpy(dst, voxels_ + z0 * info_.sliceBytes(), nz * info_.sliceBytes());
}

}  // namespace octvol
