// How classified block textures are stored: 8 or 16 bits per channel. 8 bits is
// what the paper's hardware had; 16 keeps the low per-slice opacities of
// translucent transfer functions from quantizing.
#pragma once

#include <cstddef>

namespace octvol {

enum class TextureFormat { kRgba8, kRgba16 };

inline size_t colourTexelBytes(TextureFormat f) { return f == TextureFormat::kRgba8 ? 4 : 8; }
inline constexpr size_t kGradientTexelBytes = 8;  // 4 half floats

}  // namespace octvol
