// octbuild export FILE -o OUT: the voxels back, byte for byte, as raw or NIfTI-1.
#include "common/progress_bar.h"
#include "format/error.h"
#include "format/reader.h"
#include "format/run_files.h"
#include "octbuild/commands.h"

namespace octvol::tools {

CLI::App* addExportCommand(CLI::App& app, ExportArgs& a) {
  CLI::App* cmd = app.add_subcommand(
      "export",
      "Write the voxels of a .octv file back losslessly: raw bytes (x fastest), or a\n"
      "NIfTI-1 file (.nii, .nii.gz) with the spacing, scaling, unit and world affine.");
  cmd->add_option("file", a.file, "the .octv file")->required();
  cmd->add_option("-o,--output", a.output, "the file to write")->required();
  cmd->add_option("--format", a.format,
                  "raw, nifti, or auto: nifti for a name ending .nii or .nii.gz, else raw")
      ->capture_default_str();
  cmd->add_option("--endian", a.endian, "byte order of the output, little or big")
      ->capture_default_str();
  cmd->add_option("--level", a.level,
                  "which level of the resolution pyramid: 0 (the volume) or a coarser one\n"
                  "(octrender info lists them)")
      ->capture_default_str();
  cmd->add_flag("-f,--force", a.force, "replace OUTPUT if it exists");
  cmd->add_flag("-q,--quiet", a.quiet, "no progress bar");
  return cmd;
}

namespace {

bool endsWith(const std::string& s, const std::string& suffix) {
  return s.size() >= suffix.size() &&
         s.compare(s.size() - suffix.size(), suffix.size(), suffix) == 0;
}

// "raw" or "nifti", from --format (auto: by the output's name).
std::string exportFormat(const ExportArgs& a) {
  if (a.format == "raw" || a.format == "nifti") return a.format;
  if (a.format != "auto")
    throw UsageError("--format '" + a.format + "': expected raw, nifti or auto");
  return endsWith(a.output, ".nii") || endsWith(a.output, ".nii.gz") ? "nifti" : "raw";
}

}  // namespace

int runExport(const ExportArgs& a) {
  exportFormat(a);  // a bad --format is refused before any work
  ExportOptions opt;
  opt.byteOrder = parseByteOrder(a.endian, "--endian");
  opt.overwrite = a.force;
  format::RunFiles files(a.force);
  files.addInput(a.file, "the .octv file exported");
  files.addOutput(a.output, "-o");
  auto file = format::OctvFile::open(a.file);
  if (a.level < 0 || a.level >= file->levelCount())
    throw UsageError("--level " + std::to_string(a.level) + ": " + a.file + " has levels 0.." +
                     std::to_string(file->levelCount() - 1));
  ProgressBar bar("export " + a.output, !a.quiet);
  opt.progress = [&bar](double f) { bar.update(f); };
  const format::OctvFile& level = file->levelOf(a.level);
  if (exportFormat(a) == "nifti") {
    const format::World world = level.world();
    exportNifti(level, a.output, opt, world.oriented ? std::optional(world.affine) : std::nullopt,
                world.unit);
  } else {
    exportRaw(level, a.output, opt);
  }
  return 0;
}

}  // namespace octvol::tools
