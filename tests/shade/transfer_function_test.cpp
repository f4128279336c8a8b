#include "lib/shade/transfer_function.h"

#include <gtest/gtest.h>

#include <cmath>
#include <fstream>
#include <string>

#include "format/error.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

constexpr float kEps = 1e-6f;

// The message of the UsageError that parsing `text` throws, or "" if none.
std::string parseError(const std::string& text) {
  try {
    TransferFunction::parse(text, "tf.txt");
  } catch (const UsageError& e) {
    return e.what();
  }
  return "";
}

TransferFunction twoPoint(TfInterpolation interp) {
  return TransferFunction({{10.0, 0.0f, 0.2f, 1.0f, 0.0f}, {20.0, 1.0f, 0.6f, 0.0f, 1.0f}}, interp);
}

// --- Parsing -------------------------------------------------------------------

TEST(TransferFunctionTest, ParsesDocumentedExample) {
  const std::string text =
      "# Skin and bone for an 8-bit CT scan\n"
      "octvol-tf 1\n"
      "\n"
      "interpolation quadratic   # smooth, C1 at the control points\n"
      "  40   0.90 0.60 0.50  0.00\n"
      "  60   0.90 0.60 0.50  0.05\n"
      "\t90   0.90 0.60 0.50  0.05\r\n"
      " 140   0.95 0.92 0.84  0.00\n"
      " 160   0.95 0.92 0.84  0.90\n"
      " 255   1    1    1     0.90\n";
  TransferFunction tf = TransferFunction::parse(text, "skin_bone.tf");
  EXPECT_EQ(tf.interpolation(), TfInterpolation::kQuadratic);
  ASSERT_EQ(tf.points().size(), 6u);
  EXPECT_DOUBLE_EQ(tf.points()[0].value, 40.0);
  EXPECT_FLOAT_EQ(tf.points()[4].a, 0.9f);
  EXPECT_FLOAT_EQ(tf.points()[5].r, 1.0f);
  EXPECT_DOUBLE_EQ(tf.supportLo(), 40.0);
  EXPECT_DOUBLE_EQ(tf.supportHi(), 255.0);
}

TEST(TransferFunctionTest, ParsesLinearAndSignedNumbers) {
  TransferFunction tf = TransferFunction::parse(
      "octvol-tf 1\ninterpolation linear\n-1.5e2 0 0 0 0\n+3 1 1 1 1.0\n", "tf.txt");
  EXPECT_EQ(tf.interpolation(), TfInterpolation::kLinear);
  EXPECT_DOUBLE_EQ(tf.points()[0].value, -150.0);
  EXPECT_DOUBLE_EQ(tf.points()[1].value, 3.0);
}

TEST(TransferFunctionTest, ErrorsNameFileLineAndExpectation) {
  const std::string head = "octvol-tf 1\ninterpolation linear\n";
  struct Case {
    std::string text, mustContain;
  };
  const Case cases[] = {
      {"", "tf.txt:1: no content (expected 'octvol-tf 1'"},
      {"# only a comment\n\n", "tf.txt:2: no content"},
      {"volume 1\n", "tf.txt:1: not an octvol transfer function (expected 'octvol-tf 1'"},
      {"octvol-tf\n", "tf.txt:1: not an octvol"},
      {"# c\noctvol-tf 2\n", "tf.txt:2: unsupported transfer-function version '2' (expected 1)"},
      {"octvol-tf 1\n", "tf.txt:1: file ends before the interpolation line"},
      {"octvol-tf 1\ninterpolation cubic\n",
       "tf.txt:2: 'interpolation cubic' is not an interpolation line (expected 'interpolation "
       "linear' or 'interpolation quadratic')"},
      {"octvol-tf 1\n0 0 0 0 0\n", "tf.txt:2: '0 0 0 0 0' is not an interpolation line"},
      {head + "0 0 0 0\n", "tf.txt:3: control point has 4 field(s) (expected 5: VALUE R G B A)"},
      {head + "0 0 0 0 0 0\n", "tf.txt:3: control point has 6 field(s)"},
      {head + "0 0 0 0 0\n1 0 x 0 0\n", "tf.txt:4: 'x' is not a finite number"},
      {head + "0 0 0 0 0\n1 0 0.5f 0 0\n", "tf.txt:4: '0.5f' is not a finite number"},
      {head + "nan 0 0 0 0\n", "tf.txt:3: 'nan' is not a finite number"},
      {head + "inf 0 0 0 0\n", "tf.txt:3: 'inf' is not a finite number"},
      {head + "0 1.5 0 0 0\n", "tf.txt:3: red 1.5 is outside [0, 1] (expected colours and alpha"},
      {head + "0 0 0 0 -0.1\n", "tf.txt:3: alpha -0.1 is outside [0, 1]"},
      {head + "0 0 0 0 0\n0 0 0 0 1\n",
       "tf.txt:4: value 0 does not exceed the previous value 0 (expected strictly ascending"},
      {head + "5 0 0 0 0\n4 0 0 0 1\n", "tf.txt:4: value 4 does not exceed the previous value 5"},
      {head, "tf.txt:2: file ends after 0 control point(s) (expected at least 2)"},
      {head + "0 0 0 0 1\n\n# end\n", "tf.txt:5: file ends after 1 control point(s)"},
      {head + "0 0 0 0 0\ninterpolation linear\n", "tf.txt:4: control point has 2 field(s)"},
  };
  for (const Case& c : cases) {
    std::string message = parseError(c.text);
    EXPECT_NE(message.find(c.mustContain), std::string::npos)
        << "text:\n"
        << c.text << "\nmessage: " << message << "\nexpected: " << c.mustContain;
  }
}

TEST(TransferFunctionTest, ConstructorValidates) {
  EXPECT_THROW(TransferFunction({{0.0, 0, 0, 0, 1}}, TfInterpolation::kLinear), UsageError);
  EXPECT_THROW(TransferFunction({{1.0, 0, 0, 0, 0}, {1.0, 0, 0, 0, 1}}, TfInterpolation::kLinear),
               UsageError);
  EXPECT_THROW(TransferFunction({{0.0, 0, 0, 0, 0}, {1.0, 0, 2, 0, 1}}, TfInterpolation::kLinear),
               UsageError);
  EXPECT_THROW(TransferFunction({{NAN, 0, 0, 0, 0}, {1.0, 0, 0, 0, 1}}, TfInterpolation::kLinear),
               UsageError);
}

TEST(TransferFunctionTest, LoadReadsFileAndReportsMissingOne) {
  test::TempDir dir;
  const std::string path = dir.file("a.tf");
  {
    std::ofstream out(path);
    out << "octvol-tf 1\ninterpolation linear\n0 0 0 0 0\n1 1 1 1 1\n2 0 0 0 0\n";
  }
  TransferFunction tf = TransferFunction::load(path);
  EXPECT_EQ(tf.points().size(), 3u);
  EXPECT_NEAR(tf.at(1.5)[3], 0.5f, kEps);

  try {
    TransferFunction::load(dir.file("missing.tf"));
    FAIL() << "expected IoError";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("missing.tf"), std::string::npos) << e.what();
  }

  // A parse error in a loaded file names the path.
  {
    std::ofstream out(path);
    out << "octvol-tf 1\ninterpolation linear\n0 0 0 0\n";
  }
  try {
    TransferFunction::load(path);
    FAIL() << "expected UsageError";
  } catch (const UsageError& e) {
    EXPECT_NE(std::string(e.what()).find(path + ":3:"), std::string::npos) << e.what();
  }
}

// --- Evaluation ----------------------------------------------------------------

TEST(TransferFunctionTest, ZeroOutsideControlPoints) {
  for (TfInterpolation interp : {TfInterpolation::kLinear, TfInterpolation::kQuadratic}) {
    TransferFunction tf = twoPoint(interp);
    for (double v : {-1e9, 9.999, 20.0001, 1e9, double(NAN)}) {
      std::array<float, 4> rgba = tf.at(v);
      for (float c : rgba) EXPECT_EQ(c, 0.0f) << "value " << v;
    }
  }
  EXPECT_EQ(TransferFunction().at(0.0)[3], 0.0f);  // default-constructed: empty
}

TEST(TransferFunctionTest, ExactAtControlPoints) {
  for (TfInterpolation interp : {TfInterpolation::kLinear, TfInterpolation::kQuadratic}) {
    TransferFunction tf(
        {{0, 0.1f, 0.2f, 0.3f, 0.4f}, {1, 0.5f, 0.6f, 0.7f, 0.8f}, {3, 0.9f, 1.0f, 0.0f, 0.1f}},
        interp);
    for (const TfPoint& p : tf.points()) {
      std::array<float, 4> rgba = tf.at(p.value);
      EXPECT_FLOAT_EQ(rgba[0], p.r);
      EXPECT_FLOAT_EQ(rgba[1], p.g);
      EXPECT_FLOAT_EQ(rgba[2], p.b);
      EXPECT_FLOAT_EQ(rgba[3], p.a);
    }
  }
}

TEST(TransferFunctionTest, LinearInterpolatesBetweenNeighbours) {
  TransferFunction tf = twoPoint(TfInterpolation::kLinear);
  std::array<float, 4> rgba = tf.at(12.5);  // t = 0.25
  EXPECT_NEAR(rgba[0], 0.25f, kEps);
  EXPECT_NEAR(rgba[1], 0.3f, kEps);
  EXPECT_NEAR(rgba[2], 0.75f, kEps);
  EXPECT_NEAR(rgba[3], 0.25f, kEps);
}

TEST(TransferFunctionTest, QuadraticIsTheDocumentedEase) {
  TransferFunction tf = twoPoint(TfInterpolation::kQuadratic);
  // t' = 2t^2 below 1/2, 1 - 2(1-t)^2 above.
  for (double t : {0.0, 0.1, 0.25, 0.5, 0.7, 0.9, 1.0}) {
    const double eased = t < 0.5 ? 2 * t * t : 1 - 2 * (1 - t) * (1 - t);
    EXPECT_NEAR(tf.at(10.0 + 10.0 * t)[3], eased, kEps) << "t " << t;
    EXPECT_NEAR(tf.at(10.0 + 10.0 * t)[2], 1.0 - eased, kEps) << "t " << t;
  }
}

TEST(TransferFunctionTest, QuadraticIsC1WithFlatControlPointsAndNoOvershoot) {
  TransferFunction tf(
      {{0, 0, 0, 0, 0.0f}, {1, 0, 0, 0, 1.0f}, {2, 0, 0, 0, 0.2f}, {4, 0, 0, 0, 0.6f}},
      TfInterpolation::kQuadratic);
  const double h = 1e-4;
  auto alpha = [&](double v) { return static_cast<double>(tf.at(v)[3]); };
  // Slope zero on both sides of each interior point.
  for (double v : {1.0, 2.0}) {
    EXPECT_NEAR((alpha(v) - alpha(v - h)) / h, 0.0, 1e-2) << "left of " << v;
    EXPECT_NEAR((alpha(v + h) - alpha(v)) / h, 0.0, 1e-2) << "right of " << v;
  }
  // Continuous slope at a segment's midpoint (where the two quadratics meet).
  EXPECT_NEAR((alpha(0.5) - alpha(0.5 - h)) / h, (alpha(0.5 + h) - alpha(0.5)) / h, 1e-2);
  // Each segment stays between its end values.
  for (size_t i = 0; i + 1 < tf.points().size(); ++i) {
    const TfPoint& p0 = tf.points()[i];
    const TfPoint& p1 = tf.points()[i + 1];
    for (int s = 0; s <= 100; ++s) {
      const double a = alpha(p0.value + (p1.value - p0.value) * s / 100.0);
      EXPECT_GE(a, std::min(p0.a, p1.a) - kEps);
      EXPECT_LE(a, std::max(p0.a, p1.a) + kEps);
    }
  }
}

// --- Support -------------------------------------------------------------------

TEST(TransferFunctionTest, SupportIsSpanOfSegmentsWithAlpha) {
  auto support = [](std::vector<float> alphas) {
    std::vector<TfPoint> points;
    for (size_t i = 0; i < alphas.size(); ++i)
      points.push_back({double(i) * 10, 0, 0, 0, alphas[i]});
    TransferFunction tf(points, TfInterpolation::kLinear);
    return std::pair(tf.supportLo(), tf.supportHi());
  };
  EXPECT_EQ(support({0, 0, 1, 1, 0, 0}), std::pair(10.0, 40.0));
  EXPECT_EQ(support({1, 0, 0}), std::pair(0.0, 10.0));
  EXPECT_EQ(support({0, 0, 1}), std::pair(10.0, 20.0));
  EXPECT_EQ(support({0, 1, 0, 0, 1, 0}), std::pair(0.0, 50.0));  // gap inside is kept
  EXPECT_EQ(support({0.5f, 0.5f}), std::pair(0.0, 10.0));
  auto [lo, hi] = support({0, 0, 0});
  EXPECT_GT(lo, hi);  // empty
}

TEST(TransferFunctionTest, AlphaIsZeroOutsideSupportAndPositiveInside) {
  for (TfInterpolation interp : {TfInterpolation::kLinear, TfInterpolation::kQuadratic}) {
    TransferFunction tf({{0, 1, 1, 1, 0},
                         {10, 1, 1, 1, 0},
                         {20, 1, 1, 1, 0.5f},
                         {30, 1, 1, 1, 0},
                         {40, 1, 1, 1, 0}},
                        interp);
    ASSERT_DOUBLE_EQ(tf.supportLo(), 10.0);
    ASSERT_DOUBLE_EQ(tf.supportHi(), 30.0);
    for (double v = -5; v <= 45; v += 0.25) {
      const bool inside = v > tf.supportLo() && v < tf.supportHi();
      if (inside) {
        EXPECT_GT(tf.at(v)[3], 0.0f) << v;
      } else {
        EXPECT_EQ(tf.at(v)[3], 0.0f) << v;
      }
    }
  }
}

// --- Presets -------------------------------------------------------------------

TEST(TransferFunctionTest, PresetsScaleToTheRange) {
  for (const std::string& name : TransferFunction::presetNames()) {
    TransferFunction tf = TransferFunction::preset(name, 100.0, 300.0);
    EXPECT_GE(tf.points().front().value, 100.0) << name;
    EXPECT_LE(tf.points().back().value, 300.0) << name;
    EXPECT_LE(tf.supportLo(), tf.supportHi()) << name;
  }
  TransferFunction surface = TransferFunction::preset("surface", 100.0, 300.0);
  EXPECT_DOUBLE_EQ(surface.supportLo(), 160.0);
  EXPECT_DOUBLE_EQ(surface.supportHi(), 300.0);
  EXPECT_FLOAT_EQ(surface.at(180.0)[3], 1.0f);
  EXPECT_FLOAT_EQ(surface.at(300.0)[3], 1.0f);
  EXPECT_EQ(surface.at(150.0)[3], 0.0f);

  TransferFunction bone = TransferFunction::preset("bone", 0.0, 1.0);
  EXPECT_DOUBLE_EQ(bone.supportLo(), 0.55);
  EXPECT_EQ(bone.at(0.5)[3], 0.0f);
  EXPECT_FLOAT_EQ(bone.at(0.7)[3], 0.9f);
  EXPECT_FLOAT_EQ(bone.at(1.0)[3], 0.9f);

  TransferFunction translucent = TransferFunction::preset("translucent", 0.0, 1.0);
  EXPECT_DOUBLE_EQ(translucent.supportLo(), 0.15);
  EXPECT_FLOAT_EQ(translucent.at(0.5)[3], 0.08f);
  EXPECT_FLOAT_EQ(translucent.at(1.0)[3], 0.3f);
}

TEST(TransferFunctionTest, RampPresetMatchesVolPack) {
  TransferFunction ramp = TransferFunction::preset("ramp", -10.0, 10.0);
  EXPECT_EQ(ramp.interpolation(), TfInterpolation::kLinear);
  EXPECT_DOUBLE_EQ(ramp.supportLo(), -10.0);
  EXPECT_DOUBLE_EQ(ramp.supportHi(), 10.0);
  for (double v = -10; v <= 10; v += 0.5) {
    std::array<float, 4> rgba = ramp.at(v);
    const float expected = static_cast<float>((v + 10.0) / 20.0);
    EXPECT_NEAR(rgba[3], expected, kEps) << v;
    EXPECT_EQ(rgba[0], rgba[3]);
    EXPECT_EQ(rgba[1], rgba[3]);
    EXPECT_EQ(rgba[2], rgba[3]);
  }
}

TEST(TransferFunctionTest, UnknownPresetListsTheNames) {
  try {
    TransferFunction::preset("skin", 0.0, 1.0);
    FAIL() << "expected UsageError";
  } catch (const UsageError& e) {
    const std::string message = e.what();
    EXPECT_NE(message.find("'skin'"), std::string::npos) << message;
    for (const std::string& name : TransferFunction::presetNames()) {
      EXPECT_NE(message.find(name), std::string::npos) << message;
    }
  }
  EXPECT_THROW(TransferFunction::preset("ramp", 1.0, 1.0), UsageError);
  EXPECT_THROW(TransferFunction::preset("ramp", 2.0, 1.0), UsageError);
}

// --- Table ---------------------------------------------------------------------

TEST(TransferFunctionTest, TableSamplesAtEvenlySpacedValues) {
  TransferFunction tf = TransferFunction::preset("translucent", 0.0, 255.0);
  const int n = 256;
  auto table = tf.table(-10.0, 265.0, n);
  ASSERT_EQ(table.size(), size_t(n));
  for (int i = 0; i < n; ++i) {
    EXPECT_EQ(table[i], tf.at(-10.0 + i * 275.0 / (n - 1))) << i;
  }
  EXPECT_EQ(table.back(), tf.at(265.0));

  auto single = tf.table(200.0, 200.0, 1);
  ASSERT_EQ(single.size(), 1u);
  EXPECT_EQ(single[0], tf.at(200.0));
  EXPECT_THROW(tf.table(0.0, 1.0, 0), UsageError);
  EXPECT_THROW(tf.table(1.0, 0.0, 4), UsageError);
}

}  // namespace
}  // namespace octvol
