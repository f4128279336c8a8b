// Lists of numbers as the tools' flags (and the Python module's arguments) spell them
// (--size 512x512, --dims 128,128,84, --spacing 0.7,0.7,1.25, --subvolume
// 0,0,0:64,64,32, --pan 1.5,-2), in one grammar: numbers separated by any mix of ',',
// 'x', 'X', ':' and white space. A real number is what std::from_chars reads in
// general format, finite; a whole number is decimal digits; either may carry a sign
// ('+' or '-'). The callers check the count and the ranges, and their messages name
// the flag.
#pragma once

#include <cstdint>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace octvol {

// The numbers of `text`; nullopt if some item is not a number of that kind.
std::optional<std::vector<double>> readRealList(std::string_view text);
std::optional<std::vector<int64_t>> readWholeList(std::string_view text);

// Exactly `n` real numbers; UsageError "FLAG 'TEXT': expected N numbers" otherwise.
std::vector<double> parseNumbers(const std::string& text, size_t n, const std::string& flag);

// --dims X,Y,Z (or XxYxZ): three whole numbers, each in 1..2^31. Throws UsageError.
glm::u32vec3 parseDims(const std::string& text);

// --size WxH: two whole numbers, each in 1..16384. Throws UsageError.
glm::u32vec2 parseImageSize(const std::string& text);

}  // namespace octvol
