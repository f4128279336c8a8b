// octrender: render a .octv file. This release has the `info` command; rendering
// (raycasting and texture mapping) lands with the renderer.
#include <CLI/CLI.hpp>

#include "common/info_command.h"
#include "common/tool_main.h"

int main(int argc, char** argv) {
  using namespace octvol::tools;
  CLI::App app("octrender: render octree-volume (.octv) files written by octbuild.", "octrender");
  app.footer(std::string("Examples:\n  octrender info ch2.octv\n  octrender info ch2.octv --json\n\n") +
             kExitCodeHelp);
  app.require_subcommand(1);
  InfoArgs info;
  addInfoCommand(app, info);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e) == 0 ? 0 : kExitUsage;
  }
  return runTool("octrender", [&] { return runInfo(info); });
}
