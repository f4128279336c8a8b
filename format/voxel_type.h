// Names of the voxel types, for flags, messages and `info`.
#pragma once

#include <optional>
#include <string_view>

#include "format/layout.h"

namespace octvol::format {

const char* voxelTypeName(VoxelType t);
// Accepts uint8, uint16, int16, float32 (and u8, u16, i16, f32); nullopt otherwise.
std::optional<VoxelType> parseVoxelType(std::string_view name);
// A stored voxelType byte that is one of ours.
bool isKnownVoxelType(uint8_t v);
// Whether v is exactly a value of type t: an integer in range for the integer types,
// a finite float for float32 (so never NaN). The background must be one.
bool representableAs(VoxelType t, double v);

}  // namespace octvol::format
