// Names of the voxel types and content kinds, for flags, messages and `info`.
#pragma once

#include <cstdint>
#include <optional>
#include <string_view>

#include "format/layout.h"

namespace octvol::format {

const char* voxelTypeName(VoxelType t);
// "intensity" or "labels".
const char* contentKindName(ContentKind k);
// Accepts uint8, uint16, int16, float32 (and u8, u16, i16, f32); nullopt otherwise.
std::optional<VoxelType> parseVoxelType(std::string_view name);
// A stored voxelType byte that is one of ours.
bool isKnownVoxelType(uint8_t v);
// Whether v is exactly a value of type t: an integer in range for the integer types,
// a finite float for float32 (so never NaN). The background must be one.
bool representableAs(VoxelType t, double v);

// Calls f with a value of t's C++ type (uint8_t, uint16_t, int16_t, float), so that
// code over voxels is instantiated once per type and dispatched once.
template <class F>
void withVoxelType(VoxelType t, F&& f) {
  switch (t) {
    case VoxelType::kUInt8:
      f(uint8_t{});
      return;
    case VoxelType::kUInt16:
      f(uint16_t{});
      return;
    case VoxelType::kInt16:
      f(int16_t{});
      return;
    case VoxelType::kFloat32:
      f(float{});
      return;
  }
}

}  // namespace octvol::format
