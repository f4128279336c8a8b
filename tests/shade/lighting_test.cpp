#include "lib/shade/lighting.h"

#include <gtest/gtest.h>

#include <cmath>
#include <glm/geometric.hpp>
#include <glm/trigonometric.hpp>
#include <numbers>

#include "format/error.h"

namespace octvol {
namespace {

const glm::vec3 kToViewer(0.0f, 0.0f, -1.0f);  // the viewer looks along +z
const glm::vec3 kRgb(0.8f, 0.5f, 0.2f);

void expectVecNear(const glm::vec3& got, const glm::vec3& want, float tolerance) {
  EXPECT_NEAR(got.x, want.x, tolerance);
  EXPECT_NEAR(got.y, want.y, tolerance);
  EXPECT_NEAR(got.z, want.z, tolerance);
}

Lighting oneLight(glm::vec3 direction, float intensity) {
  Lighting lighting;
  lighting.ambient = 0.1f;
  lighting.diffuse = 0.6f;
  lighting.specular = 0.3f;
  lighting.shininess = 16.0f;
  lighting.lights = {{glm::normalize(direction), intensity}};
  return lighting;
}

TEST(LightingTest, HeadOnLightGivesAmbientDiffuseAndSpecular) {
  const Lighting lighting = oneLight({0, 0, -1}, 0.8f);
  // The gradient points away from the viewer, so the surface faces the viewer and light.
  const glm::vec3 got = shade(lighting, kRgb, {0, 0, 2.0f}, kToViewer, 0.0f);
  expectVecNear(got, kRgb * (0.1f + 0.6f * 0.8f) + glm::vec3(0.3f * 0.8f), 1e-6f);
}

TEST(LightingTest, DiffuseFollowsLambertAndSpecularTheHalfVector) {
  const float angle = glm::radians(50.0f);
  const Lighting lighting = oneLight({std::sin(angle), 0, -std::cos(angle)}, 1.0f);
  const glm::vec3 got = shade(lighting, kRgb, {0, 0, 1}, kToViewer, 0.0f);
  // N = -z; H sits halfway between the light and the viewer, 25 degrees off N.
  const float nDotH = std::cos(angle / 2);
  expectVecNear(got,
                kRgb * (0.1f + 0.6f * std::cos(angle)) + glm::vec3(0.3f * std::pow(nDotH, 16.0f)),
                1e-6f);
}

TEST(LightingTest, PaperDefaultFacingTheViewer) {
  const Lighting lighting = Lighting::paperDefault();
  EXPECT_NO_THROW(lighting.validate());
  ASSERT_EQ(lighting.lights.size(), 4u);
  EXPECT_FLOAT_EQ(lighting.ambient, 0.15f);
  EXPECT_FLOAT_EQ(lighting.diffuse, 0.7f);
  EXPECT_FLOAT_EQ(lighting.specular, 0.25f);
  EXPECT_FLOAT_EQ(lighting.shininess, 24.0f);
  EXPECT_EQ(lighting.depthCue, 0.0f);
  // One head-on key light, three fills 40 degrees off the viewing axis, all in front.
  expectVecNear(lighting.lights[0].direction, {0, 0, -1}, 0.0f);
  EXPECT_FLOAT_EQ(lighting.lights[0].intensity, 0.6f);
  for (size_t i = 1; i < 4; ++i) {
    EXPECT_NEAR(glm::dot(lighting.lights[i].direction, kToViewer), std::cos(glm::radians(40.0f)),
                1e-6f);
    EXPECT_FLOAT_EQ(lighting.lights[i].intensity, 0.25f);
  }
  EXPECT_GT(lighting.lights[1].direction.y, 0.0f);  // upper left
  EXPECT_LT(lighting.lights[1].direction.x, 0.0f);
  EXPECT_GT(lighting.lights[2].direction.y, 0.0f);  // upper right
  EXPECT_GT(lighting.lights[2].direction.x, 0.0f);
  EXPECT_LT(lighting.lights[3].direction.y, 0.0f);  // below

  const glm::vec3 got = shade(lighting, kRgb, {0, 0, 1}, kToViewer, 0.0f);
  const float c40 = std::cos(glm::radians(40.0f)), c20 = std::cos(glm::radians(20.0f));
  const glm::vec3 want = kRgb * (0.15f + 0.7f * (0.6f + 3 * 0.25f * c40)) +
                         glm::vec3(0.25f * (0.6f + 3 * 0.25f * std::pow(c20, 24.0f)));
  expectVecNear(got, want, 1e-5f);
}

TEST(LightingTest, TwoSidedAndIndependentOfGradientLength) {
  const Lighting lighting = Lighting::paperDefault();
  const glm::vec3 gradients[] = {
      {0.3f, -0.2f, 0.9f}, {1, 0, 0}, {-0.5f, 0.7f, -0.1f}, {0, 1e-3f, 0}};
  for (const glm::vec3& g : gradients) {
    const glm::vec3 front = shade(lighting, kRgb, g, kToViewer, 0.0f);
    expectVecNear(shade(lighting, kRgb, -g, kToViewer, 0.0f), front, 1e-6f);
    expectVecNear(shade(lighting, kRgb, 37.0f * g, kToViewer, 0.0f), front, 1e-5f);
  }
}

TEST(LightingTest, ZeroGradientIsUnlit) {
  const Lighting lighting = Lighting::paperDefault();
  const glm::vec3 flat = kRgb * (lighting.ambient + lighting.diffuse);
  expectVecNear(shade(lighting, kRgb, {0, 0, 0}, kToViewer, 0.0f), flat, 1e-6f);
  expectVecNear(shade(lighting, kRgb, {5e-7f, 0, 0}, kToViewer, 0.0f), flat, 1e-6f);
  // Just above the threshold the sample is lit (edge-on to the key light here).
  EXPECT_NE(shade(lighting, kRgb, {2e-6f, 0, 0}, kToViewer, 0.0f), flat);
}

TEST(LightingTest, DepthCueScalesTheColour) {
  Lighting lighting = Lighting::paperDefault();
  const glm::vec3 g(0.2f, 0.4f, 1.0f);
  const glm::vec3 near = shade(lighting, kRgb, g, kToViewer, 0.6f);  // depthCue 0: no effect
  expectVecNear(near, shade(lighting, kRgb, g, kToViewer, 0.0f), 0.0f);
  lighting.depthCue = 0.5f;
  expectVecNear(shade(lighting, kRgb, g, kToViewer, 0.0f), near, 1e-6f);
  expectVecNear(shade(lighting, kRgb, g, kToViewer, 0.6f), near * 0.7f, 1e-6f);
  expectVecNear(shade(lighting, kRgb, g, kToViewer, 1.0f), near * 0.5f, 1e-6f);
  expectVecNear(shade(lighting, kRgb, {0, 0, 0}, kToViewer, 1.0f),
                kRgb * (lighting.ambient + lighting.diffuse) * 0.5f, 1e-6f);
}

TEST(LightingTest, LightOppositeTheViewerHasNoHighlightAndNoNan) {
  const Lighting lighting = oneLight({0, 0, 1}, 1.0f);
  const glm::vec3 got = shade(lighting, kRgb, {0, 0, 1}, kToViewer, 0.0f);
  // Two-sided diffuse still lights it fully; the half-vector is undefined, so no highlight.
  expectVecNear(got, kRgb * (0.1f + 0.6f), 1e-6f);
}

TEST(LightingTest, ShadeUsesAtMostFourLights) {
  Lighting four = Lighting::paperDefault();
  Lighting five = four;
  five.lights.push_back({{1, 0, 0}, 5.0f});
  const glm::vec3 g(1.0f, 0.2f, 0.3f);
  expectVecNear(shade(five, kRgb, g, kToViewer, 0.0f), shade(four, kRgb, g, kToViewer, 0.0f), 0.0f);
  Lighting none = four;
  none.lights.clear();
  expectVecNear(shade(none, kRgb, g, kToViewer, 0.0f), kRgb * none.ambient, 1e-6f);
}

TEST(LightingTest, ValidateRejectsWhatShadeCannotHonour) {
  Lighting lighting = Lighting::paperDefault();
  lighting.lights.push_back({{1, 0, 0}, 0.1f});
  EXPECT_THROW(lighting.validate(), UsageError);

  lighting = Lighting::paperDefault();
  lighting.lights[2].direction = {0, 0, -1.01f};
  try {
    lighting.validate();
    FAIL() << "expected UsageError";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find("light 2"), std::string::npos) << e.what();
  }
  lighting.lights[2].direction = {0, 0, -1.0005f};  // within 1e-3
  EXPECT_NO_THROW(lighting.validate());

  lighting = Lighting::paperDefault();
  lighting.depthCue = 1.5f;
  EXPECT_THROW(lighting.validate(), UsageError);
  lighting = Lighting::paperDefault();
  lighting.specular = -0.1f;
  EXPECT_THROW(lighting.validate(), UsageError);
  lighting = Lighting::paperDefault();
  lighting.lights[0].intensity = NAN;
  EXPECT_THROW(lighting.validate(), UsageError);
}

}  // namespace
}  // namespace octvol
