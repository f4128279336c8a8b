#include "format/voxel_type.h"

#include <cmath>
#include <cstdint>
#include <limits>
#include <type_traits>

namespace octvol::format {

const char* voxelTypeName(VoxelType t) {
  switch (t) {
    case VoxelType::kUInt8:
      return "uint8";
    case VoxelType::kUInt16:
      return "uint16";
    case VoxelType::kInt16:
      return "int16";
    case VoxelType::kFloat32:
      return "float32";
  }
  return "unknown";
}

const char* contentKindName(ContentKind k) {
  return k == ContentKind::kLabels ? "labels" : "intensity";
}

std::optional<VoxelType> parseVoxelType(std::string_view name) {
  if (name == "uint8" || name == "u8") return VoxelType::kUInt8;
  if (name == "uint16" || name == "u16") return VoxelType::kUInt16;
  if (name == "int16" || name == "i16") return VoxelType::kInt16;
  if (name == "float32" || name == "f32" || name == "float") return VoxelType::kFloat32;
  return std::nullopt;
}

bool isKnownVoxelType(uint8_t v) { return v >= 1 && v <= 4; }

namespace {
template <class T>
bool representable(double v) {
  if constexpr (std::is_integral_v<T>)
    return v >= double(std::numeric_limits<T>::min()) &&
           v <= double(std::numeric_limits<T>::max()) && std::floor(v) == v;
  else
    return std::isfinite(v) && double(float(v)) == v;
}
}  // namespace

bool representableAs(VoxelType t, double v) {
  switch (t) {
    case VoxelType::kUInt8:
      return representable<uint8_t>(v);
    case VoxelType::kUInt16:
      return representable<uint16_t>(v);
    case VoxelType::kInt16:
      return representable<int16_t>(v);
    case VoxelType::kFloat32:
      return representable<float>(v);
  }
  return false;
}

}  // namespace octvol::format
