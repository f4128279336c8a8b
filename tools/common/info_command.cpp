#include "common/info_command.h"

#include <cstdio>
#include <nlohmann/json.hpp>

#include "format/reader.h"
#include "lib/build/file_info.h"

namespace octvol::tools {

CLI::App* addInfoCommand(CLI::App& app, InfoArgs& args) {
  CLI::App* cmd =
      app.add_subcommand("info",
                         "Describe a .octv file: dims, type, spacing, value range, content kind\n"
                         "and percentiles, nodes, bricks, file size against raw size, and each\n"
                         "selection's blocks per size.");
  cmd->add_option("file", args.file, "the .octv file")->required();
  cmd->add_flag("--json", args.json, "print the same as one JSON object");
  return cmd;
}

int runInfo(const InfoArgs& args) {
  auto file = format::OctvFile::open(args.file);
  if (args.json)
    std::printf("%s\n", describeFileJson(*file).dump(2).c_str());
  else
    std::fputs(describeFile(*file).c_str(), stdout);
  return 0;
}

}  // namespace octvol::tools
