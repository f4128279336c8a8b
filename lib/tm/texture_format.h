// What a block's colour texture holds.
//   - kRgba8, kRgba16: classified, premultiplied RGBA (pre-classification, the
//     paper's method): the transfer function is applied to voxels and the classified
//     colours are interpolated. 8 bits (the default) is what the paper's hardware had
//     and samples about 20% faster in llvmpipe; 16 keeps low per-slice opacities from
//     quantizing (on ch2 translucent the PSNR against the reference moves from 46.7 to
//     47.4 dB).
//   - kValue: the voxel values as 32-bit floats; the fragment shader interpolates the
//     value and classifies each sample from the raycaster's table (post-classification,
//     as rc does), so thin structures and steep transfer functions come out as rc draws
//     them, and a new transfer function or step re-uploads nothing.
#pragma once

#include <cstddef>

namespace octvol {

enum class TextureFormat { kRgba8, kRgba16, kValue };

inline size_t colourTexelBytes(TextureFormat f) {
  switch (f) {
    case TextureFormat::kRgba8:
      return 4;
    case TextureFormat::kRgba16:
      return 8;
    case TextureFormat::kValue:
      return 4;
  }
  return 4;
}
inline constexpr size_t kGradientTexelBytes = 8;  // 4 half floats

}  // namespace octvol
