// octbuild INPUT -o OUT: flags to BuildOptions, one call to buildOctreeVolume().
#include <tbb/global_control.h>

#include <chrono>
#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "common/progress_bar.h"
#include "format/error.h"
#include "format/run_files.h"
#include "format/voxel_type.h"
#include "lib/build/build_flags.h"
#include "lib/build/pyramid.h"
#include "lib/build/xdmf_sidecar.h"
#include "lib/util/peak_rss.h"
#include "lib/util/text_file.h"
#include "octbuild/commands.h"

namespace octvol::tools {

namespace {

nlohmann::json selectionsJson(const std::vector<SelectionSummary>& selections) {
  nlohmann::json sels = nlohmann::json::array();
  for (const SelectionSummary& s : selections) {
    nlohmann::json bySize = nlohmann::json::object();
    for (int k = format::kRatioSlots - 1; k >= 0; --k)
      if (s.blocksPerLog2[size_t(k)]) bySize[std::to_string(1 << k)] = s.blocksPerLog2[size_t(k)];
    sels.push_back({{"name", s.name},
                    {"lo", s.lo},
                    {"hi", s.hi},
                    {"blocks", s.blocks},
                    {"blocks_by_size", bySize},
                    {"non_empty_voxels", s.nonEmptyVoxels},
                    {"covered_voxels", s.coveredVoxels}});
  }
  return sels;
}

nlohmann::json reportJson(const BuildReport& r, const std::string& input, const std::string& out) {
  nlohmann::json levels = nlohmann::json::array();
  for (const LevelSummary& l : r.levels)
    levels.push_back({{"dims", {l.dims.x, l.dims.y, l.dims.z}},
                      {"bricks", l.bricks},
                      {"stored_bricks", l.storedBricks},
                      {"nodes", l.nodes},
                      {"selections", selectionsJson(l.selections)}});
  return {
      {"input", input},
      {"output", out},
      {"input_bytes", r.inputBytes},
      {"file_bytes", r.fileBytes},
      {"bricks", r.bricks},
      {"stored_bricks", r.storedBricks},
      {"nodes", r.nodes},
      {"nan_voxels", r.nanVoxels},
      {"threads", tbb::global_control::active_value(tbb::global_control::max_allowed_parallelism)},
      {"seconds",
       {{"read", r.seconds.read},
        {"octree", r.seconds.octree},
        {"select", r.seconds.select},
        {"compress", r.seconds.compress},
        {"write", r.seconds.write},
        {"reduce", r.seconds.reduce},
        {"total", r.seconds.total}}},
      {"peak_rss_mib", peakRssMiB()},
      {"selections", selectionsJson(r.selections)},
      {"levels", levels}};
}

}  // namespace

void addBuildOptions(CLI::App& app, BuildArgs& a) {
  app.add_option("input", a.input,
                 "input volume: a raw file (needs --dims); NIfTI-1/2 .nii, .nii.gz or a .hdr/.img\n"
                 "pair (also Analyze 7.5), compressed or not whatever the name; NRRD .nrrd/.nhdr;\n"
                 "a TIFF stack (multi-page .tif, slice_%04d.tif, or a folder of .tif files);\n"
                 "a folder of DICOM slices (one series); FILE.h5:/dataset; or an .octv");
  app.add_option("-o,--output", a.output, "the .octv file to write");
  auto* raw = "Input";
  a.inputFlags["--dims"] =
      app.add_option("--dims", a.dims,
                     "raw input: voxels in x,y,z, e.g. 128,128,84 (NIfTI and HDF5 state their\n"
                     "own: --dims, --type, --endian and --header are refused for them)")
          ->group(raw);
  a.inputFlags["--type"] =
      app.add_option("--type", a.type,
                     "raw input: uint8, uint16, int16, float32; or int32, uint32, float64\n"
                     "(stored in a narrower type, see --convert)")
          ->capture_default_str()
          ->group(raw);
  a.inputFlags["--endian"] =
      app.add_option("--endian", a.endian, "raw input: byte order, little or big")
          ->capture_default_str()
          ->group(raw);
  a.inputFlags["--header"] =
      app.add_option("--header", a.header, "raw input: bytes to skip at the start of the file")
          ->capture_default_str()
          ->group(raw);
  a.inputFlags["--spacing"] =
      app.add_option("--spacing", a.spacing,
                     "voxel spacing x,y,z; for NIfTI and HDF5 it replaces what the file says\n"
                     "(needed when the file's spacing is zero, NaN, Inf or absurd)")
          ->group(raw);
  a.inputFlags["--affine"] =
      app.add_option("--affine", a.affine,
                     "the index-to-world map, 12 numbers: the 3 x 4 matrix row by row (RAS+ mm,\n"
                     "world = A (i, j, k, 1)); replaces what the input says, and its columns'\n"
                     "lengths become the spacing (e.g. -1,0,0,90,0,1,0,-126,0,0,1,-72)")
          ->group(raw);
  a.inputFlags["--convert"] =
      app.add_option("--convert", a.convert,
                     "int32, uint32 or float64 input: store it as uint8, uint16, int16 or\n"
                     "float32 (float32 rounds; an integer type refuses a value it cannot\n"
                     "hold). Without it such input is stored in the narrowest type that holds\n"
                     "every value exactly, or refused when none does")
          ->group(raw);
  app.add_flag("--no-xdmf", a.noXdmf,
               "do not write the XDMF sidecar OUT.xdmf (which lets ParaView and VisIt open\n"
               "the voxels)");
  a.inputFlags["--series"] =
      app.add_option("--series", a.series,
                     "DICOM folder input: the SeriesInstanceUID of the series to read, when\n"
                     "the folder holds several (the error without it lists them)")
          ->group(raw);
  auto* sel = "Block selection";
  app.add_option("--range", a.flags.ranges,
                 "[NAME=]LO:HI, repeatable: store a block selection for voxels in [LO,HI],\n"
                 "in the input's real units (scl_slope/scl_inter or DICOM rescale applied:\n"
                 "HU for CT) (default: one selection 'all' of every value above the\n"
                 "background, or below it when the background is the type's largest value)")
      ->group(sel);
  app.add_option("--ratios", a.flags.ratios,
                 "SIZE:R list: a block of SIZE^3 is taken when its empty fraction is below R\n"
                 "(default: the paper's 32:0.4,16:0.5,8:0.6,4:1)")
      ->group(sel);
  auto* store = "Storage";
  app.add_option("--brick", a.flags.brick, "brick (HDF5 chunk) edge: 8, 16, 32, 64 or 128")
      ->capture_default_str()
      ->group(store);
  app.add_option("--level", a.flags.level, "zstd compression level, 1..22")
      ->capture_default_str()
      ->group(store);
  app.add_option("--levels", a.flags.levels,
                 "levels of the resolution pyramid, the volume included: a number (1: none),\n"
                 "or auto: halve each axis until a level fits in one brick")
      ->capture_default_str()
      ->group(store);
  a.reduceFlag = app.add_option("--reduce", a.reduce,
                                "how a coarser level's voxel is made from the 2x2x2 below it: "
                                "mean\n(intensities), max, or mode (label volumes: never a "
                                "mean; the default\nwith --labels)")
                     ->capture_default_str()
                     ->group(store);
  app.add_flag("--labels", a.flags.labels,
               "the volume is a label map (integer voxels, 0 unlabelled): recorded in the\n"
               "file, its levels made by mode (another --reduce is refused), and without\n"
               "--range one selection 'labels' of every label from 1 up. The default for an\n"
               "input that says it holds labels (NIfTI intent NIFTI_INTENT_LABEL, as aal's;\n"
               "an .octv label map)")
      ->group(store);
  app.add_flag("--intensity", a.flags.intensity,
               "build the volume as intensities even where the input says it holds labels")
      ->group(store);
  app.add_option("--background", a.flags.background,
                 "fill value: bricks holding only this value are not stored")
      ->capture_default_str()
      ->group(store);
  app.add_option("--nan", a.flags.nan,
                 "float volumes holding NaN or +-Inf: 'reject' (an error) or 'empty' (stored\n"
                 "losslessly, empty for every range, ignored by min/max; coarser levels\n"
                 "leave them out of a group). Integer volumes hold neither: no effect there")
      ->capture_default_str()
      ->group(store);
  app.add_flag("-f,--force", a.flags.force, "replace OUTPUT if it exists");
  app.add_flag("-q,--quiet", a.quiet, "print nothing but errors");
  app.add_option("-j,--threads", a.threads, "worker threads (default: every core)");
  app.add_option("--stats-json", a.statsJson, "write phase times, sizes and blocks as JSON here");
}

int runBuild(const BuildArgs& a) {
  // --reduce goes in only when given: a label map refuses one other than mode.
  BuildFlags flags = a.flags;
  if (a.reduceFlag->count() > 0) flags.reduce = a.reduce;
  BuildOptions opt = buildOptionsFromFlags(flags);
  if (a.threads < 0) throw UsageError("--threads must be 0 (every core) or more");
  // Every file the build writes, checked before any work against what it reads.
  format::RunFiles files(a.flags.force);
  for (const std::string& f : volumeFiles(a.input)) files.addInput(f, "the input volume");
  files.addOutput(a.output, "-o");
  if (!a.noXdmf) files.addOutput(xdmfSidecarPath(a.output), "the XDMF sidecar (--no-xdmf: none)");
  if (!a.statsJson.empty()) files.addOutput(a.statsJson, "--stats-json");

  // Each input flag goes in only when it was given (count(), not a comparison with its
  // default), so that openVolume() can honour or refuse every one of them.
  if (a.given("--dims")) flags.dims = a.dims;
  if (a.given("--type")) flags.type = a.type;
  if (a.given("--endian")) flags.endian = a.endian;
  if (a.given("--header")) flags.header = a.header;
  if (a.given("--spacing")) flags.spacing = a.spacing;
  if (a.given("--affine")) flags.affine = a.affine;
  if (a.given("--convert")) flags.convert = a.convert;
  if (a.given("--series")) flags.series = a.series;
  const VolumeOverrides given = volumeOverridesFromFlags(flags);
  std::unique_ptr<tbb::global_control> threads;
  if (a.threads > 0)
    threads = std::make_unique<tbb::global_control>(tbb::global_control::max_allowed_parallelism,
                                                    size_t(a.threads));
  auto source = openVolume(a.input, given);
  {
    ProgressBar bar("octbuild " + a.output, !a.quiet);
    // The rate is of input read, and the fraction too (time left follows from both);
    // once the last slab is in, what remains is the tables, which the note says.
    const double inputMB =
        double(source->info().voxelCount()) * double(format::voxelBytes(source->info().type)) / 1e6;
    const auto started = std::chrono::steady_clock::now();
    opt.progress = [&bar, inputMB, started](double f) {
      const double s =
          std::chrono::duration<double>(std::chrono::steady_clock::now() - started).count();
      char note[64];
      if (f >= 1.0)
        std::snprintf(note, sizeof(note), "writing the tables");
      else
        std::snprintf(note, sizeof(note), "%.0f MB/s read", s > 0 ? f * inputMB / s : 0.0);
      bar.update(f, note);
    };
    BuildReport r = buildOctreeVolume(*source, a.output, opt);
    bar.finish();
    if (!a.noXdmf) writeXdmfSidecar(a.output, a.flags.force);
    if (!a.quiet)
      for (const std::string& t : r.staleTemporariesRemoved)
        std::fprintf(stderr, "octbuild: note: removed %s, left by an interrupted run\n", t.c_str());
    if (!a.statsJson.empty())
      writeTextAtomically(a.statsJson, reportJson(r, a.input, a.output).dump(2) + "\n",
                          a.flags.force);
    if (!a.quiet) {
      const VolumeInfo& info = source->info();
      std::printf("wrote %s: %.2f MiB, %.1f%% of the %.2f MiB raw voxels (%u x %u x %u %s)\n",
                  a.output.c_str(), double(r.fileBytes) / 1048576.0,
                  100.0 * double(r.fileBytes) / double(r.inputBytes),
                  double(r.inputBytes) / 1048576.0, info.dims.x, info.dims.y, info.dims.z,
                  format::voxelTypeName(info.type));
      std::printf(
          "  %.2f s (%.0f MB/s): read %.2f, octree %.2f, select %.2f, compress %.2f, "
          "write %.2f, reduce %.2f; peak RSS %.0f MiB\n",
          r.seconds.total, double(r.inputBytes) / 1e6 / r.seconds.total, r.seconds.read,
          r.seconds.octree, r.seconds.select, r.seconds.compress, r.seconds.write, r.seconds.reduce,
          peakRssMiB());
      if (r.levels.size() > 1) {
        std::printf("  %zu levels (%s):", r.levels.size(), reductionName(effectiveReduction(opt)));
        for (size_t k = 1; k < r.levels.size(); ++k)
          std::printf("%s %ux%ux%u", k > 1 ? "," : "", r.levels[k].dims.x, r.levels[k].dims.y,
                      r.levels[k].dims.z);
        std::printf("\n");
      }
      for (const SelectionSummary& s : r.selections) {
        std::printf("  selection %s [%g, %g]: %llu blocks (", s.name.c_str(), s.lo, s.hi,
                    (unsigned long long)s.blocks);
        bool first = true;
        for (int k = format::kRatioSlots - 1; k >= 0; --k)
          if (s.blocksPerLog2[size_t(k)]) {
            std::printf("%s%d^3: %llu", first ? "" : ", ", 1 << k,
                        (unsigned long long)s.blocksPerLog2[size_t(k)]);
            first = false;
          }
        std::printf(")\n");
      }
      if (r.nanVoxels)
        std::printf("  %llu NaN/Inf voxels stored as empty\n", (unsigned long long)r.nanVoxels);
    }
  }
  return 0;
}

}  // namespace octvol::tools
