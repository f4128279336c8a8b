// Small text outputs of a run (a --stats-json file): checked before the work starts,
// written atomically after it.
#pragma once

#include <string>

namespace octvol {

// Throws IoError naming `flag` if `path`'s folder does not exist or is not writable,
// or `path` is a folder.
void checkWritable(const std::string& path, const std::string& flag);
// Writes `text` to `path` through a temporary beside it, replacing any old file.
void writeTextAtomically(const std::string& path, const std::string& text);

}  // namespace octvol
