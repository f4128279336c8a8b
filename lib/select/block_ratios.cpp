#include "lib/select/block_ratios.h"

#include <charconv>
#include <cmath>
#include <sstream>

#include "format/error.h"

namespace octvol {

int BlockRatios::minLog2() const {
  for (int k = 0; k < format::kRatioSlots; ++k)
    if (r[size_t(k)] > 0) return k;
  return -1;
}

int BlockRatios::maxLog2() const {
  for (int k = format::kRatioSlots - 1; k >= 0; --k)
    if (r[size_t(k)] > 0) return k;
  return -1;
}

BlockRatios BlockRatios::paperDefault() {
  BlockRatios b;
  b.r[5] = 0.4f;
  b.r[4] = 0.5f;
  b.r[3] = 0.6f;
  b.r[2] = 1.0f;
  return b;
}

BlockRatios BlockRatios::parse(std::string_view text) {
  BlockRatios b;
  const std::string bad = "--ratios '" + std::string(text) + "': ";
  size_t pos = 0;
  while (pos <= text.size()) {
    size_t end = text.find(',', pos);
    if (end == std::string_view::npos) end = text.size();
    std::string item(text.substr(pos, end - pos));
    size_t colon = item.find(':');
    if (colon == std::string::npos)
      throw UsageError(bad + "each entry is SIZE:RATIO, e.g. 32:0.4 (got '" + item + "')");
    unsigned size = 0;
    auto [p1, e1] = std::from_chars(item.data(), item.data() + colon, size);
    double ratio = 0;
    std::string rtext = item.substr(colon + 1);
    char* rend = nullptr;
    ratio = std::strtod(rtext.c_str(), &rend);
    if (e1 != std::errc() || p1 != item.data() + colon || rtext.empty() || *rend != '\0')
      throw UsageError(bad + "cannot read '" + item + "' as SIZE:RATIO");
    int k = 0;
    while ((1u << k) < size && k < 31) ++k;
    if ((1u << k) != size || k < format::kMinBlockLog2 || k > format::kMaxBlockLog2)
      throw UsageError(bad + "block size " + std::to_string(size) +
                       " is not a power of two from 2 to 64");
    if (!(ratio >= 0.0 && ratio <= 1.0))
      throw UsageError(bad + "ratio for size " + std::to_string(size) + " must lie in [0, 1]");
    if (b.r[size_t(k)] != 0)
      throw UsageError(bad + "size " + std::to_string(size) + " is given twice");
    b.r[size_t(k)] = float(ratio);
    pos = end + 1;
  }
  b.validate();
  return b;
}

void BlockRatios::validate() const {
  int lo = minLog2(), hi = maxLog2();
  if (lo < 0) throw UsageError("--ratios: no block size has a ratio above 0");
  if (r[size_t(lo)] != 1.0f)
    throw UsageError("--ratios: the smallest block size (" + std::to_string(1 << lo) +
                     ") must have ratio 1, so that every non-empty voxel lands in a block");
  for (int k = lo; k < hi; ++k) {
    if (r[size_t(k + 1)] == 0)
      throw UsageError("--ratios: sizes must be consecutive powers of two; " +
                       std::to_string(1 << (k + 1)) + " is missing");
    if (r[size_t(k + 1)] > r[size_t(k)])
      throw UsageError("--ratios: size " + std::to_string(1 << (k + 1)) +
                       " may not be more lenient than size " + std::to_string(1 << k) +
                       " (r must not decrease toward smaller blocks)");
  }
}

std::string BlockRatios::toString() const {
  std::ostringstream os;
  bool first = true;
  for (int k = format::kRatioSlots - 1; k >= 0; --k) {
    if (r[size_t(k)] <= 0) continue;
    os << (first ? "" : ",") << (1 << k) << ":" << r[size_t(k)];
    first = false;
  }
  return os.str();
}

}  // namespace octvol
