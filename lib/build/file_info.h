// What `info` prints about a .octv file: a text report and the same as JSON.
//
// Everything comes from the mapped tables; no brick is decompressed, so info on a
// large file costs one pass over the node table at most.
#pragma once

#include <nlohmann/json_fwd.hpp>
#include <string>

#include "format/reader.h"

namespace octvol {

std::string describeFile(const format::OctvFile& file);
nlohmann::json describeFileJson(const format::OctvFile& file);

}  // namespace octvol
