// octsample truth: flags to TruthOptions, one render, one image out.
#include <CLI/CLI.hpp>
#include <cstdio>
#include <string>
#include <vector>

#include "common/tool_main.h"
#include "format/error.h"
#include "format/run_files.h"
#include "lib/image/image.h"
#include "lib/util/number_list.h"
#include "samples/analytic_truth.h"
#include "samples/octsample_commands.h"

namespace octvol::samples {

namespace {

struct TruthArgs {
  std::string kind, output, size = "512x512", dims, type = "uint8", preset, tf;
  double azimuth = 30, elevation = 20, roll = 0, zoom = 1, step = 1, depthCue = 0;
  int supersample = 1;
  bool noShading = false, quiet = false, force = false;
};

TruthOptions optionsFrom(const TruthArgs& a) {
  TruthOptions o;
  const auto kind = parseSampleKind(a.kind);
  if (!kind) throw UsageError("unknown sample kind '" + a.kind + "'; expected marschner-lobb (ml)");
  o.volume = defaultSpec(*kind);
  if (*kind != SampleKind::kMarschnerLobb)
    throw UsageError(std::string("no analytic truth for ") + sampleKindName(*kind) +
                     "; only marschner-lobb (ml) has one");
  if (!a.dims.empty()) o.volume.dims = parseDims(a.dims);
  if (a.type != "uint8" && a.type != "float32")
    throw UsageError("--type '" + a.type + "': expected uint8 or float32");
  o.volume.float32 = a.type == "float32";
  if (!a.tf.empty() && !a.preset.empty()) throw UsageError("give --tf or --preset, not both");
  if (!a.tf.empty()) {
    o.transferFunction = TransferFunction::load(a.tf);
  } else {
    // The range octbuild would record for the generated volume, as octrender's presets use.
    const ValueRange range = storedValueRange(SampleGenerator(o.volume));
    o.transferFunction =
        TransferFunction::preset(a.preset.empty() ? "surface" : a.preset, range.lo, range.hi);
  }
  const glm::u32vec2 size = parseImageSize(a.size);
  o.camera.width = size.x;
  o.camera.height = size.y;
  if (uint64_t(o.camera.width) * uint64_t(a.supersample) > 16384 ||
      uint64_t(o.camera.height) * uint64_t(a.supersample) > 16384)
    throw UsageError("--size '" + a.size + "' times --supersample exceeds 16384 pixels a side");
  o.camera.azimuthDeg = a.azimuth;
  o.camera.elevationDeg = a.elevation;
  o.camera.rollDeg = a.roll;
  o.camera.zoom = a.zoom;
  o.camera.step = a.step;
  o.shading = !a.noShading;
  o.lighting.depthCue = float(a.depthCue);
  o.supersample = a.supersample;
  return o;
}

}  // namespace

int runTruth(int argc, char** argv) {
  CLI::App app{
      "Renders the analytic ground truth of a synthetic volume: the function itself, marched\n"
      "on octrender's sample grid for a volume of --dims voxels and classified and shaded as\n"
      "octrender does (only marschner-lobb has an analytic form). Compare it with\n"
      "`octrender render ... --method reference` of `octsample marschner-lobb` built by octbuild.",
      "octsample truth"};
  app.footer(
      "The camera and transfer-function flags mean what they mean for octrender render;\n"
      "presets span the value range the generated volume records (uint8: 0..255 scale).\n\n"
      "Examples:\n"
      "  octsample truth marschner-lobb -o truth.exr --size 256x256 --step 0.125 --supersample 4\n"
      "  octsample truth ml -o ml.png --preset translucent --azimuth 60 --elevation 10\n"
      "  octsample truth ml -o ml64.exr --dims 64,64,64 --type float32 --no-shading");
  TruthArgs a;
  app.add_option("kind", a.kind, "marschner-lobb (or ml)")->required();
  app.add_option("-o,--output", a.output, "image to write: .png, .tif or .exr (float RGBA)")
      ->required();
  app.add_option("--dims", a.dims, "the volume it stands for, X,Y,Z (default: 41,41,41)");
  app.add_option("--type", a.type, "uint8 or float32: the stored-value scale")
      ->capture_default_str();
  app.add_option("--size", a.size, "image size WxH")->capture_default_str();
  app.add_option("--azimuth", a.azimuth, "degrees about the up axis")->capture_default_str();
  app.add_option("--elevation", a.elevation, "degrees above the horizon")->capture_default_str();
  app.add_option("--roll", a.roll, "degrees about the view axis")->capture_default_str();
  app.add_option("--zoom", a.zoom, "1: the volume's bounding sphere fits the image")
      ->capture_default_str();
  app.add_option("--step", a.step, "sample spacing along rays, in voxels")->capture_default_str();
  app.add_option("--supersample", a.supersample,
                 "render N*W x N*H and average each N x N block (1..8)")
      ->capture_default_str();
  app.add_option("--preset", a.preset,
                 "built-in transfer function: surface, bone, translucent, ramp (default surface)");
  app.add_option("--tf", a.tf, "transfer function file, over stored values");
  app.add_flag("--no-shading", a.noShading, "classify only, no lighting");
  app.add_option("--depth-cue", a.depthCue, "darken with depth, 0..1")->capture_default_str();
  app.add_flag("-f,--force", a.force, "replace OUTPUT if it exists");
  app.add_flag("-q,--quiet", a.quiet, "print nothing on success");
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return octvol::tools::commandLineRefused("octsample", app, e);
  }
  return tools::runTool("octsample truth", [&] {
    const TruthOptions o = optionsFrom(a);
    format::RunFiles files(a.force);
    files.addInput(a.tf, "the --tf transfer function");
    files.addOutput(a.output, "-o");
    writeImage(renderMarschnerLobbTruth(o), a.output, {.overwrite = a.force});
    if (!a.quiet) {
      const glm::u32vec3 d = o.volume.dims;
      std::printf("%s truth for %ux%ux%u %s, %ux%u x%d, step %g -> %s\n",
                  sampleKindName(o.volume.kind), d.x, d.y, d.z, a.type.c_str(), o.camera.width,
                  o.camera.height, o.supersample, o.camera.step, a.output.c_str());
    }
    return 0;
  });
}

}  // namespace octvol::samples
