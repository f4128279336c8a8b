// Writes small TIFF files with OpenImageIO for the TIFF reader's tests: pages of any
// sample type and channel count, with an ImageDescription and resolution tags.
#pragma once

#include <cstdint>
#include <string>
#include <vector>

namespace octvol::test {

struct TiffPageSpec {
  uint32_t width = 1, height = 1;
  std::string type = "uint8";  // OpenImageIO's names: uint8, uint16, int16, float, uint32, ...
  int channels = 1;
  std::string description;                 // ImageDescription, when not empty
  float xResolution = 0, yResolution = 0;  // written when > 0
  std::string resolutionUnit;              // "none", "in", "cm"; written when not empty
  std::string compression = "zip";
};

// One file with a page per entry of `pages` (raw samples, host order, x fastest,
// channels interleaved); `specs` has one entry per page, or one for all of them.
void writeTiff(const std::string& path, const std::vector<TiffPageSpec>& specs,
               const std::vector<std::vector<uint8_t>>& pages);

}  // namespace octvol::test
