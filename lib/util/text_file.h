// Small text outputs of a run (a --stats-json file), written atomically after the
// work; declared with the run's other files (format::RunFiles) before it starts.
#pragma once

#include <string>

namespace octvol {

// Writes `text` to `path` through a temporary beside it; an existing file is
// replaced only with `overwrite`. Throws IoError.
void writeTextAtomically(const std::string& path, const std::string& text, bool overwrite);

}  // namespace octvol
