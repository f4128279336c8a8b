// The colour a frame is composited over before it is written (octrender render's
// --background), or none.
//
// Renderers produce premultiplied RGBA, where a pixel the volume does not cover is
// transparent (alpha 0). Most viewers show such a file over a checkerboard or white,
// so a render is written over a background by default: each pixel becomes
// c + (1 - a) * background, alpha 1, in every format (PNG and TIFF then hold alpha
// 255, EXR alpha 1.0, and the file keeps its four channels). A transparent
// background writes the image's own alpha, as writeImage() describes. The images the
// renderers make in memory stay premultiplied RGBA whatever the background: it is
// applied where they leave the program (writeImage(), the Python module's arrays),
// by compositeOver(), the one place the arithmetic is done.
#pragma once

namespace octvol {

class Image;  // lib/image/image.h

struct Background {
  bool transparent = false;  // true: no background, the alpha written as it is
  float rgb[3] = {0, 0, 0};  // the colour, each in [0, 1] (when not transparent)

  static Background none() { return {.transparent = true}; }
  static Background opaque(float r, float g, float b) { return {.rgb = {r, g, b}}; }
};

// `image` composited over `background`, in place: every pixel (r, g, b, a) becomes
// (r + (1 - a) R, g + (1 - a) G, b + (1 - a) B, 1). Nothing changes for a
// transparent background; an opaque pixel keeps its colour exactly.
void compositeOver(Image& image, const Background& background);
// The same into a copy.
Image compositedOver(const Image& image, const Background& background);

}  // namespace octvol
