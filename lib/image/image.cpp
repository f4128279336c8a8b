// Image files through OpenImageIO, the only place in octvol that includes it.
//
// We do the alpha conversions ourselves instead of letting OIIO's PNG/TIFF plugins
// (de)associate: on write the spec carries "oiio:UnassociatedAlpha" so the plugin
// stores our straight 8-bit values untouched, and on read the same hint makes the
// plugin hand back what the file holds, which we then premultiply. One rounding
// step each way keeps the round trip within one 8-bit step.
#include "lib/image/image.h"

#include <OpenImageIO/imageio.h>

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <cstring>
#include <filesystem>
#include <memory>

#include "format/atomic_output.h"
#include "format/error.h"
#include "format/version.h"

namespace octvol {

Image::Image(uint32_t width, uint32_t height)
    : width_(width), height_(height), data_(size_t(width) * height * 4, 0.0f) {}

namespace {

// The file formats writeImage() knows, keyed by extension.
struct OutputFormat {
  const char* oiioName;  // the OIIO plugin, so the extension-less temporary still works
  bool eightBit;         // 8-bit straight alpha (PNG/TIFF) vs float premultiplied (EXR)
  // OpenImageIO's PNG writer reports a short write (a full disk, a file size limit)
  // only in its error message, returning true; its TIFF writer leaves a harmless
  // message (Exif data) after every close. So the message counts for PNG only.
  bool failsInMessage;
};

constexpr const char* kSupportedExtensions = ".png, .tif, .tiff, .exr";
constexpr int kPngFilterUp = 0x20;  // libpng's PNG_FILTER_UP, for "png:filter"

OutputFormat outputFormatFor(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  if (ext == ".png") return {"png", true, true};
  if (ext == ".tif" || ext == ".tiff") return {"tiff", true, false};
  if (ext == ".exr") return {"openexr", false, false};
  throw UsageError("cannot write image " + path + ": unknown extension \"" + ext +
                   "\"; use one of " + kSupportedExtensions);
}

// Straight colour in [0, 1] to 8 bits, nearest; NaN and negatives go to 0.
uint8_t toByte(float v) {
  if (!(v > 0.0f)) return 0;
  if (v >= 1.0f) return 255;
  return static_cast<uint8_t>(v * 255.0f + 0.5f);
}

// The colour channels of pixels already composited over a background: what
// WriteOptions::flatten writes.
std::vector<float> colourOnly(const std::vector<float>& rgba) {
  const size_t count = rgba.size() / 4;
  std::vector<float> out(count * 3);
  for (size_t i = 0; i < count; ++i)
    for (int c = 0; c < 3; ++c) out[i * 3 + c] = rgba[i * 4 + c];
  return out;
}

// PNG/TIFF store straight alpha: divide colour by alpha (colour 0 where alpha is 0).
std::vector<uint8_t> toStraightBytes(const std::vector<float>& pixels, int channels) {
  std::vector<uint8_t> out(pixels.size());
  const size_t count = pixels.size() / size_t(channels);
  for (size_t i = 0; i < count; ++i) {
    const float* p = &pixels[i * channels];
    uint8_t* q = &out[i * channels];
    if (channels == 3) {
      for (int c = 0; c < 3; ++c) q[c] = toByte(p[c]);
      continue;
    }
    const float alpha = p[3];
    for (int c = 0; c < 3; ++c) q[c] = alpha > 0.0f ? toByte(p[c] / alpha) : 0;
    q[3] = toByte(alpha);
  }
  return out;
}

// OpenImageIO repeats a failed write's message for every buffer it could not write.
std::string firstLine(const std::string& text) {
  const size_t end = text.find('\n');
  return end == std::string::npos ? text : text.substr(0, end);
}

std::string softwareTag() {
  return std::string("octvol ") + octvolVersion() + " (" + octvolGitRevision() + ")";
}

}  // namespace

void writeImage(const Image& image, const std::string& path, const WriteOptions& options) {
  const OutputFormat format = outputFormatFor(path);
  if (image.width() == 0 || image.height() == 0)
    throw UsageError("cannot write image " + path + ": the image is empty (" +
                     std::to_string(image.width()) + "x" + std::to_string(image.height()) + ")");
  OCTVOL_CHECK(image.data().size() == size_t(image.width()) * image.height() * 4);

  // Declared before the OIIO output so the file is closed before an uncommitted
  // temporary is removed.
  format::AtomicOutput atomic(path, options.overwrite);
  // What OpenImageIO says, and the system's reason when a write was refused (a full
  // disk, a file-size limit): OpenImageIO's words ("could only write 3980/8192 bytes")
  // do not say why.
  auto fail = [&](const std::string& why, int err = 0) {
    return IoError("cannot write image " + path + " (via " + atomic.tempPath() + "): " + why +
                   (err ? std::string(": ") + std::strerror(err) : std::string()));
  };

  // The pixels as they go to the file: over the background (then opaque; flattened,
  // alpha dropped), else the image's own RGBA, not copied.
  const int channels = options.flatten ? 3 : 4;
  const Background background = options.flatten && options.background.transparent
                                    ? Background::opaque(0, 0, 0)
                                    : options.background;
  const Image composited = background.transparent ? Image() : compositedOver(image, background);
  const std::vector<float>& rgba = background.transparent ? image.data() : composited.data();
  const std::vector<float> flattened = options.flatten ? colourOnly(rgba) : std::vector<float>();
  const std::vector<float>& pixels = options.flatten ? flattened : rgba;
  OIIO::ImageSpec spec(int(image.width()), int(image.height()), channels,
                       format.eightBit ? OIIO::TypeDesc::UINT8 : OIIO::TypeDesc::FLOAT);
  spec.attribute("Software", softwareTag());
  // zlib level 2 with every row filtered "up" instead of level 3 with libpng's
  // adaptive choice among the five filters (OpenImageIO's default is level 6): half
  // the encoding CPU for files 2-5% larger. 24-frame 512x512 ch2 turntables, CPU ms
  // per frame and bytes per frame, adaptive level 3 -> up level 2: surface 13.0 ->
  // 6.1 ms, 149.9 -> 154.0 KB; translucent 13.7 -> 6.4 ms, 164.7 -> 172.3 KB; bone
  // 12.3 -> 6.9 ms, 183.4 -> 187.0 KB. (Level 6: 27-31 ms. No filter: slower than
  // "up" and 40% larger on translucent.) Turntables write many frames.
  spec.attribute("png:compressionLevel", 2);
  spec.attribute("png:filter", kPngFilterUp);
  if (format.eightBit && channels == 4) spec.attribute("oiio:UnassociatedAlpha", 1);

  std::unique_ptr<OIIO::ImageOutput> out = OIIO::ImageOutput::create(format.oiioName);
  if (!out)
    throw fail("OpenImageIO has no " + std::string(format.oiioName) +
               " writer: " + OIIO::geterror());
  errno = 0;
  if (!out->open(atomic.tempPath(), spec)) throw fail(out->geterror(), errno);
  bool ok;
  if (format.eightBit) {
    const std::vector<uint8_t> bytes = toStraightBytes(pixels, channels);
    ok = out->write_image(OIIO::TypeDesc::UINT8, bytes.data());
  } else {
    ok = out->write_image(OIIO::TypeDesc::FLOAT, pixels.data());
  }
  // A file cut short must not be committed.
  if (!ok || (format.failsInMessage && out->has_error())) {
    const int err = errno;
    const std::string why = firstLine(out->geterror());
    out->close();
    throw fail(why, err);
  }
  if (!out->close() || (format.failsInMessage && out->has_error()))
    throw fail(firstLine(out->geterror()), errno);
  out.reset();
  atomic.commit();
}

Image readImage(const std::string& path) {
  ImageChannels ignored;
  return readImage(path, ignored);
}

Image readImage(const std::string& path, ImageChannels& matched) {
  // Ask for the file's own values; straight alpha is premultiplied below, once.
  OIIO::ImageSpec config;
  config.attribute("oiio:UnassociatedAlpha", 1);
  std::unique_ptr<OIIO::ImageInput> in = OIIO::ImageInput::open(path, &config);
  if (!in)
    throw IoError("cannot read image " + path + ": " + OIIO::geterror() +
                  " (check the path and that it is a PNG, TIFF, EXR or other image file)");
  const OIIO::ImageSpec& spec = in->spec();
  if (spec.width <= 0 || spec.height <= 0 || spec.nchannels <= 0)
    throw IoError("cannot read image " + path + ": it has no pixels");
  const int channels = spec.nchannels;
  std::vector<float> raw(spec.image_pixels() * size_t(channels));
  if (!in->read_image(0, 0, 0, channels, OIIO::TypeDesc::FLOAT, raw.data()))
    throw IoError("cannot read image " + path + ": " + in->geterror());

  // Up to three colour channels in file order, skipping alpha; grey is replicated.
  const int alphaIndex = spec.alpha_channel < channels ? spec.alpha_channel : -1;
  int colour[3];
  int colourCount = 0;
  for (int c = 0; c < channels && colourCount < 3; ++c)
    if (c != alphaIndex) colour[colourCount++] = c;
  for (int c = colourCount; c < 3; ++c) colour[c] = colourCount > 0 ? colour[0] : -1;
  const bool straight = alphaIndex >= 0 && spec.get_int_attribute("oiio:UnassociatedAlpha", 0) != 0;
  matched.count = channels;
  matched.alpha = alphaIndex >= 0;
  matched.words = colourCount == 0   ? "no colour (read as 0)"
                  : colourCount == 1 ? "grey, copied to R, G, B"
                  : colourCount == 2 ? "2 colour channels, B copied from R"
                                     : "RGB";
  matched.words += alphaIndex < 0 ? ", alpha read as 1 (opaque)"
                   : straight     ? ", straight alpha (premultiplied to compare)"
                                  : ", premultiplied alpha";
  if (channels > colourCount + (alphaIndex >= 0 ? 1 : 0))
    matched.words += "; of its " + std::to_string(channels) + " channels, the first 3 colour ones";

  Image image(uint32_t(spec.width), uint32_t(spec.height));
  const size_t count = size_t(spec.width) * size_t(spec.height);  // first slice only
  std::vector<float>& dst = image.data();
  for (size_t i = 0; i < count; ++i) {
    const float* p = &raw[i * channels];
    float* q = &dst[i * 4];
    const float alpha = alphaIndex >= 0 ? p[alphaIndex] : 1.0f;
    for (int c = 0; c < 3; ++c) {
      const float v = colour[c] >= 0 ? p[colour[c]] : 0.0f;
      q[c] = straight ? v * alpha : v;
    }
    q[3] = alpha;
  }
  return image;
}

}  // namespace octvol
