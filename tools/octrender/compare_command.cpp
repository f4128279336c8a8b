// octrender compare: read two images, print their differences.
#include "octrender/compare_command.h"

#include <cmath>
#include <cstdio>
#include <nlohmann/json.hpp>

#include "format/error.h"
#include "lib/image/image.h"
#include "lib/image/metrics.h"

namespace octvol::tools {

namespace {

constexpr double kThreshold = 1.0 / 255.0;  // one 8-bit step

std::string sizeOf(const Image& image) {
  return std::to_string(image.width()) + "x" + std::to_string(image.height());
}

}  // namespace

CLI::App* addCompareCommand(CLI::App& app, CompareArgs& args) {
  CLI::App* cmd = app.add_subcommand(
      "compare",
      "Compare two images of the same size (PNG, TIFF, EXR, PGM: any format OpenImageIO\n"
      "reads) as premultiplied RGBA floats: RMSE, PSNR, SSIM (luminance), the largest\n"
      "difference and the share of pixels differing by more than 1/255.");
  cmd->add_option("a", args.a, "first image")->required();
  cmd->add_option("b", args.b, "second image (e.g. the ground truth)")->required();
  cmd->add_flag("--json", args.json, "print the same as one JSON object");
  cmd->add_flag("--rgb", args.rgb, "ignore alpha (RMSE, PSNR, largest difference, share over)");
  return cmd;
}

int runCompare(const CompareArgs& args) {
  const Image a = readImage(args.a);
  const Image b = readImage(args.b);
  if (a.width() != b.width() || a.height() != b.height())
    throw UsageError("cannot compare " + args.a + " (" + sizeOf(a) + ") with " + args.b + " (" +
                     sizeOf(b) + "): the sizes differ");
  const ImageDifference d = compareImages(a, b, kThreshold, !args.rgb);
  const double psnr = std::isfinite(d.psnr) ? d.psnr : 999.0;  // JSON has no infinity
  if (args.json) {
    const nlohmann::json j = {{"a", args.a},
                              {"b", args.b},
                              {"width", a.width()},
                              {"height", a.height()},
                              {"channels", args.rgb ? "rgb" : "rgba"},
                              {"rmse", d.rmse},
                              {"psnr_db", psnr},
                              {"ssim", d.ssim},
                              {"max_abs", d.maxAbs},
                              {"fraction_over", d.fractionOver},
                              {"threshold", kThreshold}};
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("%s vs %s (%s, %s)\n", args.a.c_str(), args.b.c_str(), sizeOf(a).c_str(),
              args.rgb ? "RGB" : "RGBA");
  std::printf("RMSE        %.6f\n", d.rmse);
  if (std::isfinite(d.psnr))
    std::printf("PSNR        %.2f dB\n", d.psnr);
  else
    std::printf("PSNR        inf dB (identical)\n");
  std::printf("SSIM        %.5f\n", d.ssim);
  std::printf("max abs     %.6f\n", d.maxAbs);
  std::printf("over 1/255  %.3f%% of pixels\n", 100.0 * d.fractionOver);
  return 0;
}

}  // namespace octvol::tools
