// `info FILE`: the same subcommand in octbuild and octrender.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

namespace octvol::tools {

struct InfoArgs {
  std::string file;
  bool json = false;
};

CLI::App* addInfoCommand(CLI::App& app, InfoArgs& args);
int runInfo(const InfoArgs& args);

}  // namespace octvol::tools
