// The .octv format version: one place for the magic, the major and minor numbers,
// and a named constant for each change that alters reading. Readers branch on the
// names below, never on bare numbers.
#pragma once

#include <cstdint>

namespace octvol::format {

// First 8 bytes of every .octv file (inside the HDF5 user block).
inline constexpr char kMagic[8] = {'O', 'C', 'T', 'V', 'O', 'L', '\r', '\n'};

// A reader refuses a major version it does not know; minor versions only add
// fields that an older reader may ignore.
inline constexpr uint16_t kMajorVersion = 1;
inline constexpr uint16_t kMinorVersion = 4;

// Changes that alter reading, named so that readers test features, not numbers.
// 1.0: first release (user-block directory, node/brick/selection tables).
inline constexpr uint16_t kMinorFirstRelease = 0;
// 1.1: FileHeader::tableChecksums holds XXH3-64 of every table, verified at open.
inline constexpr uint16_t kMinorTableChecksums = 1;
// 1.2: HeaderExtension (bytes 304..343) points to a table of coarser levels.
inline constexpr uint16_t kMinorLevels = 2;
// 1.3: WorldExtension (bytes 344..455): the index-to-world affine and the space unit.
inline constexpr uint16_t kMinorWorld = 3;
// 1.4: ValueExtension (bytes 456..535): what the voxels are (intensities or labels) and
// the /histogram table of level 0's values.
inline constexpr uint16_t kMinorValues = 4;

}  // namespace octvol::format

namespace octvol {
// The octvol release and git revision this binary was built from (provenance).
const char* octvolVersion();
const char* octvolGitRevision();
}  // namespace octvol
