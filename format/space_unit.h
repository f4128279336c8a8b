// Names and sizes of the space units (format 1.3's WorldExtension::spaceUnit).
#pragma once

#include <optional>
#include <string_view>

#include "format/layout.h"

namespace octvol::format {

// "m", "mm", "um", or "unknown".
inline const char* spaceUnitName(SpaceUnit unit) {
  switch (unit) {
    case SpaceUnit::kMetre:
      return "m";
    case SpaceUnit::kMillimetre:
      return "mm";
    case SpaceUnit::kMicrometre:
      return "um";
    case SpaceUnit::kUnknown:
      break;
  }
  return "unknown";
}

// Accepts the names above (and "micron", "µm", "meter", "metre", "millimetre").
inline std::optional<SpaceUnit> parseSpaceUnit(std::string_view name) {
  if (name == "m" || name == "meter" || name == "metre") return SpaceUnit::kMetre;
  if (name == "mm" || name == "millimeter" || name == "millimetre") return SpaceUnit::kMillimetre;
  if (name == "um" || name == "micron" || name == "\xC2\xB5m" || name == "micrometer" ||
      name == "micrometre")
    return SpaceUnit::kMicrometre;
  if (name == "unknown") return SpaceUnit::kUnknown;
  return std::nullopt;
}

// Micrometres in one unit; 0 when the unit is unknown.
inline double micrometresPer(SpaceUnit unit) {
  switch (unit) {
    case SpaceUnit::kMetre:
      return 1e6;
    case SpaceUnit::kMillimetre:
      return 1e3;
    case SpaceUnit::kMicrometre:
      return 1.0;
    case SpaceUnit::kUnknown:
      break;
  }
  return 0.0;
}

}  // namespace octvol::format
