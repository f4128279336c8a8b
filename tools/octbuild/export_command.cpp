// octbuild export FILE -o OUT: the voxels back, byte for byte.
#include "common/progress_bar.h"
#include "format/error.h"
#include "format/reader.h"
#include "format/run_files.h"
#include "octbuild/commands.h"

namespace octvol::tools {

CLI::App* addExportCommand(CLI::App& app, ExportArgs& a) {
  CLI::App* cmd = app.add_subcommand(
      "export", "Write the voxels of a .octv file back as raw bytes (x fastest), losslessly.");
  cmd->add_option("file", a.file, "the .octv file")->required();
  cmd->add_option("-o,--output", a.output, "the raw file to write")->required();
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

int runExport(const ExportArgs& a) {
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
  exportRaw(file->levelOf(a.level), a.output, opt);
  return 0;
}

}  // namespace octvol::tools
