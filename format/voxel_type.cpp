#include "format/voxel_type.h"

namespace octvol::format {

const char* voxelTypeName(VoxelType t) {
  switch (t) {
    case VoxelType::kUInt8: return "uint8";
    case VoxelType::kUInt16: return "uint16";
    case VoxelType::kInt16: return "int16";
    case VoxelType::kFloat32: return "float32";
  }
  return "unknown";
}

std::optional<VoxelType> parseVoxelType(std::string_view name) {
  if (name == "uint8" || name == "u8") return VoxelType::kUInt8;
  if (name == "uint16" || name == "u16") return VoxelType::kUInt16;
  if (name == "int16" || name == "i16") return VoxelType::kInt16;
  if (name == "float32" || name == "f32" || name == "float") return VoxelType::kFloat32;
  return std::nullopt;
}

bool isKnownVoxelType(uint8_t v) { return v >= 1 && v <= 4; }

}  // namespace octvol::format
