#include "lib/render/frame_report.h"

#include <cmath>

#include "lib/util/peak_rss.h"

namespace octvol {

namespace {

using ull = unsigned long long;

// ---- One frame's record ----------------------------------------------------------

nlohmann::json frameJson(const FrameStats& st) {
  return {{"wall_ms", 1e3 * st.wallSeconds},
          {"template_ms", 1e3 * st.templateSeconds},
          {"shading_ms", 1e3 * st.shadingSeconds},
          {"projection_cpu_ms", 1e3 * st.projectionSeconds},
          {"sampling_cpu_ms", 1e3 * st.samplingSeconds},
          {"blocks_projected", st.blocksProjected},
          {"blocks_skipped_opaque", st.blocksSkipped},
          {"samples", st.samples},
          {"ray_spacing", st.raySpacing},
          {"sparse_rays", st.sparseRays},
          {"pixel_rays", st.pixelRays},
          {"blend_ms", 1e3 * st.blendSeconds},
          {"template_bytes", st.templateBytes},
          {"threads", st.threads},
          {"prefetch_ms", 1e3 * st.prefetchSeconds},
          {"load_cpu_ms", 1e3 * st.cache.loadSeconds},
          {"bricks_loaded", st.cache.bricksLoaded},
          {"bricks_evicted", st.cache.bricksEvicted},
          {"gradient_tiles", st.cache.gradientTiles},
          {"bricks_decompressed", st.cache.bricksDecompressed},
          {"bytes_decompressed", st.cache.bytesDecompressed},
          {"cache_resident_bytes", st.cache.residentBytes}};
}

nlohmann::json frameJson(const TmFrameStats& st) {
  return {{"wall_ms", 1e3 * st.wallSeconds},
          {"template_ms", 1e3 * st.templateSeconds},
          {"pasting_ms", 1e3 * st.pastingSeconds},
          {"bind_blend_ms", 1e3 * st.bindBlendSeconds},
          {"upload_ms", 1e3 * st.uploadSeconds},
          {"classify_ms", 1e3 * st.classifySeconds},
          {"readback_ms", 1e3 * st.readbackSeconds},
          {"blocks_drawn", st.blocksDrawn},
          {"polygons", st.polygons},
          {"vertices", st.vertices},
          {"binds", st.binds},
          {"uploads", st.uploads},
          {"evictions", st.evictions},
          {"resident_bytes", st.residentBytes},
          {"template_bytes", st.templateBytes},
          {"prefetch_ms", 1e3 * st.prefetchSeconds},
          {"bricks_loaded", st.cache.bricksLoaded},
          {"bricks_evicted", st.cache.bricksEvicted},
          {"bricks_decompressed", st.cache.bricksDecompressed},
          {"bytes_decompressed", st.cache.bytesDecompressed},
          {"cache_resident_bytes", st.cache.residentBytes},
          {"blocks_classified", st.blocksClassified}};
}

void printFrame(const RenderConsole& console, int f, const FrameStats& st) {
  console.print(
      "frame %d: %.2f ms wall; template %.2f ms, shading tables %.3f ms, projection %.2f ms, "
      "sampling %.2f ms (CPU, %d threads); %llu block-tiles projected, %llu skipped opaque; "
      "%llu samples; rays: %llu sparse (%.2f pixels apart), %llu per pixel; bricks: %llu "
      "loaded (prefetch %.2f ms), %llu evicted, %llu gradient tiles made, %.1f MiB resident\n",
      f, 1e3 * st.wallSeconds, 1e3 * st.templateSeconds, 1e3 * st.shadingSeconds,
      1e3 * st.projectionSeconds, 1e3 * st.samplingSeconds, st.threads, ull(st.blocksProjected),
      ull(st.blocksSkipped), ull(st.samples), ull(st.sparseRays), st.raySpacing, ull(st.pixelRays),
      ull(st.cache.bricksLoaded), 1e3 * st.prefetchSeconds, ull(st.cache.bricksEvicted),
      ull(st.cache.gradientTiles), double(st.cache.residentBytes) / 1048576.0);
}

void printFrame(const RenderConsole& console, int f, const TmFrameStats& st) {
  console.print(
      "frame %d: %.2f ms wall; template %.3f ms, pasting %.2f ms, binding and blending %.2f "
      "ms, upload %.2f ms, classification %.2f ms, readback %.2f ms; %llu blocks, %llu "
      "polygons; %llu binds, %llu uploads, %llu evictions, %.1f MiB resident\n",
      f, 1e3 * st.wallSeconds, 1e3 * st.templateSeconds, 1e3 * st.pastingSeconds,
      1e3 * st.bindBlendSeconds, 1e3 * st.uploadSeconds, 1e3 * st.classifySeconds,
      1e3 * st.readbackSeconds, ull(st.blocksDrawn), ull(st.polygons), ull(st.binds),
      ull(st.uploads), ull(st.evictions), double(st.residentBytes) / 1048576.0);
}

}  // namespace

// ---- The run ---------------------------------------------------------------------

std::optional<std::string> selectionRemark(const SetupStats& setup, bool stats) {
  // A derived selection costs time, and a forced one that leaves voxels out changes
  // the image: both are said whether or not --stats asked.
  if (stats || !setup.selectionCoversSupport ||
      setup.selectionNote.find("derived") != std::string::npos)
    return setup.selectionNote;
  return std::nullopt;
}

FrameReport::FrameReport(const RenderConsole& console, bool printFrames)
    : console_(console), printFrames_(printFrames) {}

void FrameReport::addFrame(int frame, const FrameStats& stats) {
  frame_ = frame;
  templateBytes_ = stats.templateBytes;
  renderSeconds_ += stats.wallSeconds;
  frames_.push_back(frameJson(stats));
  if (printFrames_) printFrame(console_, frame, stats);
}

void FrameReport::addFrame(int frame, const TmFrameStats& stats) {
  frame_ = frame;
  templateBytes_ = stats.templateBytes;
  renderSeconds_ += stats.wallSeconds;
  frames_.push_back(frameJson(stats));
  if (printFrames_) printFrame(console_, frame, stats);
}

void FrameReport::addDifference(const std::string& prefix, const std::string& what,
                                const ImageDifference& d, bool print) {
  nlohmann::json& record = frames_.back();
  record[prefix + "_rmse"] = d.rmse;
  record[prefix + "_psnr_db"] = reportedPsnr(d.psnr);
  record[prefix + "_nonfinite_pixels"] = d.nonFiniteA;
  record[prefix + "_ssim"] = d.ssim;
  record[prefix + "_max_abs"] = d.maxAbs;
  if (print)
    console_.print(
        "frame %d against %s: RMSE %.5f, PSNR %.2f dB, SSIM %.4f, largest difference %.4f%s\n",
        frame_, what.c_str(), d.rmse, d.psnr, d.ssim, d.maxAbs,
        d.nonFiniteA || d.nonFiniteB
            ? (" (not compared: " + std::to_string(d.nonFiniteA) + " pixels of the frame and " +
               std::to_string(d.nonFiniteB) + " of the other are NaN or Inf)")
                  .c_str()
            : "");
}

void FrameReport::addWriteTimes(int frame, double writeSeconds, double writeCpuSeconds,
                                double waitSeconds) {
  nlohmann::json& record = frames_.at(size_t(frame));
  record["write_ms"] = 1e3 * writeSeconds;
  record["write_cpu_ms"] = 1e3 * writeCpuSeconds;
  record["write_wait_ms"] = 1e3 * waitSeconds;
}

void FrameReport::printSetup(const RunFigures& run, const SetupStats& ss) const {
  const std::string textures =
      run.textureBytes ? ", " + std::to_string(*run.textureBytes >> 20) + " MiB of textures" : "";
  const CacheStats& c = ss.cache;
  console_.print(
      "setup: open %.2f ms, selection %.2f ms; brick cache: budget %.0f MiB (--memory), peak "
      "%.1f MiB (%.2f bytes per voxel of the volume), %llu bricks loaded, %llu evicted, %llu "
      "gradient tiles; %llu raw bricks read (%.1f MiB decompressed), %.2f ms loading (CPU); "
      "%llu blocks (%llu projected)%s; peak RSS %.0f MiB\n",
      1e3 * run.openSeconds, 1e3 * ss.openSeconds, double(c.budgetBytes) / 1048576.0,
      double(c.peakResidentBytes) / 1048576.0,
      run.voxels ? double(c.peakResidentBytes) / double(run.voxels) : 0.0, ull(c.bricksLoaded),
      ull(c.bricksEvicted), ull(c.gradientTiles), ull(c.bricksDecompressed),
      double(c.bytesDecompressed) / 1048576.0, 1e3 * c.loadSeconds, ull(ss.blocks),
      ull(ss.projectedBlocks), textures.c_str(), peakRssMiB());
}

void FrameReport::printWriting(const RunFigures& run, int frames) const {
  console_.print(
      "frames: %d in %.2f ms wall, %.2f ms of it rendering; files written on their own thread "
      "in %.2f ms wall, %.2f ms CPU (%.2f ms a frame); the render loop waited %.2f ms for it\n",
      frames, 1e3 * run.framesSeconds, 1e3 * renderSeconds_, 1e3 * run.writeSeconds,
      1e3 * run.writeCpuSeconds, frames ? 1e3 * run.writeCpuSeconds / frames : 0.0,
      1e3 * run.writeWaitSeconds);
}

nlohmann::json FrameReport::json(const RunFigures& run, const SetupStats& ss) const {
  nlohmann::json j = {{"file", run.file},
                      {"method", run.method},
                      {"selection", ss.selectionNote},
                      {"selection_covers_support", ss.selectionCoversSupport},
                      {"open_ms", 1e3 * run.openSeconds},
                      // Loading and gradients, CPU (the first release's extraction).
                      {"extract_ms", 1e3 * ss.cache.loadSeconds},
                      {"bricks_decompressed", ss.cache.bricksDecompressed},
                      {"bytes_decompressed", ss.cache.bytesDecompressed},
                      {"blocks", ss.blocks},
                      {"projected_blocks", ss.projectedBlocks},
                      // The most the brick cache held at once.
                      {"bytes_held", ss.cache.peakResidentBytes},
                      {"memory_budget_bytes", ss.cache.budgetBytes},
                      {"bricks_loaded", ss.cache.bricksLoaded},
                      {"bricks_evicted", ss.cache.bricksEvicted},
                      {"gradient_tiles", ss.cache.gradientTiles},
                      {"peak_rss_mib", peakRssMiB()},
                      {"supersample", run.supersample},
                      {"octree_bytes", run.octreeBytes},
                      {"image_bytes", run.imageBytes},
                      {"template_bytes", templateBytes_},
                      {"frames_wall_ms", 1e3 * run.framesSeconds},
                      {"write_ms", 1e3 * run.writeSeconds},
                      {"write_cpu_ms", 1e3 * run.writeCpuSeconds},
                      {"write_wait_ms", 1e3 * run.writeWaitSeconds},
                      {"lod", run.lod},
                      {"lod_level", run.level},
                      {"lod_levels", run.levels},
                      {"lod_rule_level", run.ruleLevel},
                      {"voxel_pixels", run.voxelPixels},
                      {"frames", frames_}};
  if (run.textureBytes) j["texture_bytes"] = *run.textureBytes;
  if (!run.refinements.empty()) {
    nlohmann::json r = nlohmann::json::array();
    for (const RunFigures::Refinement& x : run.refinements)
      r.push_back({{"level", x.level}, {"ms", 1e3 * x.seconds}});
    j["progressive"] = r;
  }
  return j;
}

}  // namespace octvol
