// Voxel types the format does not store (int32, uint32, float64): their names and
// sizes, shared by every reader that may meet them.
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

}  // namespace octvol
