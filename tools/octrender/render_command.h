// octrender render FILE -o IMAGE: flags to RenderOptions, one call to renderFrames().
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <optional>
#include <string>
#include <vector>

#include "lib/render/render_args.h"
#include "lib/render/render_console.h"
#include "lib/render/render_options.h"

namespace octvol::tools {

CLI::App* addRenderCommand(CLI::App& app, RenderArgs& args);
int runRender(const RenderArgs& args);
// Runs `run` with the options of `args` and, when `speak`, octrender's console
// (statistics on stdout, remarks on stderr, a progress bar on a terminal unless
// --quiet); without, a console that shows nothing. Returns 0.
int runWithConsole(const RenderArgs& args, bool speak,
                   const std::function<void(const RenderOptions&, const RenderConsole&)>& run);

}  // namespace octvol::tools
