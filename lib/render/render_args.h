// `octrender render`'s flags as they are spelled (text for lists such as --size 512x512,
// the numbers as given), and their conversion to the typed RenderOptions with every
// combination and range checked. The tool fills a RenderArgs from its command line
// (tools/octrender/render_command.cpp); the Python module (python/) from keyword
// arguments named like the flags, so both refuse the same values with the same
// messages.
#pragma once

#include <optional>
#include <string>
#include <vector>

#include "lib/render/render_options.h"

namespace octvol {

struct RenderArgs {
  std::string file, output, method = "rc", tf, preset, selection, size = "512x512";
  std::string direction, up, pan, subvolume, gradient = "zh", statsJson, textureFormat = "rgba8";
  std::string window;             // "C,W" in the file's real units; empty: none
  std::string lut;                // a label map's colour table
  bool labels = false;            // draw the file as a label map
  std::vector<std::string> clip;  // "nx,ny,nz,d" each, in the camera's space
  double azimuth = 30, elevation = 20, roll = 0, zoom = 1, step = 1, orbit = 360, depthCue = 0;
  double perspective = 0;          // --perspective: the field of view in degrees; 0: parallel
  std::optional<double> distance;  // --distance: the perspective eye's, in sphere radii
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
       stats = false, quiet = false, force = false, indexSpace = false;
  bool compareReference = false;
  std::string background = "black";  // --background: see parseBackground()
};

// The typed options of `args`, their combinations checked. Throws UsageError naming
// the flag.
RenderOptions optionsFromArgs(const RenderArgs& args);

}  // namespace octvol
