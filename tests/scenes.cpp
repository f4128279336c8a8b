#include "tests/scenes.h"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdio>
#include <cstring>
#include <glm/gtc/matrix_transform.hpp>
#include <random>

#include "format/brick_codec.h"
#include "format/layout.h"
#include "format/version.h"
#include "lib/build/builder.h"
#include "tests/memory_source.h"
#include "tests/test_util.h"

namespace octvol::test {

void buildPartsScene(const std::string& path, int levels) {
  const glm::u32vec3 d(64, 56, 60);
  const std::vector<uint8_t> voxels = blobs(d, 11, {.count = 6, .minRadius = 3, .slope = 1.2});
  MemorySource src(voxels, d, VoxelType::kUInt8);
  BuildOptions opt;
  opt.brickLog2 = 4;
  opt.ranges = {parseRangeSpec("vis=40:255")};
  opt.overwrite = true;
  opt.levels = levels;
  buildOctreeVolume(src, path, opt);
}

std::vector<uint8_t> blobs(const glm::u32vec3& d, uint64_t seed, const BlobShape& shape) {
  std::mt19937_64 rng(seed);
  std::uniform_real_distribution<double> u(0, 1);
  std::vector<uint8_t> v(size_t(d.x) * d.y * d.z, 0);
  for (int n = 0; n < shape.count; ++n) {
    const glm::dvec3 c(u(rng) * d.x, u(rng) * d.y, u(rng) * d.z);
    const double r = shape.minRadius + u(rng) * 0.3 * std::min({d.x, d.y, d.z});
    for (uint32_t z = 0; z < d.z; ++z)
      for (uint32_t y = 0; y < d.y; ++y)
        for (uint32_t x = 0; x < d.x; ++x) {
          const double t = 1 - std::hypot(x - c.x, y - c.y, z - c.z) / r;
          uint8_t& o = v[x + size_t(d.x) * (y + size_t(d.y) * z)];
          if (t > 0) o = std::max(o, uint8_t(shape.top * std::min(1.0, shape.slope * t)));
        }
  }
  return v;
}

std::vector<uint8_t> wave(const glm::u32vec3& d) {
  std::vector<uint8_t> v(size_t(d.x) * d.y * d.z);
  for (uint32_t z = 0; z < d.z; ++z)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t x = 0; x < d.x; ++x) {
        const double f =
            140 + 60 * std::sin(x / 9.0) * std::cos(y / 11.0) + 40 * std::sin(z / 7.0 + x / 13.0);
        v[x + size_t(d.x) * (y + size_t(d.y) * z)] = uint8_t(std::clamp(f, 0.0, 255.0));
      }
  return v;
}

std::vector<CameraSpec> hardViews(uint32_t size, int randomViews) {
  std::vector<CameraSpec> views;
  auto dir = [&](double x, double y, double z, double zoom = 1) {
    CameraSpec c;
    c.width = c.height = size;
    c.direction = glm::dvec3(x, y, z);
    c.up = std::abs(z) > 0.9 ? glm::dvec3(0, 1, 0) : glm::dvec3(0, 0, 1);
    c.zoom = zoom;
    views.push_back(c);
  };
  dir(1, 0, 0), dir(0, -1, 0), dir(0, 0, 1), dir(-1, 0, 0);  // axis-aligned: zero components
  dir(1, 1, 0), dir(1, -1, 1), dir(0, 1, 1);                 // 45-degree diagonals
  dir(1, 1e-7, 0), dir(1e-6, -1, 1e-6), dir(1, 0, -1e-5);    // a hair off an axis
  dir(0.3, 0.5, 0.8, 8.0), dir(-0.6, 0.2, 0.4, 0.125);       // zoom x8 and x1/8
  dir(0.42, -0.71, 0.33, 1.4), dir(-0.2, -0.9, -0.4, 0.8);   // oblique, zoomed in and out
  std::mt19937_64 rng(42);
  std::normal_distribution<double> n(0, 1);
  for (int i = 0; i < randomViews; ++i) dir(n(rng), n(rng), n(rng), 0.7 + (i % 4) * 0.5);
  return views;
}

glm::dmat3 obliqueRotation() {
  return glm::dmat3(glm::rotate(glm::dmat4(1.0), 0.5, glm::normalize(glm::dvec3(1, 2, 3))));
}

void setObliqueWorld(VolumeInfo& info) {
  const glm::dvec3 spacing(0.9, 1.1, 1.3);
  glm::dmat4 a(obliqueRotation() * glm::dmat3(glm::scale(glm::dmat4(1.0), spacing)));
  a[3] = glm::dvec4(-40, 12, 7, 1);
  info.spacing = spacing;
  info.affine = a;
  info.affineSource = "test";
}

CameraSpec obliqueTurnedBack(CameraSpec c) {
  const glm::dmat3 back = glm::transpose(obliqueRotation());
  c.direction = back * *c.direction;
  c.up = back * c.up;
  return c;
}

void setSpacing(const std::string& octvPath, const glm::dvec3& spacing) {
  std::vector<uint8_t> b = readFile(octvPath);
  format::FileHeader h;
  std::memcpy(&h, b.data(), sizeof h);
  h.spacing[0] = spacing.x, h.spacing[1] = spacing.y, h.spacing[2] = spacing.z;
  h.checksum = format::checksum64(&h, offsetof(format::FileHeader, checksum));
  std::memcpy(b.data(), &h, sizeof h);
  if (h.minor >= format::kMinorWorld) {
    // The world of a file built without an orientation is diag(spacing): keep it so,
    // since renderers place the camera in it.
    format::WorldExtension w;
    std::memcpy(&w, b.data() + format::kWorldExtensionOffset, sizeof w);
    for (int a = 0; a < 3; ++a) w.affine[4 * a + a] = h.spacing[a];
    w.checksum = format::checksum64(&w, offsetof(format::WorldExtension, checksum));
    std::memcpy(b.data() + format::kWorldExtensionOffset, &w, sizeof w);
  }
  writeFile(octvPath, b);
}

std::string describe(const CameraSpec& c) {
  char s[200];
  const glm::dvec3 d = c.direction.value_or(glm::dvec3(std::nan(""), std::nan(""), std::nan("")));
  std::snprintf(s, sizeof s, "direction (%g,%g,%g) zoom %g pan (%g,%g) step %g %ux%u", d.x, d.y,
                d.z, c.zoom, c.pan.x, c.pan.y, c.step, c.width, c.height);
  return s;
}

Image opaqueNoise(uint32_t width, uint32_t height, uint64_t seed) {
  Image image(width, height);
  const std::vector<uint8_t> bytes = randomBytes(image.data().size(), seed);
  for (size_t i = 0; i < bytes.size(); ++i) image.data()[i] = float(bytes[i]) / 255.0f;
  for (size_t i = 3; i < bytes.size(); i += 4) image.data()[i] = 1.0f;
  return image;
}

bool identical(const Image& a, const Image& b) {
  return a.width() == b.width() && a.height() == b.height() &&
         std::memcmp(a.data().data(), b.data().data(), a.data().size() * sizeof(float)) == 0;
}

float maxDifference(const Image& a, const Image& b) {
  float m = 0;
  for (size_t i = 0; i < a.data().size(); ++i) m = std::max(m, std::abs(a.data()[i] - b.data()[i]));
  return m;
}

RenderSetup surfaceSetup(RcMethod m) {
  RenderSetup s;
  s.method = m;
  s.transferFunction = TransferFunction::preset("surface", 0, 255);
  return s;
}

}  // namespace octvol::test
