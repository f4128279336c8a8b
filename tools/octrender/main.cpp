// octrender: render a .octv file (raycasting or texture mapping), describe it, or compare
// two images.
#include <CLI/CLI.hpp>

#include "common/info_command.h"
#include "common/tool_main.h"
#include "octrender/compare_command.h"
#include "octrender/render_command.h"

int main(int argc, char** argv) {
  using namespace octvol::tools;
  CLI::App app("octrender: render octree-volume (.octv) files written by octbuild.", "octrender");
  app.footer(std::string(R"(Examples:
  octrender render ch2.octv -o ch2.png --preset surface --size 512x512 --stats
  octrender render ch2.octv -o ch2.exr --preset translucent --azimuth 90 --elevation 10
  octrender render ch2.octv -o turn.png --frames 36 --orbit 360 --method rc --force
  octrender render ch2.octv -o mip.png --mip --background white
  octrender render ch2.octv -o persp.png --perspective 40 --azimuth 30 --elevation 15
  octrender render ch2.octv -o inside.png --perspective 90 --distance 0.45 --preset translucent
  octrender render ch2.octv -o ch2.png --background transparent
  octrender render ch2.octv -o big.png --size 1024x1024 --ray-spacing auto
  octrender render big.octv -o first.png --progressive --stats
  octrender render big.octv -o full.png --lod 0
  octrender render ch2.octv -o tm.png --method tm --texture-memory 4 --stats
  octrender render ch2.octv -o tm.png --method tm --texture-format value
  octrender render ct.octv -o bone.png --tf bone.tf --selection bone --subvolume 0,0,0:256,256,100
  octrender render ml.octv -o ml.exr --method reference --lod 0 --step 0.125 --supersample 4
  octrender render ml.octv -o rc.png --compare truth.exr --stats-json rc.json
  octrender compare rc.png truth.exr --json
  octrender info ch2.octv --json

)") + kExitCodeHelp);
  app.require_subcommand(1);
  InfoArgs info;
  CLI::App* infoCmd = addInfoCommand(app, info);
  octvol::RenderArgs render;
  CLI::App* renderCmd = addRenderCommand(app, render);
  CompareArgs compare;
  addCompareCommand(app, compare);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return octvol::tools::commandLineRefused("octrender", app, e);
  }
  return runTool("octrender", [&] {
    if (infoCmd->parsed()) return runInfo(info);
    return renderCmd->parsed() ? runRender(render) : runCompare(compare);
  });
}
