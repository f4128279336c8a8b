// octrender render FILE -o IMAGE: flags to RenderOptions, one call to renderFrames().
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "lib/render/render_console.h"
#include "lib/render/render_options.h"

namespace octvol::tools {

struct RenderArgs {
  std::string file, output, method = "rc", tf, preset, selection, size = "512x512";
  std::string direction, up, pan, subvolume, gradient = "zh", statsJson, textureFormat = "rgba8";
  double azimuth = 30, elevation = 20, roll = 0, zoom = 1, step = 1, orbit = 360, depthCue = 0;
  std::string raySpacing = "1";
  double refine = 32.0;  // in 1/255 units
  std::string lod = "auto";
  double lodBias = 1.0;
  bool progressive = false;
  double textureMemoryMB = 0;
  std::optional<double> memoryMB;  // --memory; unset: the default budget
  int frames = 1, threads = 0;
  int supersample = 1;  // render at N times the size, then box-filter down
  std::string compare;  // an image to measure each frame against
  bool noShading = false, exactShading = false, mip = false, noEarlyTermination = false,
       stats = false, quiet = false, force = false;
  bool compareReference = false;
};

CLI::App* addRenderCommand(CLI::App& app, RenderArgs& args);
int runRender(const RenderArgs& args);
// The typed options of `args`, their combinations checked. Throws UsageError.
RenderOptions optionsFromArgs(const RenderArgs& args);
// Runs `run` with the options of `args` and, when `speak`, octrender's console
// (statistics on stdout, remarks on stderr, a progress bar on a terminal unless
// --quiet); without, a console that shows nothing. Returns 0.
int runWithConsole(const RenderArgs& args, bool speak,
                   const std::function<void(const RenderOptions&, const RenderConsole&)>& run);

}  // namespace octvol::tools
