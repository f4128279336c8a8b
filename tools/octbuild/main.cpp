// octbuild: convert a volume (raw, NIfTI, NRRD, DICOM, TIFF, HDF5) into an octree-volume (.octv)
// file.
#include <CLI/CLI.hpp>

#include "common/info_command.h"
#include "common/tool_main.h"
#include "octbuild/commands.h"

int main(int argc, char** argv) {
  using namespace octvol::tools;
  CLI::App app(
      "octbuild: convert a volume (raw, NIfTI-1/2, NRRD, a DICOM series, a TIFF stack, HDF5)\n"
      "into an octree-volume file (.octv):\n"
      "min/max octree nodes, lossless zstd bricks, and block selections per intensity range.",
      "octbuild");
  app.footer(std::string(R"(Examples:
  octbuild /usr/share/mricron/templates/ch2.nii.gz -o ch2.octv --range brain=40:255
  octbuild brainsmall.den --dims 128,128,84 --type uint8 --header 62 -o brain.octv
  octbuild ct.raw --dims 512x512x300 --type int16 --endian big --spacing 0.7,0.7,1.25 \
           --range bone=300:3000 --range soft=-200:200 -o ct.octv
  octbuild scan.h5:/volumes/t1 -o t1.octv --ratios 32:0.4,16:0.5,8:0.6,4:1
  octbuild vessels.raw --dims 2048,2048,1024 --range vessels=76:255 --reduce max -o vessels.octv
  octbuild aal.nii.gz --labels --levels 3 -o aal.octv   (a label map: levels by mode)
  octbuild ct-series/ -o ct.octv --range bone=300:3000        (a DICOM folder; values in HU)
  octbuild ct-series/ --series 1.2.840.113619.2.55.3.1234 -o ct.octv
  octbuild scan.nrrd -o scan.octv          (also .nhdr with detached raw or gzip data)
  octbuild stack.tif -o stack.octv         (multi-page; or 'slice_%04d.tif', or a folder)
  octbuild labels-int32.nii.gz --labels -o labels.octv   (int32 stored as uint16 if it fits)
  octbuild dose-float64.nii --convert float32 -o dose.octv
  octbuild scan.nii.gz --levels 1 -o full-only.octv
  octbuild info ch2.octv
  octbuild export ch2.octv -o ch2.raw
  octbuild export vessels.octv --level 2 -o vessels-level2.raw
  octbuild export ch2.octv -o ch2-back.nii.gz    (NIfTI-1 with the affine and units)

Memory follows the slices, not the depth: about 34 slices of the input (twice that for
.nii.gz and HDF5 inputs), a third more for the pyramid, and a small rest that grows
with the volume. Measured with 4096 x 4096 uint8 slices: 890 MiB at 32 GiB and 933 MiB
at 64 GiB of sparse data, 1101 MiB at 32 GiB of dense data. Scratch files beside
OUTPUT, unnamed and gone when octbuild ends, take about as much disk as the node and
block tables (0.3 GiB for 64 GiB sparse, 1.4 GiB for 32 GiB dense).

)") + kExitCodeHelp);
  app.require_subcommand(0, 1);
  BuildArgs build;
  build.flags.commandLine = joinArgs(argc, argv);
  addBuildOptions(app, build);
  InfoArgs info;
  CLI::App* infoCmd = addInfoCommand(app, info);
  ExportArgs exp;
  CLI::App* exportCmd = addExportCommand(app, exp);
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return octvol::tools::commandLineRefused("octbuild", app, e);
  }
  return runTool("octbuild", [&] {
    if (infoCmd->parsed()) return runInfo(info);
    if (exportCmd->parsed()) return runExport(exp);
    if (build.input.empty() || build.output.empty()) {
      std::fputs(app.help().c_str(), stderr);
      std::fputs("octbuild: error: give an INPUT volume and -o OUTPUT.octv\n", stderr);
      return int(kExitUsage);
    }
    return runBuild(build);
  });
}
