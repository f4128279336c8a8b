#include "lib/util/number_list.h"

#include <charconv>
#include <cmath>
#include <type_traits>

#include "format/error.h"

namespace octvol {

namespace {

bool isSeparator(char c) {
  return c == ',' || c == 'x' || c == 'X' || c == ':' || c == ' ' || c == '\t' || c == '\n' ||
         c == '\r' || c == '\f' || c == '\v';
}

// One item, all of it: from_chars takes a '-' but no '+'.
template <typename T>
std::optional<T> readItem(std::string_view item) {
  if (item.size() > 1 && item[0] == '+' && item[1] != '-' && item[1] != '+') item.remove_prefix(1);
  T value{};
  const auto [end, ec] = std::from_chars(item.data(), item.data() + item.size(), value);
  if (ec != std::errc() || end != item.data() + item.size()) return std::nullopt;
  if constexpr (std::is_floating_point_v<T>)
    if (!std::isfinite(value)) return std::nullopt;
  return value;
}

template <typename T>
std::optional<std::vector<T>> readList(std::string_view text) {
  std::vector<T> values;
  size_t at = 0;
  while (true) {
    while (at < text.size() && isSeparator(text[at])) ++at;
    if (at == text.size()) return values;
    size_t end = at;
    while (end < text.size() && !isSeparator(text[end])) ++end;
    const std::optional<T> v = readItem<T>(text.substr(at, end - at));
    if (!v) return std::nullopt;
    values.push_back(*v);
    at = end;
  }
}

}  // namespace

std::optional<std::vector<double>> readRealList(std::string_view text) {
  return readList<double>(text);
}

std::optional<std::vector<int64_t>> readWholeList(std::string_view text) {
  return readList<int64_t>(text);
}

std::vector<double> parseNumbers(const std::string& text, size_t n, const std::string& flag) {
  const auto v = readRealList(text);
  if (!v || v->size() != n)
    throw UsageError(flag + " '" + text + "': expected " +
                     (n == 1 ? std::string("one finite number")
                             : std::to_string(n) + " finite numbers separated by commas") +
                     (v ? "" : " (a number past +-1.8e308 is not finite)"));
  return *v;
}

glm::u32vec3 parseDims(const std::string& text) {
  const auto v = readWholeList(text);
  if (!v || v->size() != 3)
    throw UsageError("--dims '" + text + "': expected X,Y,Z (e.g. 128,128,84 or 128x128x84)");
  for (int64_t d : *v)
    if (d <= 0 || d > (int64_t(1) << 31))
      throw UsageError("--dims '" + text + "': each dimension must lie in 1..2^31");
  return {uint32_t((*v)[0]), uint32_t((*v)[1]), uint32_t((*v)[2])};
}

glm::u32vec2 parseImageSize(const std::string& text) {
  const auto size = parseNumbers(text, 2, "--size");
  if (size[0] != std::floor(size[0]) || size[1] != std::floor(size[1]))
    throw UsageError("--size '" + text + "': width and height must be whole numbers");
  if (size[0] < 1 || size[1] < 1 || size[0] > 16384 || size[1] > 16384)
    throw UsageError("--size '" + text + "': each side must lie in 1..16384");
  return {uint32_t(size[0]), uint32_t(size[1])};
}

}  // namespace octvol
