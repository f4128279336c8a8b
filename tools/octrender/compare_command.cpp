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
  ImageChannels ca, cb;
  const Image a = readImage(args.a, ca);
  const Image b = readImage(args.b, cb);
  if (a.width() != b.width() || a.height() != b.height())
    throw UsageError("cannot compare " + args.a + " (" + sizeOf(a) + ") with " + args.b + " (" +
                     sizeOf(b) + "): the sizes differ");
  const ImageDifference d = compareImages(a, b, kThreshold, !args.rgb);
  if (args.json) {
    const nlohmann::json j = {{"a", args.a},
                              {"b", args.b},
                              {"width", a.width()},
                              {"height", a.height()},
                              {"channels", args.rgb ? "rgb" : "rgba"},
                              {"a_channels", ca.words},
                              {"b_channels", cb.words},
                              {"identical", d.identical()},
                              {"nonfinite_pixels_a", d.nonFiniteA},
                              {"nonfinite_pixels_b", d.nonFiniteB},
                              {"rmse", d.rmse},  // NaN (none compared) is written as null
                              {"psnr_db", reportedPsnr(d.psnr)},
                              {"ssim", d.ssim},
                              {"max_abs", d.maxAbs},
                              {"fraction_over", d.fractionOver},
                              {"threshold", kThreshold}};
    std::printf("%s\n", j.dump(2).c_str());
    return 0;
  }
  std::printf("%s vs %s (%s, %s)\n", args.a.c_str(), args.b.c_str(), sizeOf(a).c_str(),
              args.rgb ? "RGB" : "RGBA");
  if (ca.words != cb.words || ca.words.rfind("RGB, straight", 0) != 0) {
    std::printf("channels    a: %s\n", ca.words.c_str());
    std::printf("            b: %s\n", cb.words.c_str());
  }
  if (d.nonFiniteA || d.nonFiniteB)
    std::printf("NaN or Inf  %llu pixels of a, %llu of b: not compared, never identical\n",
                static_cast<unsigned long long>(d.nonFiniteA),
                static_cast<unsigned long long>(d.nonFiniteB));
  if (std::isnan(d.rmse)) {
    std::printf("no pixel is a number in both images: nothing to compare\n");
    return 0;
  }
  std::printf("RMSE        %.6f\n", d.rmse);
  if (std::isfinite(d.psnr))
    std::printf("PSNR        %.2f dB\n", d.psnr);
  else if (d.identical())
    std::printf("PSNR        inf dB (identical)\n");
  else
    std::printf("PSNR        inf dB over the pixels that are numbers in both (not identical)\n");
  if (!std::isnan(d.ssim)) std::printf("SSIM        %.5f\n", d.ssim);
  std::printf("max abs     %.6f\n", d.maxAbs);
  std::printf("over 1/255  %.3f%% of pixels\n", 100.0 * d.fractionOver);
  return 0;
}

}  // namespace octvol::tools
