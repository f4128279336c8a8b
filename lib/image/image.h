// An RGBA image of floats, premultiplied alpha, row 0 at the top.
//
// What renderers composite into and what writeImage() saves. Pixels are stored
// row-major, 4 floats each (r, g, b, a), values nominally in [0, 1].
#pragma once

#include <cstdint>
#include <string>
#include <vector>

#include "lib/image/background.h"

namespace octvol {

class Image {
 public:
  Image() = default;
  Image(uint32_t width, uint32_t height);  // all zero (transparent black)

  uint32_t width() const { return width_; }
  uint32_t height() const { return height_; }
  float* pixel(uint32_t x, uint32_t y) { return &data_[(size_t(y) * width_ + x) * 4]; }
  const float* pixel(uint32_t x, uint32_t y) const { return &data_[(size_t(y) * width_ + x) * 4]; }
  std::vector<float>& data() { return data_; }
  const std::vector<float>& data() const { return data_; }

 private:
  uint32_t width_ = 0, height_ = 0;
  std::vector<float> data_;
};

struct WriteOptions {
  bool overwrite = true;
  // Composited over before it is written (background.h): the file is then opaque,
  // alpha 1 in every format, with four channels still. Transparent, the default
  // here: the image's own alpha, as described below.
  Background background = Background::none();
  // With `flatten`, written as opaque RGB with no alpha channel, in every format:
  // over `background`, or over black when that is transparent.
  bool flatten = false;
};

// Writes by extension, matched case-insensitively: .png and .tif/.tiff as 8-bit RGBA
// (un-premultiplied, clamped, rounded to nearest; colour 0 where alpha is 0), .exr as
// 32-bit float RGBA (premultiplied, as OpenEXR expects); over an opaque
// options.background, the pixels compositeOver() gives, alpha 1. Atomic: a temporary beside
// the path, renamed when complete; on failure neither it nor a new target is left.
// Throws UsageError for an unknown extension or an empty image, IoError when it
// cannot be written (target exists and !overwrite, folder missing, OpenImageIO fails).
void writeImage(const Image& image, const std::string& path, const WriteOptions& options = {});

// Reads an image (any format OpenImageIO knows) into RGBA floats, premultiplied:
// straight alpha (PNG, most TIFF) is multiplied in, a missing alpha reads as 1, grey
// is copied to R, G and B. For tests and the evaluation. Throws IoError.
Image readImage(const std::string& path);

// How a file's channels were read as RGBA, for a comparison to say how it matched them.
struct ImageChannels {
  int count = 0;       // channels in the file
  bool alpha = false;  // one of them is alpha
  std::string words;   // e.g. "RGB, alpha read as 1 (opaque)", "grey, copied to R, G, B, ..."
};
// readImage(), and what it did with the file's channels.
Image readImage(const std::string& path, ImageChannels& channels);

}  // namespace octvol
