#include "lib/render/render_options.h"

#include <algorithm>
#include <cctype>

#include "format/error.h"
#include "lib/util/number_list.h"

namespace octvol {

namespace {

constexpr RenderMethod kMethods[] = {RenderMethod::kRc, RenderMethod::kRcBrute,
                                     RenderMethod::kReference, RenderMethod::kTm,
                                     RenderMethod::kTmBrute};

constexpr const char* kBackgroundForms =
    "black, white, grey, transparent, #rrggbb, or r,g,b with each component in 0..1";

std::string lowerCase(std::string text) {
  std::transform(text.begin(), text.end(), text.begin(),
                 [](unsigned char c) { return char(std::tolower(c)); });
  return text;
}

int hexDigit(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  return -1;
}

}  // namespace

const char* renderMethodName(RenderMethod method) {
  switch (method) {
    case RenderMethod::kRc:
      return "rc";
    case RenderMethod::kRcBrute:
      return "rc-brute";
    case RenderMethod::kReference:
      return "reference";
    case RenderMethod::kTm:
      return "tm";
    case RenderMethod::kTmBrute:
      return "tm-brute";
  }
  return "?";
}

std::optional<RenderMethod> renderMethodNamed(std::string_view name) {
  for (RenderMethod m : kMethods)
    if (name == renderMethodName(m)) return m;
  return std::nullopt;
}

bool isTextureMapping(RenderMethod method) {
  return method == RenderMethod::kTm || method == RenderMethod::kTmBrute;
}

const char* defaultPreset(bool mip) { return mip ? "mip" : "surface"; }

Background parseBackground(const std::string& text) {
  const std::string name = lowerCase(text);
  const std::string flag = "--background '" + text + "'";
  if (name == "transparent") return Background::none();
  if (name == "black") return Background::opaque(0, 0, 0);
  if (name == "white") return Background::opaque(1, 1, 1);
  if (name == "grey" || name == "gray") return Background::opaque(0.5f, 0.5f, 0.5f);
  if (!name.empty() && name[0] == '#') {
    Background b;
    bool ok = name.size() == 7;
    for (int c = 0; c < 3 && ok; ++c) {
      const int hi = hexDigit(name[size_t(1 + 2 * c)]), lo = hexDigit(name[size_t(2 + 2 * c)]);
      ok = hi >= 0 && lo >= 0;
      b.rgb[c] = float(hi * 16 + lo) / 255.0f;
    }
    if (!ok) throw UsageError(flag + ": expected #rrggbb, six hex digits (e.g. #1a2b3c)");
    return b;
  }
  const std::optional<std::vector<double>> v = readRealList(text);
  if (!v || v->size() != 3) throw UsageError(flag + ": expected " + kBackgroundForms);
  Background b;
  for (int c = 0; c < 3; ++c) {
    const double x = (*v)[size_t(c)];
    if (!(x >= 0 && x <= 1))
      throw UsageError(flag + ": each of r,g,b must lie in 0..1 (for 8-bit values write #rrggbb)");
    b.rgb[c] = float(x);
  }
  return b;
}

}  // namespace octvol
