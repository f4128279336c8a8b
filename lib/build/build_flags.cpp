#include "lib/build/build_flags.h"

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>

#include "format/error.h"
#include "format/voxel_type.h"
#include "lib/build/pyramid.h"
#include "lib/util/number_list.h"

namespace octvol {

namespace {

int log2Exact(int v, const char* flag) {
  for (int k = 0; k < 31; ++k)
    if ((1 << k) == v) return k;
  throw UsageError(std::string(flag) + " " + std::to_string(v) + " is not a power of two");
}

// "auto" -> 0 (BuildOptions' auto), else a count of levels >= 1.
int parseLevels(const std::string& text) {
  if (text == "auto") return 0;
  const auto v = readRealList(text);
  if (!v || v->size() != 1 || !((*v)[0] >= 1) || (*v)[0] != std::floor((*v)[0]) ||
      (*v)[0] > format::kMaxLevels)
    throw UsageError("--levels '" + text + "': expected auto or a whole number of levels, 1 (no " +
                     "pyramid) to " + std::to_string(format::kMaxLevels));
  return int((*v)[0]);
}

}  // namespace

glm::dvec3 parseSpacing(const std::string& text) {
  const auto v = readRealList(text);
  if (!v || v->size() != 3)
    throw UsageError("--spacing '" + text + "': expected X,Y,Z (e.g. 0.7,0.7,1.25)");
  for (double d : *v)
    if (!(d > 0))
      throw UsageError("--spacing '" + text + "': each spacing must be a positive number");
  return {(*v)[0], (*v)[1], (*v)[2]};
}

glm::dmat4 parseAffine(const std::string& text) {
  const auto v = readRealList(text);
  if (!v || v->size() != 12)
    throw UsageError("--affine '" + text +
                     "': expected 12 numbers, the 3 x 4 index-to-world matrix row by row "
                     "(e.g. -1,0,0,90,0,1,0,-126,0,0,1,-72 for an LAS 1 mm volume)");
  glm::dmat4 a(1.0);
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) {
      const double x = (*v)[size_t(4 * r + c)];
      if (!std::isfinite(x))
        throw UsageError("--affine '" + text + "': every entry must be finite");
      a[c][r] = x;  // glm: a[column][row]
    }
  const glm::dmat3 m(a);
  const double longest = std::max({glm::length(m[0]), glm::length(m[1]), glm::length(m[2])});
  if (!(std::abs(glm::determinant(m)) > 1e-9 * longest * longest * longest))
    throw UsageError("--affine '" + text +
                     "': the matrix is singular (its voxels would have no volume)");
  return a;
}

ByteOrder parseByteOrder(const std::string& text, const char* flag) {
  if (text == "little" || text == "le") return ByteOrder::kLittle;
  if (text == "big" || text == "be") return ByteOrder::kBig;
  throw UsageError(std::string(flag) + " '" + text + "': expected little or big");
}

BuildOptions buildOptionsFromFlags(const BuildFlags& a) {
  BuildOptions opt;
  for (const std::string& r : a.ranges) opt.ranges.push_back(parseRangeSpec(r));
  if (!a.ratios.empty()) opt.ratios = BlockRatios::parse(a.ratios);
  opt.brickLog2 = log2Exact(a.brick, "--brick");
  opt.zstdLevel = a.level;
  opt.levels = parseLevels(a.levels);
  if (a.reduce) opt.reduction = parseReduction(*a.reduce);
  opt.labels = a.labels;
  opt.intensity = a.intensity;
  opt.background = a.background;
  opt.overwrite = a.force;
  opt.commandLine = a.commandLine;
  if (a.nan == "reject")
    opt.nan = NanPolicy::kReject;
  else if (a.nan == "empty")
    opt.nan = NanPolicy::kEmpty;
  else
    throw UsageError("--nan '" + a.nan + "': expected reject or empty");
  return opt;
}

VolumeOverrides volumeOverridesFromFlags(const BuildFlags& a) {
  VolumeOverrides given;
  if (a.dims) given.dims = parseDims(*a.dims);
  if (a.type) {
    if (auto wide = parseWideType(*a.type)) {
      given.wideType = *wide;  // stored narrower, or refused naming --convert (wide_source.cpp)
    } else {
      auto type = format::parseVoxelType(*a.type);
      if (!type)
        throw UsageError("--type '" + *a.type +
                         "': expected uint8, uint16, int16, float32, int32, uint32 or float64");
      given.type = *type;
    }
  }
  if (a.endian) given.byteOrder = parseByteOrder(*a.endian, "--endian");
  if (a.header) {
    if (*a.header < 0)
      throw UsageError("--header " + std::to_string(*a.header) + ": expected 0 or more bytes");
    given.headerBytes = uint64_t(*a.header);
  }
  if (a.spacing) given.spacing = parseSpacing(*a.spacing);
  if (a.affine) given.affine = parseAffine(*a.affine);
  if (a.series) given.series = *a.series;
  if (a.convert) {
    const auto type = format::parseVoxelType(*a.convert);
    if (!type)
      throw UsageError("--convert '" + *a.convert + "': expected uint8, uint16, int16 or float32");
    given.convert = *type;
  }
  return given;
}

}  // namespace octvol
