// octbuild's flags as they are spelled (--range bone=300:3000, --levels auto,
// --spacing 0.7,0.7,1.25), and their conversion to BuildOptions and VolumeOverrides
// with every value checked. The tool fills a BuildFlags from its command line
// (tools/octbuild/build_command.cpp); the Python module (python/) from keyword
// arguments named like the flags, so both refuse the same values with the same
// messages.
#pragma once

#include <cstdint>
#include <optional>
#include <string>
#include <vector>

#include "lib/build/builder.h"
#include "lib/volume/volume_source.h"

namespace octvol {

struct BuildFlags {
  // The input flags, each set only when it was given, whatever its value (see
  // VolumeOverrides): --dims, --type, --endian, --header, --spacing, --convert, --series.
  std::optional<std::string> dims, type, endian, spacing, convert, series, affine;
  std::optional<int64_t> header;  // signed, so that a negative value is refused, not wrapped
  // How the file is made.
  std::vector<std::string> ranges;  // --range, repeatable
  std::string ratios;               // --ratios; empty: the paper's
  std::string levels = "auto", nan = "reject";
  // --reduce, set only when given: unset is mean, or mode for a label map (which
  // refuses any other).
  std::optional<std::string> reduce;
  int brick = 32, level = 3;
  double background = 0.0;
  bool labels = false;     // --labels: the volume is a label map
  bool intensity = false;  // --intensity: not one, whatever the input says
  bool force = false;
  std::string commandLine;  // recorded in the file's provenance
};

// Everything but the input flags and the progress callback. Throws UsageError
// naming the flag.
BuildOptions buildOptionsFromFlags(const BuildFlags& flags);
// The input flags. Throws UsageError naming the flag.
VolumeOverrides volumeOverridesFromFlags(const BuildFlags& flags);

// "little"/"le" or "big"/"be"; UsageError naming `flag` otherwise.
ByteOrder parseByteOrder(const std::string& text, const char* flag);
// --spacing X,Y,Z: three positive numbers. Throws UsageError.
glm::dvec3 parseSpacing(const std::string& text);
// --affine: 12 numbers, the 3 x 4 index-to-world matrix row by row (RAS+, world =
// A (i, j, k, 1)), finite and not singular. Throws UsageError.
glm::dmat4 parseAffine(const std::string& text);

}  // namespace octvol
