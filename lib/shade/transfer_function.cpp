// Transfer functions: parsing the text format, presets, evaluation and support.
//
// The text format (full description with an example in TRANSFER_FUNCTIONS.md):
//
//   # comment                  '#' starts a comment that runs to the end of the line
//   octvol-tf 1                first non-comment line: magic and format version
//   interpolation quadratic    second: "linear" or "quadratic"
//   VALUE R G B A              then one control point per line, at least two,
//   ...                        values strictly ascending, R G B A in [0, 1]
//
// Every violation is a UsageError "FILE:LINE: what is wrong (expected ...)".
#include "lib/shade/transfer_function.h"

#include <algorithm>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <glm/common.hpp>
#include <glm/vec4.hpp>
#include <sstream>
#include <string_view>

#include "format/error.h"

namespace octvol {

namespace {

constexpr std::string_view kMagic = "octvol-tf";
constexpr int kFormatVersion = 1;
constexpr const char* kChannelNames[4] = {"red", "green", "blue", "alpha"};
// Renderers classify in float: values beyond this, or a span of two of them, would
// overflow it (and every sample would classify to transparent: a blank image).
constexpr double kMaxValue = 1e38;

// --- Text helpers -----------------------------------------------------------

// The line without its comment, split on blanks (spaces, tabs, a CR from DOS files).
std::vector<std::string_view> tokensOf(std::string_view line) {
  if (size_t hash = line.find('#'); hash != std::string_view::npos) line = line.substr(0, hash);
  std::vector<std::string_view> tokens;
  size_t pos = 0;
  constexpr std::string_view kBlanks = " \t\r\f\v";
  while (true) {
    pos = line.find_first_not_of(kBlanks, pos);
    if (pos == std::string_view::npos) break;
    size_t end = line.find_first_of(kBlanks, pos);
    if (end == std::string_view::npos) end = line.size();
    tokens.push_back(line.substr(pos, end - pos));
    pos = end;
  }
  return tokens;
}

// A whole token as a finite double; false for anything else ("1x", "nan", "inf").
bool parseNumber(std::string_view token, double& value) {
  // from_chars does not take a leading '+', which users may write.
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  const char* end = token.data() + token.size();
  auto [ptr, ec] = std::from_chars(token.data(), end, value);
  return ec == std::errc() && ptr == end && std::isfinite(value);
}

std::string where(const std::string& fileName, int line) {
  return fileName + ":" + std::to_string(line) + ": ";
}

std::string formatNumber(double v) {
  std::ostringstream os;
  os.precision(9);
  os << v;
  return os.str();
}

// --- Validation shared by the parser and the constructor ---------------------

// Why point `p` cannot follow `previous` (null for the first point); empty if it can.
std::string pointProblem(const TfPoint& p, const TfPoint* previous) {
  if (!std::isfinite(p.value)) return "control point value is not finite (expected a number)";
  if (std::abs(p.value) > kMaxValue)
    return "value " + formatNumber(p.value) + " is beyond +-1e38 (expected values within the " +
           "range of float voxels, which the renderers classify in float)";
  const float channels[4] = {p.r, p.g, p.b, p.a};
  for (int c = 0; c < 4; ++c) {
    if (!(channels[c] >= 0.0f && channels[c] <= 1.0f)) {
      return std::string(kChannelNames[c]) + " " + formatNumber(channels[c]) +
             " is outside [0, 1] (expected colours and alpha in [0, 1])";
    }
  }
  if (previous != nullptr && !(p.value > previous->value)) {
    return "value " + formatNumber(p.value) + " does not exceed the previous value " +
           formatNumber(previous->value) + " (expected strictly ascending values)";
  }
  if (previous != nullptr && !(float(p.value) > float(previous->value))) {
    return "value " + formatNumber(p.value) + " is the previous value " +
           formatNumber(previous->value) +
           " once rounded to float, as the renderers classify (expected values further apart)";
  }
  return {};
}

// C1 quadratic ease of t in [0, 1]: zero slope at both ends, slope 2 at t = 1/2.
double easeQuadratic(double t) { return t < 0.5 ? 2.0 * t * t : 1.0 - 2.0 * (1.0 - t) * (1.0 - t); }

glm::vec4 rgbaOf(const TfPoint& p) { return {p.r, p.g, p.b, p.a}; }

// "surface, bone, ..." for messages that list the choices.
std::string joinedPresetNames() {
  std::string names;
  for (const std::string& n : TransferFunction::presetNames()) {
    if (!names.empty()) names += ", ";
    names += n;
  }
  return names;
}

}  // namespace

// --- Construction -------------------------------------------------------------

TransferFunction::TransferFunction(std::vector<TfPoint> points, TfInterpolation interpolation)
    : points_(std::move(points)), interp_(interpolation) {
  if (points_.size() < 2) {
    throw UsageError("transfer function has " + std::to_string(points_.size()) +
                     " control point(s) (expected at least 2)");
  }
  for (size_t i = 0; i < points_.size(); ++i) {
    std::string problem = pointProblem(points_[i], i == 0 ? nullptr : &points_[i - 1]);
    if (!problem.empty()) {
      throw UsageError("transfer function control point " + std::to_string(i) + ": " + problem);
    }
  }

  // Alpha is 0 on a segment whose ends both have alpha 0 (both interpolations stay
  // between the end values), and > 0 inside any other; the support is the closed
  // span of the segments of the second kind.
  supportLo_ = 1;
  supportHi_ = 0;
  bool any = false;
  for (size_t i = 0; i + 1 < points_.size(); ++i) {
    if (points_[i].a > 0.0f || points_[i + 1].a > 0.0f) {
      if (!any) supportLo_ = points_[i].value;
      supportHi_ = points_[i + 1].value;
      any = true;
    }
  }
}

TransferFunction TransferFunction::overStoredValues(double slope, double inter) const {
  if (!(std::isfinite(slope) && slope != 0 && std::isfinite(inter)))
    throw UsageError("the value scaling (slope " + formatNumber(slope) + ", intercept " +
                     formatNumber(inter) + ") has no inverse");
  if (slope == 1 && inter == 0) return *this;
  std::vector<TfPoint> points = points_;
  for (TfPoint& p : points) p.value = (p.value - inter) / slope;
  if (slope < 0) std::reverse(points.begin(), points.end());
  return TransferFunction(std::move(points), interp_);
}

TransferFunction TransferFunction::parse(const std::string& text, const std::string& fileName) {
  enum class Expect { kMagic, kInterpolation, kPoint } expect = Expect::kMagic;
  TfInterpolation interpolation = TfInterpolation::kLinear;
  std::vector<TfPoint> points;

  // A UTF-8 byte-order mark, as some editors write, is no part of the first line.
  constexpr std::string_view kBom = "\xEF\xBB\xBF";
  std::istringstream in(std::string_view(text).starts_with(kBom) ? text.substr(kBom.size()) : text);
  std::string line;
  int lineNumber = 0;
  while (std::getline(in, line)) {
    ++lineNumber;
    std::vector<std::string_view> tokens = tokensOf(line);
    if (tokens.empty()) continue;
    const std::string at = where(fileName, lineNumber);

    switch (expect) {
      case Expect::kMagic: {
        if (tokens.size() != 2 || tokens[0] != kMagic) {
          throw UsageError(at + "not an octvol transfer function (expected 'octvol-tf " +
                           std::to_string(kFormatVersion) + "' as the first line)");
        }
        if (tokens[1] != std::to_string(kFormatVersion)) {
          throw UsageError(at + "unsupported transfer-function version '" + std::string(tokens[1]) +
                           "' (expected " + std::to_string(kFormatVersion) + ")");
        }
        expect = Expect::kInterpolation;
        break;
      }
      case Expect::kInterpolation: {
        if (tokens.size() == 2 && tokens[0] == "interpolation" && tokens[1] == "linear") {
          interpolation = TfInterpolation::kLinear;
        } else if (tokens.size() == 2 && tokens[0] == "interpolation" && tokens[1] == "quadratic") {
          interpolation = TfInterpolation::kQuadratic;
        } else {
          std::string found;
          for (std::string_view t : tokens) {
            if (!found.empty()) found += ' ';
            found += t;
          }
          throw UsageError(at + "'" + found +
                           "' is not an interpolation line (expected 'interpolation linear' "
                           "or 'interpolation quadratic')");
        }
        expect = Expect::kPoint;
        break;
      }
      case Expect::kPoint: {
        if (tokens.size() != 5) {
          throw UsageError(at + "control point has " + std::to_string(tokens.size()) +
                           " field(s) (expected 5: VALUE R G B A)");
        }
        double fields[5];
        for (int f = 0; f < 5; ++f) {
          if (!parseNumber(tokens[f], fields[f])) {
            throw UsageError(at + "'" + std::string(tokens[f]) +
                             "' is not a finite number (expected VALUE R G B A as numbers)");
          }
        }
        TfPoint p;
        p.value = fields[0];
        // Range-check in double, before narrowing, so 1e300 is not reported as inf.
        for (int c = 1; c < 5; ++c) {
          if (!(fields[c] >= 0.0 && fields[c] <= 1.0)) {
            throw UsageError(at + kChannelNames[c - 1] + " " + std::string(tokens[c]) +
                             " is outside [0, 1] (expected colours and alpha in [0, 1])");
          }
        }
        p.r = static_cast<float>(fields[1]);
        p.g = static_cast<float>(fields[2]);
        p.b = static_cast<float>(fields[3]);
        p.a = static_cast<float>(fields[4]);
        std::string problem = pointProblem(p, points.empty() ? nullptr : &points.back());
        if (!problem.empty()) throw UsageError(at + problem);
        points.push_back(p);
        break;
      }
    }
  }

  const std::string atEnd = where(fileName, std::max(lineNumber, 1));
  switch (expect) {
    case Expect::kMagic:
      throw UsageError(atEnd + "no content (expected 'octvol-tf " + std::to_string(kFormatVersion) +
                       "' as the first line)");
    case Expect::kInterpolation:
      throw UsageError(atEnd +
                       "file ends before the interpolation line (expected 'interpolation "
                       "linear' or 'interpolation quadratic')");
    case Expect::kPoint:
      if (points.size() < 2) {
        throw UsageError(atEnd + "file ends after " + std::to_string(points.size()) +
                         " control point(s) (expected at least 2)");
      }
      break;
  }
  return TransferFunction(std::move(points), interpolation);
}

TransferFunction TransferFunction::load(const std::string& path) {
  std::error_code ec;
  if (std::filesystem::is_directory(path, ec))
    throw IoError(path + ": is a folder, not a transfer-function file (give the file's path, or " +
                  "name a preset: " + joinedPresetNames() + ")");
  std::ifstream in(path, std::ios::binary);
  if (!in) {
    throw IoError(path + ": cannot open transfer function: " + std::strerror(errno) +
                  " (check the path, or name a preset: " + joinedPresetNames() + ")");
  }
  std::ostringstream text;
  text << in.rdbuf();
  if (in.bad()) {
    throw IoError(path + ": cannot read transfer function: " + std::strerror(errno));
  }
  return parse(text.str(), path);
}

// --- Presets --------------------------------------------------------------------

std::vector<std::string> TransferFunction::presetNames() {
  return {"surface", "bone", "translucent", "ramp", "mip"};
}

TransferFunction TransferFunction::preset(const std::string& name, double lo, double hi) {
  if (!(std::isfinite(lo) && std::isfinite(hi) && lo < hi)) {
    throw UsageError("transfer-function preset '" + name + "': value range [" + formatNumber(lo) +
                     ", " + formatNumber(hi) +
                     "] is empty (expected lo < hi, e.g. the data's min and max)");
  }
  // Control points are written as fractions of [lo, hi].
  auto point = [lo, hi](double fraction, float r, float g, float b, float a) {
    return TfPoint{lo + fraction * (hi - lo), r, g, b, a};
  };
  if (name == "surface") {
    // An opaque, light beige iso-surface from 35% of the range up.
    constexpr float kR = 0.96f, kG = 0.90f, kB = 0.80f;
    return TransferFunction({point(0.30, kR, kG, kB, 0.0f), point(0.40, kR, kG, kB, 1.0f),
                             point(1.00, kR, kG, kB, 1.0f)},
                            TfInterpolation::kQuadratic);
  }
  if (name == "bone") {
    // The densest part of a CT scan, nearly opaque, bone white.
    constexpr float kR = 0.95f, kG = 0.92f, kB = 0.84f;
    return TransferFunction({point(0.55, kR, kG, kB, 0.0f), point(0.70, kR, kG, kB, 0.9f),
                             point(1.00, kR, kG, kB, 0.9f)},
                            TfInterpolation::kQuadratic);
  }
  if (name == "translucent") {
    // Low opacity over most of the range, dark red through orange to pale yellow.
    return TransferFunction(
        {point(0.15, 0.60f, 0.20f, 0.10f, 0.00f), point(0.50, 0.95f, 0.55f, 0.20f, 0.08f),
         point(1.00, 1.00f, 0.95f, 0.80f, 0.30f)},
        TfInterpolation::kQuadratic);
  }
  if (name == "ramp") {
    // VolPack's ramp classification: opacity linear over the range, grey = opacity.
    return TransferFunction(
        {point(0.0, 0.0f, 0.0f, 0.0f, 0.0f), point(1.0, 1.0f, 1.0f, 1.0f, 1.0f)},
        TfInterpolation::kLinear);
  }
  if (name == "mip") {
    // Maximum intensity projection's grey ramp: the maximum's value as grey, black at
    // the range's minimum to white at its maximum, opaque throughout.
    return TransferFunction(
        {point(0.0, 0.0f, 0.0f, 0.0f, 1.0f), point(1.0, 1.0f, 1.0f, 1.0f, 1.0f)},
        TfInterpolation::kLinear);
  }
  throw UsageError("--preset '" + name + "': unknown transfer-function preset (expected one of: " +
                   joinedPresetNames() + ", or --tf with a transfer-function file)");
}

// --- Evaluation -------------------------------------------------------------------

std::array<float, 4> TransferFunction::at(double value) const {
  // Outside the control points (and for NaN) the function is transparent black.
  if (points_.empty() || !(value >= points_.front().value && value <= points_.back().value)) {
    return {0.0f, 0.0f, 0.0f, 0.0f};
  }
  // The segment [p0, p1] holding `value`: p1 is the first point above it.
  auto above = std::upper_bound(points_.begin(), points_.end(), value,
                                [](double v, const TfPoint& p) { return v < p.value; });
  if (above == points_.end()) {
    const TfPoint& last = points_.back();
    return {last.r, last.g, last.b, last.a};
  }
  const TfPoint& p1 = *above;
  const TfPoint& p0 = *(above - 1);
  double t = (value - p0.value) / (p1.value - p0.value);
  if (interp_ == TfInterpolation::kQuadratic) t = easeQuadratic(t);
  glm::vec4 rgba = glm::mix(rgbaOf(p0), rgbaOf(p1), static_cast<float>(t));
  return {rgba.r, rgba.g, rgba.b, rgba.a};
}

std::vector<std::array<float, 4>> TransferFunction::table(double lo, double hi, int n) const {
  if (n < 1 || !(lo <= hi)) {
    throw UsageError("transfer-function table of " + std::to_string(n) + " entries over [" +
                     formatNumber(lo) + ", " + formatNumber(hi) +
                     "] (expected at least 1 entry and lo <= hi)");
  }
  std::vector<std::array<float, 4>> entries(static_cast<size_t>(n));
  if (n == 1) {
    entries[0] = at(lo);
    return entries;
  }
  for (int i = 0; i < n; ++i) {
    // The last entry is exactly hi, whatever the rounding.
    entries[static_cast<size_t>(i)] = at(i == n - 1 ? hi : lo + i * (hi - lo) / (n - 1));
  }
  return entries;
}

}  // namespace octvol
