#include "octrender/frame_report.h"

#include <cmath>
#include <cstdio>

namespace octvol::tools {

using ull = unsigned long long;

nlohmann::json frameJson(const FrameStats& st) {
  return {{"wall_ms", 1e3 * st.wallSeconds},
          {"template_ms", 1e3 * st.templateSeconds},
          {"projection_cpu_ms", 1e3 * st.projectionSeconds},
          {"sampling_cpu_ms", 1e3 * st.samplingSeconds},
          {"blocks_projected", st.blocksProjected},
          {"blocks_skipped_opaque", st.blocksSkipped},
          {"samples", st.samples},
          {"template_bytes", st.templateBytes},
          {"threads", st.threads},
          {"prefetch_ms", 1e3 * st.prefetchSeconds},
          {"load_cpu_ms", 1e3 * st.loadCpuSeconds},
          {"bricks_loaded", st.bricksLoaded},
          {"bricks_evicted", st.bricksEvicted},
          {"gradient_tiles", st.gradientTiles},
          {"bricks_decompressed", st.bricksDecompressed},
          {"bytes_decompressed", st.bytesDecompressed},
          {"cache_resident_bytes", st.residentBytes}};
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
          {"bricks_loaded", st.bricksLoaded},
          {"bricks_evicted", st.bricksEvicted},
          {"bricks_decompressed", st.bricksDecompressed},
          {"bytes_decompressed", st.bytesDecompressed},
          {"cache_resident_bytes", st.cacheResidentBytes},
          {"blocks_classified", st.blocksClassified}};
}

void printFrame(int f, const FrameStats& st) {
  std::printf(
      "frame %d: %.2f ms wall; template %.2f ms, projection %.2f ms, sampling %.2f ms (CPU, "
      "%d threads); %llu block-tiles projected, %llu skipped opaque; %llu samples; bricks: "
      "%llu loaded (prefetch %.2f ms), %llu evicted, %llu gradient tiles made, %.1f MiB resident\n",
      f, 1e3 * st.wallSeconds, 1e3 * st.templateSeconds, 1e3 * st.projectionSeconds,
      1e3 * st.samplingSeconds, st.threads, ull(st.blocksProjected), ull(st.blocksSkipped),
      ull(st.samples), ull(st.bricksLoaded), 1e3 * st.prefetchSeconds, ull(st.bricksEvicted),
      ull(st.gradientTiles), double(st.residentBytes) / 1048576.0);
}

void printFrame(int f, const TmFrameStats& st) {
  std::printf(
      "frame %d: %.2f ms wall; template %.3f ms, pasting %.2f ms, binding and blending %.2f "
      "ms, upload %.2f ms, classification %.2f ms, readback %.2f ms; %llu blocks, %llu "
      "polygons; %llu binds, %llu uploads, %llu evictions, %.1f MiB resident\n",
      f, 1e3 * st.wallSeconds, 1e3 * st.templateSeconds, 1e3 * st.pastingSeconds,
      1e3 * st.bindBlendSeconds, 1e3 * st.uploadSeconds, 1e3 * st.classifySeconds,
      1e3 * st.readbackSeconds, ull(st.blocksDrawn), ull(st.polygons), ull(st.binds),
      ull(st.uploads), ull(st.evictions), double(st.residentBytes) / 1048576.0);
}

void reportDifference(nlohmann::json& record, const std::string& prefix, int frame,
                      const std::string& what, const ImageDifference& d, bool print) {
  record[prefix + "_rmse"] = d.rmse;
  record[prefix + "_psnr_db"] = std::isfinite(d.psnr) ? d.psnr : 999.0;
  record[prefix + "_ssim"] = d.ssim;
  record[prefix + "_max_abs"] = d.maxAbs;
  if (print)
    std::printf(
        "frame %d against %s: RMSE %.5f, PSNR %.2f dB, SSIM %.4f, largest difference %.4f\n", frame,
        what.c_str(), d.rmse, d.psnr, d.ssim, d.maxAbs);
}

}  // namespace octvol::tools
