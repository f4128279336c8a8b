// octbuild's subcommands: each fills its arguments from flags and makes one library call.
#pragma once

#include <CLI/CLI.hpp>
#include <map>
#include <string>
#include <vector>

#include "lib/build/build_flags.h"
#include "lib/build/builder.h"
#include "lib/build/export.h"

namespace octvol::tools {

// The default command: INPUT -o OUT.
struct BuildArgs {
  std::string input, output;
  BuildFlags flags;  // the flags' values but the input flags', which go in when given
  std::string dims, type = "uint8", endian = "little", spacing, convert, series, affine;
  std::string reduce = "mean";
  const CLI::Option* reduceFlag = nullptr;  // --reduce: goes in only when given
  int64_t header = 0;  // signed, so that a negative value is refused, not wrapped
  int threads = 0;
  bool quiet = false, noXdmf = false;
  std::string statsJson;
  // The input flags' options, by flag ("--dims"), filled by addBuildOptions: whether a
  // flag was given is its count, never a comparison of its value with the default.
  std::map<std::string, const CLI::Option*> inputFlags;
  bool given(const std::string& flag) const {
    const auto it = inputFlags.find(flag);
    return it != inputFlags.end() && it->second->count() > 0;
  }
};
void addBuildOptions(CLI::App& app, BuildArgs& args);
int runBuild(const BuildArgs& args);

struct ExportArgs {
  std::string file, output, endian = "little", format = "auto";
  int level = 0;
  bool force = false, quiet = false;
};
CLI::App* addExportCommand(CLI::App& app, ExportArgs& args);
int runExport(const ExportArgs& args);

}  // namespace octvol::tools
