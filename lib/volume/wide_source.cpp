// Voxel types the format does not store (int32, uint32, float64): their names and
// sizes, and the source that stores them in one of the format's types.
//
// A reader delivers such values as they are. openVolume() reads the whole input once
// first (a scan: every value, in slabs) and then picks the narrowest of uint8,
// uint16, int16 and float32 that holds every value exactly; integers above 2^24 in
// magnitude or float64 values that float32 cannot hold refuse the input, naming
// --convert, which stores them in the type it names (rounded to float32, or refused
// where an integer type cannot hold a value). The build then reads the input again
// through a fresh source, so the scan costs one extra read of the input.
#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <functional>
#include <limits>
#include <stdexcept>
#include <type_traits>
#include <vector>

#include "format/error.h"
#include "format/voxel_type.h"
#include "lib/volume/volume_source.h"

namespace octvol {

size_t wideBytes(WideType t) {
  switch (t) {
    case WideType::kInt32:
    case WideType::kUInt32:
      return 4;
    case WideType::kFloat64:
      return 8;
    case WideType::kNone:
      break;
  }
  return 0;
}

const char* wideTypeName(WideType t) {
  switch (t) {
    case WideType::kInt32:
      return "int32";
    case WideType::kUInt32:
      return "uint32";
    case WideType::kFloat64:
      return "float64";
    case WideType::kNone:
      break;
  }
  return "none";
}

std::optional<WideType> parseWideType(std::string_view name) {
  if (name == "int32" || name == "i32") return WideType::kInt32;
  if (name == "uint32" || name == "u32") return WideType::kUInt32;
  if (name == "float64" || name == "f64" || name == "double") return WideType::kFloat64;
  return std::nullopt;
}

namespace {

// 2^24: the integers float32 holds exactly (every one up to it in magnitude).
constexpr double kFloatExactIntegers = 16777216.0;
constexpr uint64_t kScanSlabBytes = uint64_t(64) << 20;

std::string valueText(double v) {
  char text[40];
  std::snprintf(text, sizeof text, "%.17g", v);
  return text;
}

// What a scan found: the range of the non-NaN values, and whether float32 holds every
// value exactly (integers only up to 2^24; float64 values only when they round-trip).
struct WideRange {
  double min = std::numeric_limits<double>::infinity();
  double max = -std::numeric_limits<double>::infinity();
  bool floatExact = true;
  bool integers = true;  // every non-NaN value whole (always so for int32, uint32)
  uint64_t nan = 0;
};

template <class W>
void scanValues(const W* v, uint64_t n, WideRange& r) {
  for (uint64_t i = 0; i < n; ++i) {
    const double d = double(v[i]);
    if (std::isnan(d)) {
      ++r.nan;
      continue;
    }
    r.min = std::min(r.min, d);
    r.max = std::max(r.max, d);
    if constexpr (std::is_floating_point_v<W>) {
      if (double(float(d)) != d) r.floatExact = false;
      if (d != std::floor(d)) r.integers = false;
    } else {
      if (std::abs(d) > kFloatExactIntegers) r.floatExact = false;
    }
  }
}

template <class F>
void withWideType(WideType t, F&& f) {
  switch (t) {
    case WideType::kInt32:
      f(int32_t{});
      return;
    case WideType::kUInt32:
      f(uint32_t{});
      return;
    case WideType::kFloat64:
      f(double{});
      return;
    case WideType::kNone:
      break;
  }
  throw std::logic_error("withWideType: no wide type");
}

uint32_t slabSlices(const VolumeInfo& info) {
  return uint32_t(std::clamp<uint64_t>(kScanSlabBytes / std::max<uint64_t>(info.sliceBytes(), 1), 1,
                                       info.dims.z));
}

WideRange scan(VolumeSource& source) {
  const VolumeInfo& info = source.info();
  const uint32_t slab = slabSlices(info);
  // In doubles: aligned for every wide type, read in place.
  std::vector<double> buffer((size_t(slab) * info.sliceBytes() + 7) / 8);
  WideRange range;
  for (uint32_t z = 0; z < info.dims.z; z += slab) {
    const uint32_t nz = std::min(slab, info.dims.z - z);
    source.readSlab(z, nz, buffer.data());
    const uint64_t n = uint64_t(nz) * info.dims.x * info.dims.y;
    withWideType(info.wide, [&](auto w) {
      using W = decltype(w);
      scanValues(reinterpret_cast<const W*>(buffer.data()), n, range);
    });
    source.release(z, nz);
  }
  return range;
}

bool fits(VoxelType t, const WideRange& r) {
  if (r.min > r.max) return true;  // no value but NaN
  switch (t) {
    case VoxelType::kUInt8:
      return r.floatExact && r.min >= 0 && r.max <= 255 && r.nan == 0;
    case VoxelType::kUInt16:
      return r.floatExact && r.min >= 0 && r.max <= 65535 && r.nan == 0;
    case VoxelType::kInt16:
      return r.floatExact && r.min >= -32768 && r.max <= 32767 && r.nan == 0;
    case VoxelType::kFloat32:
      return r.floatExact;
  }
  return false;
}

// Converts n values; an integer target refuses a value it cannot hold exactly.
template <class T, class W>
void narrow(const W* in, T* out, uint64_t n, const char* typeName, const std::string& what) {
  const double lo = double(std::numeric_limits<T>::lowest());
  const double hi = double(std::numeric_limits<T>::max());
  for (uint64_t i = 0; i < n; ++i) {
    const double d = double(in[i]);
    if constexpr (std::is_integral_v<T>) {
      if (!(d >= lo && d <= hi) || d != std::floor(d))
        throw InputError(what + " hold the value " + valueText(d) + ", which " + typeName +
                         " cannot hold; choose another --convert type (float32 holds any)");
    }
    out[i] = T(d);
  }
}

class WideSource final : public VolumeSource {
 public:
  WideSource(std::function<std::unique_ptr<VolumeSource>()> reopen, VoxelType target,
             std::string note)
      : reopen_(std::move(reopen)) {
    source_ = reopen_();
    info_ = source_->info();
    wide_ = info_.wide;
    info_.wide = WideType::kNone;
    info_.type = target;
    info_.description += " (" + note + ")";
  }

  const VolumeInfo& info() const override { return info_; }

  void readSlab(uint32_t z0, uint32_t nz, void* dst) override {
    const uint64_t n = uint64_t(nz) * info_.dims.x * info_.dims.y;
    scratch_.resize(size_t(n * wideBytes(wide_)));
    source_->readSlab(z0, nz, scratch_.data());
    const std::string what =
        info_.description + " slices " + std::to_string(z0) + ".." + std::to_string(z0 + nz - 1);
    withWideType(wide_, [&](auto w) {
      using W = decltype(w);
      const W* in = reinterpret_cast<const W*>(scratch_.data());
      format::withVoxelType(info_.type, [&](auto t) {
        using T = decltype(t);
        narrow(in, static_cast<T*>(dst), n, format::voxelTypeName(info_.type), what);
      });
    });
  }

  void release(uint32_t z0, uint32_t nz) override { source_->release(z0, nz); }

 private:
  std::function<std::unique_ptr<VolumeSource>()> reopen_;
  std::unique_ptr<VolumeSource> source_;
  VolumeInfo info_;
  WideType wide_ = WideType::kNone;
  std::vector<double> scratch_;  // 8-byte aligned for every wide type
};

}  // namespace

std::unique_ptr<VolumeSource> storeWide(std::function<std::unique_ptr<VolumeSource>()> open,
                                        std::optional<VoxelType> convert) {
  std::unique_ptr<VolumeSource> first = open();
  const VolumeInfo info = first->info();
  if (info.wide == WideType::kNone) {
    if (convert)
      throw UsageError("--convert applies to int32, uint32 and float64 input only: " +
                       info.description + " holds " + format::voxelTypeName(info.type) +
                       ", which is stored as it is; drop --convert");
    return first;
  }
  const std::string from = wideTypeName(info.wide);
  if (convert) {
    first.reset();
    return std::make_unique<WideSource>(
        std::move(open), *convert,
        from + " converted to " + format::voxelTypeName(*convert) + " by --convert");
  }
  const WideRange range = scan(*first);
  const bool integers = range.integers && range.nan == 0;
  first.reset();
  const VoxelType order[] = {VoxelType::kUInt8, VoxelType::kUInt16, VoxelType::kInt16,
                             VoxelType::kFloat32};
  for (VoxelType t : order) {
    if (t != VoxelType::kFloat32 && !integers) continue;
    if (!fits(t, range)) continue;
    const std::string values = range.min <= range.max
                                   ? "values " + valueText(range.min) + ".." + valueText(range.max)
                                   : "only NaN";
    return std::make_unique<WideSource>(
        std::move(open), t,
        from + " stored as " + format::voxelTypeName(t) + " without loss: " + values);
  }
  throw InputError(
      info.description + " holds " + from + " values from " + valueText(range.min) + " to " +
      valueText(range.max) +
      " that none of the stored types (uint8, uint16, int16, float32) holds exactly" +
      (integers ? std::string(" (float32 is exact for integers up to 2^24 = 16777216)")
                : std::string(" (some need float64 precision)")) +
      "; build with --convert float32 to store them rounded to float32 (relative error at most "
      "6e-8), or rescale the input");
}

}  // namespace octvol
