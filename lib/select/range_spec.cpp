#include "lib/select/range_spec.h"

#include <cmath>
#include <cstdlib>
#include <sstream>
#include <tuple>

#include "format/error.h"

namespace octvol {

namespace {

bool parseNumber(const std::string& s, double& out) {
  if (s.empty()) return false;
  char* end = nullptr;
  out = std::strtod(s.c_str(), &end);
  return *end == '\0' && !std::isnan(out);
}

std::string formatNumber(double v) {
  std::ostringstream os;
  os << v;
  return os.str();
}

}  // namespace

RangeSpec parseRangeSpec(std::string_view text) {
  const std::string bad = "--range '" + std::string(text) + "': ";
  RangeSpec r;
  std::string body(text);
  size_t eq = body.find('=');
  if (eq != std::string::npos) {
    r.name = body.substr(0, eq);
    body = body.substr(eq + 1);
    if (r.name.empty()) throw UsageError(bad + "the name before '=' is empty");
  }
  size_t colon = body.find(':');
  if (colon == std::string::npos)
    throw UsageError(bad + "expected LO:HI or NAME=LO:HI, e.g. bone=300:3000");
  if (!parseNumber(body.substr(0, colon), r.lo) || !parseNumber(body.substr(colon + 1), r.hi))
    throw UsageError(bad + "LO and HI must be numbers");
  if (r.lo > r.hi) throw UsageError(bad + "LO is greater than HI");
  if (r.name.empty()) r.name = formatNumber(r.lo) + "-" + formatNumber(r.hi);
  if (r.name.size() > 31) throw UsageError(bad + "the name is longer than 31 bytes");
  for (char c : r.name)
    if (!(std::isalnum(static_cast<unsigned char>(c)) || c == '_' || c == '.' || c == '-' ||
          c == '+'))
      throw UsageError(bad + "the name may hold only letters, digits and _ . + -");
  return r;
}

RangeSpec storedRange(const RangeSpec& real, const format::ValueScaling& scaling) {
  RangeSpec r = real;
  std::tie(r.lo, r.hi) = scaling.storedRange(real.lo, real.hi);
  return r;
}

}  // namespace octvol
