// How classified block textures are stored: 8 or 16 bits per channel. 8 bits (the
// default) is what the paper's hardware had and samples about 20% faster in
// llvmpipe; 16 keeps low per-slice opacities from quantizing (on ch2 translucent the
// PSNR against the reference moves from 46.7 to 47.4 dB).
#pragma once

#include <cstddef>

namespace octvol {

enum class TextureFormat { kRgba8, kRgba16 };

inline size_t colourTexelBytes(TextureFormat f) { return f == TextureFormat::kRgba8 ? 4 : 8; }
inline constexpr size_t kGradientTexelBytes = 8;  // 4 half floats

}  // namespace octvol
