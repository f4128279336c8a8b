// FrameShading's table over quantized normals against its exact evaluation: the
// error the table adds over random gradients, lights and views, on the octahedral
// map's seams and corners in particular; and the cases with no normal, which the
// table must leave exactly as they were.
#include "lib/shade/frame_shading.h"

#include <gtest/gtest.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>
#include <limits>
#include <random>

namespace octvol {
namespace {

using Rng = std::mt19937_64;

glm::vec3 unitVector(Rng& rng) {
  std::normal_distribution<float> n;
  glm::vec3 v;
  do v = glm::vec3(n(rng), n(rng), n(rng));
  while (glm::dot(v, v) < 1e-6f);
  return glm::normalize(v);
}

float uniform(Rng& rng, float lo, float hi) {
  return std::uniform_real_distribution<float>(lo, hi)(rng);
}

// A frame as the renderer makes one: viewFromGradient = R diag(1 / spacing) for a
// random rotation R and spacing, the viewer along -z of view space.
struct Frame {
  Lighting lighting;
  glm::mat3 viewFromGradient{1.0f};
  glm::vec3 inverseSpacing{1.0f};
};

Frame randomFrame(Rng& rng, float maxShininess) {
  Frame f;
  const glm::vec3 x = unitVector(rng);
  const glm::vec3 y = glm::normalize(glm::cross(x, unitVector(rng)));
  const glm::mat3 rotation(x, y, glm::cross(x, y));
  f.inverseSpacing = 1.0f / glm::vec3(uniform(rng, 0.3f, 3.0f), uniform(rng, 0.3f, 3.0f),
                                      uniform(rng, 0.3f, 3.0f));
  f.viewFromGradient =
      rotation * glm::mat3(glm::vec3(f.inverseSpacing.x, 0, 0), glm::vec3(0, f.inverseSpacing.y, 0),
                           glm::vec3(0, 0, f.inverseSpacing.z));
  Lighting& l = f.lighting;
  l.ambient = uniform(rng, 0.0f, 0.3f);
  l.diffuse = uniform(rng, 0.3f, 0.8f);
  l.specular = uniform(rng, 0.0f, 0.4f);
  l.shininess = uniform(rng, 1.0f, maxShininess);
  // Lights anywhere, some behind the surface or opposite the viewer; their
  // intensities add up to at most 1.5 (the paper's add up to 1.35).
  const int count = 1 + int(rng() % 4);
  for (int i = 0; i < count; ++i)
    l.lights.push_back({unitVector(rng), uniform(rng, 0.1f, 1.5f / float(count))});
  if (rng() % 8 == 0) l.lights[0].direction = {0, 0, 1};  // no half vector
  return f;
}

Frame paperFrame() {
  Frame f;
  f.lighting = Lighting::paperDefault();
  return f;
}

// The paper's lights in a random view of a volume of random spacing.
Frame paperFrame(Rng& rng) {
  Frame f = randomFrame(rng, 2);
  f.lighting = Lighting::paperDefault();
  return f;
}

const glm::vec3 kTowardsViewer(0, 0, -1);

FrameShading shading(const Frame& f, ShadingEvaluation e) {
  return FrameShading(
      f.lighting, kTowardsViewer, f.viewFromGradient,
      glm::mat3(glm::vec3(f.inverseSpacing.x, 0, 0), glm::vec3(0, f.inverseSpacing.y, 0),
                glm::vec3(0, 0, f.inverseSpacing.z)),
      e);
}

// Worst and root-mean-square difference per colour channel.
struct Error {
  double max = 0, sumSquares = 0;
  size_t count = 0;
  void add(const glm::vec3& a, const glm::vec3& b) {
    for (int c = 0; c < 3; ++c) {
      const double d = std::abs(double(a[c]) - double(b[c]));
      max = std::max(max, d);
      sumSquares += d * d;
      ++count;
    }
  }
  double rms() const { return std::sqrt(sumSquares / double(count)); }
};

// A gradient in volume units whose view-space direction is `view`, at a random
// length over many magnitudes.
glm::vec3 gradientFor(const Frame& f, const glm::vec3& view, Rng& rng) {
  return glm::inverse(f.viewFromGradient) * view * std::pow(10.0f, uniform(rng, -4.0f, 4.0f));
}

// Both evaluations of one frame over `gradients` view-space directions, with random
// colours and depths.
template <class Directions>
void compare(const Frame& f, Rng& rng, int gradients, Directions direction, Error& e) {
  const FrameShading table = shading(f, ShadingEvaluation::kTable);
  const FrameShading exact = shading(f, ShadingEvaluation::kExact);
  ASSERT_EQ(table.evaluation(), ShadingEvaluation::kTable);
  ASSERT_EQ(exact.evaluation(), ShadingEvaluation::kExact);
  for (int n = 0; n < gradients; ++n) {
    const glm::vec3 g = gradientFor(f, direction(rng), rng);
    const glm::vec3 rgb(uniform(rng, 0, 1), uniform(rng, 0, 1), uniform(rng, 0, 1));
    const float depth = uniform(rng, 0, 1);
    e.add(table.apply(rgb, g, depth), exact.apply(rgb, g, depth));
  }
}

// Measured (129 x 129 nodes): the paper's lights max 2.6e-4, RMS 4.8e-5; random
// frames (shininess up to 64) max 4.4e-3, RMS 7.6e-5; the seams max 1.7e-3. Broken
// tables fail: read nearest-node, 9.2e-3 with the paper's lights, 3.5e-2 on random
// frames; without the nodes continued past the equator, 4.6e-2 on random frames and
// 1.3e-2 on the seams; without turning z < 0 over, 4.0e-2 and 0.35. A table of both
// sums (the diffuse one too, 128 x 128 nodes) gave 7.2e-3 and 1.2e-2: |N.L|'s crease.
TEST(FrameShading, TableIsWithinAThousandthOfExactWithThePaperLights) {
  Rng rng(1);
  Error e;
  for (int frame = 0; frame < 40; ++frame)
    compare(frame == 0 ? paperFrame() : paperFrame(rng), rng, 10000, unitVector, e);
  std::printf("paper lights: table vs exact max %.2e, RMS %.2e over %zu channels\n", e.max, e.rms(),
              e.count);
  EXPECT_LT(e.max, 1.0 / 1000);
  EXPECT_LT(e.rms(), 1.0 / 10000);
}

TEST(FrameShading, TableIsWithinTwoOver255OfExactOnRandomFrames) {
  Rng rng(2);
  Error e;
  for (int frame = 0; frame < 200; ++frame) compare(randomFrame(rng, 64), rng, 5000, unitVector, e);
  std::printf("random frames: table vs exact max %.2e, RMS %.2e over %zu channels\n", e.max,
              e.rms(), e.count);
  EXPECT_LT(e.max, 2.0 / 255);
  EXPECT_LT(e.rms(), 1.5e-4);
}

// The map's seams, in view space (the table's axes): the equator (the diamond's
// edge, where the lower half is turned over onto the upper), the octahedron's edges
// through the poles (the creases x = 0 and y = 0) and its vertices.
TEST(FrameShading, TableIsAsCloseOnTheSeamsAndCorners) {
  Rng rng(3);
  auto near = [](glm::vec3 v, float spread) {
    return [v, spread](Rng& r) {
      return glm::normalize(
          v + spread * glm::vec3(uniform(r, -1, 1), uniform(r, -1, 1), uniform(r, -1, 1)));
    };
  };
  auto equator = [](Rng& r) {
    const float a = uniform(r, 0, 6.2831853f);
    return glm::normalize(glm::vec3(std::cos(a), std::sin(a), uniform(r, -1e-3f, 1e-3f)));
  };
  auto edge = [](Rng& r) {  // x = 0 or y = 0, any z
    glm::vec3 v = unitVector(r);
    v[r() % 2] = uniform(r, -1e-3f, 1e-3f);
    return glm::normalize(v);
  };
  Error e;
  for (int frame = 0; frame < 60; ++frame) {
    const Frame f = frame % 4 == 0 ? paperFrame(rng) : randomFrame(rng, 64);
    compare(f, rng, 3000, equator, e);
    compare(f, rng, 3000, edge, e);
    for (const glm::vec3& v : {glm::vec3(1, 0, 0), glm::vec3(-1, 0, 0), glm::vec3(0, 1, 0),
                               glm::vec3(0, -1, 0), glm::vec3(0, 0, 1), glm::vec3(0, 0, -1)}) {
      compare(f, rng, 300, near(v, 0.02f), e);
      compare(f, rng, 50, near(v, 0.0f), e);  // the vertex itself
    }
  }
  std::printf("seams and corners: table vs exact max %.2e, RMS %.2e over %zu channels\n", e.max,
              e.rms(), e.count);
  EXPECT_LT(e.max, 2.0 / 255);
  EXPECT_LT(e.rms(), 1.5e-4);
}

// Two-sided: a gradient and its opposite read the same table entries, and shade to
// the same bits.
TEST(FrameShading, TableIsTwoSided) {
  Rng rng(4);
  const Frame f = randomFrame(rng, 40);
  const FrameShading table = shading(f, ShadingEvaluation::kTable);
  const glm::vec3 rgb(0.8f, 0.5f, 0.2f);
  for (int n = 0; n < 10000; ++n) {
    const glm::vec3 g = gradientFor(f, unitVector(rng), rng);
    const glm::vec3 a = table.apply(rgb, g, 0.3f), b = table.apply(rgb, -g, 0.3f);
    if ((f.viewFromGradient * g).z != 0) {  // the table's equator: either side may be read
      EXPECT_EQ(a, b) << g.x << "," << g.y << "," << g.z;
    } else {
      EXPECT_NEAR(glm::length(a - b), 0.0f, 1e-6f);
    }
  }
}

bool sameBits(const glm::vec3& a, const glm::vec3& b) { return std::memcmp(&a, &b, sizeof a) == 0; }

// No normal (flat, NaN, infinite, or too long for a float): the table is not read,
// and the colour is the exact path's, bit for bit.
TEST(FrameShading, GradientsWithNoNormalShadeExactlyAsBefore) {
  const float nan = std::numeric_limits<float>::quiet_NaN(),
              inf = std::numeric_limits<float>::infinity();
  const glm::vec3 gradients[] = {{0, 0, 0},        {5e-7f, 0, 0},     {0, -3e-7f, 2e-7f},
                                 {nan, 0, 0},      {1, nan, 1},       {nan, nan, nan},
                                 {inf, 0, 0},      {0, -inf, 1},      {inf, -inf, inf},
                                 {3e19f, 0, 0},    {2e19f, 2e19f, 0}, {-1e38f, 1e38f, 1e38f},
                                 {nan, inf, 1e30f}};
  Rng rng(5);
  for (int frame = 0; frame < 20; ++frame) {
    Frame f = frame == 0 ? paperFrame() : randomFrame(rng, 64);
    f.lighting.depthCue = frame % 2 ? 0.4f : 0.0f;
    const FrameShading table = shading(f, ShadingEvaluation::kTable);
    const FrameShading exact = shading(f, ShadingEvaluation::kExact);
    const glm::vec3 rgb(0.7f, 0.4f, 0.9f);
    const glm::vec3 unlit =
        rgb * ((f.lighting.ambient + f.lighting.diffuse) * (1.0f - f.lighting.depthCue * 0.25f));
    for (const glm::vec3& w : gradients) {
      const glm::vec3 g = w / f.inverseSpacing;  // w in world units
      const glm::vec3 t = table.apply(rgb, g, 0.25f), x = exact.apply(rgb, g, 0.25f);
      EXPECT_TRUE(sameBits(t, x)) << g.x << "," << g.y << "," << g.z;
      EXPECT_TRUE(sameBits(x, unlit)) << g.x << "," << g.y << "," << g.z;
    }
    // Just above the flat threshold the sample is lit by the table, finitely.
    const glm::vec3 lit = table.apply(rgb, glm::vec3(2e-6f, 0, 0) / f.inverseSpacing, 0.25f);
    EXPECT_TRUE(std::isfinite(lit.x) && std::isfinite(lit.y) && std::isfinite(lit.z));
  }
}

// The exact evaluation is the formula of lighting.h's shade() (the model), and the
// table follows it within its bound, with any number of lights (none included).
TEST(FrameShading, BothFollowShadeWithZeroToFourLights) {
  Rng rng(6);
  for (int lights = 0; lights <= 4; ++lights) {
    Frame f = paperFrame();
    f.lighting.lights.resize(size_t(lights), {glm::vec3(0, 0, -1), 0.3f});
    for (int i = 1; i < lights; ++i) f.lighting.lights[size_t(i)].direction = unitVector(rng);
    const FrameShading table = shading(f, ShadingEvaluation::kTable);
    const FrameShading exact = shading(f, ShadingEvaluation::kExact);
    for (int n = 0; n < 2000; ++n) {
      const glm::vec3 g = unitVector(rng) * uniform(rng, 0.01f, 100.0f);
      const glm::vec3 rgb(uniform(rng, 0, 1), uniform(rng, 0, 1), uniform(rng, 0, 1));
      const glm::vec3 model = shade(f.lighting, rgb, g, kTowardsViewer, 0.0f);
      EXPECT_LT(glm::length(exact.apply(rgb, g, 0.0f) - model), 2e-4f);
      EXPECT_LT(glm::length(table.apply(rgb, g, 0.0f) - model), 2e-3f);
    }
  }
}

// Built once per frame, so it must be cheap: a generous bound that only a table
// grown by accident (or built a slow way) would break; the figure is printed.
TEST(FrameShading, TableBuildsInAFractionOfAMillisecond) {
  const Frame f = paperFrame();
  double best = 1e9;
  for (int run = 0; run < 20; ++run) {
    const auto start = std::chrono::steady_clock::now();
    const FrameShading table = shading(f, ShadingEvaluation::kTable);
    best = std::min(
        best, std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count());
  }
  std::printf("table of %d x %d nodes (%zu KiB), 4 lights: built in %.3f ms (best of 20)\n",
              FrameShading::kTableSize, FrameShading::kTableSize, FrameShading::kTableBytes / 1024,
              1e3 * best);
  EXPECT_LT(best, 20e-3);
}

}  // namespace
}  // namespace octvol
