#include "lib/render/render_options.h"

namespace octvol {

namespace {

constexpr RenderMethod kMethods[] = {RenderMethod::kRc, RenderMethod::kRcBrute,
                                     RenderMethod::kReference, RenderMethod::kTm,
                                     RenderMethod::kTmBrute};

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

}  // namespace octvol
