// The test TIFF writer (tiff_writer.h): OpenImageIO's TIFF output, one subimage per page.
#include "tests/volume/tiff_writer.h"

#include <OpenImageIO/imageio.h>

#include <stdexcept>

namespace octvol::test {

namespace {

OIIO::ImageSpec specOf(const TiffPageSpec& p) {
  OIIO::ImageSpec s(int(p.width), int(p.height), p.channels, OIIO::TypeDesc(p.type));
  if (!p.description.empty()) s.attribute("ImageDescription", p.description);
  if (p.xResolution > 0) s.attribute("XResolution", p.xResolution);
  if (p.yResolution > 0) s.attribute("YResolution", p.yResolution);
  // OpenImageIO's writer derives YResolution from XResolution and this ratio.
  if (p.xResolution > 0 && p.yResolution > 0)
    s.attribute("PixelAspectRatio", p.yResolution / p.xResolution);
  if (!p.resolutionUnit.empty()) s.attribute("ResolutionUnit", p.resolutionUnit);
  s.attribute("compression", p.compression);
  return s;
}

}  // namespace

void writeTiff(const std::string& path, const std::vector<TiffPageSpec>& specs,
               const std::vector<std::vector<uint8_t>>& pages) {
  if (specs.empty() || (specs.size() != 1 && specs.size() != pages.size()) || pages.empty())
    throw std::invalid_argument("writeTiff: one spec, or one per page");
  std::vector<OIIO::ImageSpec> all;
  for (size_t i = 0; i < pages.size(); ++i) all.push_back(specOf(specs[specs.size() == 1 ? 0 : i]));
  auto out = OIIO::ImageOutput::create("tiff");
  if (!out) throw std::runtime_error("writeTiff: no TIFF writer: " + OIIO::geterror());
  for (size_t i = 0; i < pages.size(); ++i) {
    const bool ok = i == 0 ? out->open(path, int(all.size()), all.data())
                           : out->open(path, all[i], OIIO::ImageOutput::AppendSubimage);
    if (!ok) throw std::runtime_error("writeTiff: open " + path + ": " + out->geterror());
    if (pages[i].size() != all[i].image_bytes())
      throw std::invalid_argument("writeTiff: page " + std::to_string(i) + " has the wrong size");
    if (!out->write_image(all[i].format, pages[i].data()))
      throw std::runtime_error("writeTiff: write " + path + ": " + out->geterror());
  }
  if (!out->close()) throw std::runtime_error("writeTiff: close " + path + ": " + out->geterror());
}

}  // namespace octvol::test
