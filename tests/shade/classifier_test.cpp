// The classifier's transparent ends: every value at or beyond zeroBelow() and
// zeroAbove() classifies to alpha 0 exactly, at any step, and they are tight.
#include "lib/shade/classifier.h"

#include <gtest/gtest.h>

#include <cmath>
#include <random>

namespace octvol {
namespace {

float alphaOf(const Classifier& c, float v) {
  Classifier::Lookup at;
  return c.locate(v, at) ? c.alpha(at) : 0.0f;
}

void expectZeroEnds(const TransferFunction& tf, float lo, float hi) {
  const Classifier unit(tf, 1.0);
  std::mt19937 rng(3);
  std::uniform_real_distribution<float> any(lo, hi);
  for (const double step : {0.25, 1.0, 3.0}) {
    const Classifier c(tf, step);
    EXPECT_EQ(c.zeroBelow(), unit.zeroBelow());
    EXPECT_EQ(c.zeroAbove(), unit.zeroAbove());
    for (int n = 0; n < 20000; ++n) {
      const float v = any(rng);
      if (v <= unit.zeroBelow() || v >= unit.zeroAbove()) {
        ASSERT_EQ(alphaOf(c, v), 0.0f) << v << " step " << step;
      }
    }
    // The ends themselves, and the float just outside them.
    EXPECT_EQ(alphaOf(c, unit.zeroBelow()), 0.0f);
    EXPECT_EQ(alphaOf(c, std::nextafter(unit.zeroBelow(), -INFINITY)), 0.0f);
    EXPECT_EQ(alphaOf(c, unit.zeroAbove()), 0.0f);
    EXPECT_EQ(alphaOf(c, std::nextafter(unit.zeroAbove(), INFINITY)), 0.0f);
  }
}

TEST(ClassifierZeroEnds, RampIsTransparentExactlyAtItsLowEnd) {
  const TransferFunction ramp = TransferFunction::preset("ramp", 0, 202);
  expectZeroEnds(ramp, -50, 300);
  const Classifier c(ramp, 1.0);
  EXPECT_EQ(c.zeroBelow(), 0.0f);  // the background value of a ramp over [min, max]
  EXPECT_GT(alphaOf(c, 0.5f), 0.0f);
  EXPECT_GT(c.zeroAbove(), 202.0f);  // alpha is 1 at the top: transparent only past it
  EXPECT_LT(c.zeroAbove(), 202.5f);
}

TEST(ClassifierZeroEnds, PlateausOfZeroAlphaCountWithinOneTableEntry) {
  // alpha 0 on [0, 50] and on [150, 200], visible between; colour everywhere.
  const TransferFunction tf({{0.0, 1, 1, 1, 0.0f},
                             {50.0, 1, 1, 1, 0.0f},
                             {100.0, 1, 0, 0, 0.8f},
                             {150.0, 1, 1, 1, 0.0f},
                             {200.0, 1, 1, 1, 0.0f}},
                            TfInterpolation::kLinear);
  expectZeroEnds(tf, -10, 210);
  const Classifier c(tf, 1.0);
  const float entry = 100.0f / 1023.0f;  // the support [50, 150] over 1024 entries
  EXPECT_GE(c.zeroBelow(), 50.0f - 2 * entry);
  EXPECT_LE(c.zeroBelow(), 50.0f);
  EXPECT_GE(c.zeroAbove(), 150.0f);
  EXPECT_LE(c.zeroAbove(), 150.0f + 2 * entry);
}

TEST(ClassifierZeroEnds, NothingVisibleMeansEveryValueIsTransparent) {
  const TransferFunction none({{0.0, 1, 1, 1, 0.0f}, {1.0, 1, 1, 1, 0.0f}},
                              TfInterpolation::kLinear);
  const Classifier c(none, 1.0);
  EXPECT_EQ(c.zeroBelow(), INFINITY);
  EXPECT_EQ(c.zeroAbove(), -INFINITY);
}

}  // namespace
}  // namespace octvol
