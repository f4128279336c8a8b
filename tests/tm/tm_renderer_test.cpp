// Texture mapping against the reference raycaster: the same samples, classified
// before interpolation instead of after. What is held here:
//   - unshaded TM within a PSNR bound of the reference on the hard views;
//   - tm and tm-brute draw the same image;
//   - no seams where a smooth field crosses many block faces, and the two things that
//     prevent them (bordered textures, the half-open ownership test) each matter;
//   - the texture budget changes what is uploaded, never the image;
//   - the image does not depend on the rasterizer's thread count.
#include "lib/tm/tm_renderer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstdio>
#include <cstring>
#include <random>

#include "format/error.h"
#include "format/reader.h"
#include "lib/build/builder.h"
#include "lib/image/metrics.h"
#include "lib/select/block_ratios.h"
#include "tests/memory_source.h"
#include "tests/scenes.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

// Soft blobs: smooth surfaces at every orientation, and empty space between.
std::vector<uint8_t> blobs(const glm::u32vec3& d, uint64_t seed) {
  return test::blobs(d, seed, {.slope = 1.2});
}

using test::describe;
using test::hardViews;
using test::identical;
using test::wave;

class TmRendererTest : public testing::Test {
 protected:
  void build(const std::vector<uint8_t>& voxels, const glm::u32vec3& d, const std::string& range,
             const std::string& ratios = "") {
    voxels_ = voxels;
    test::MemorySource src(voxels_, d, VoxelType::kUInt8);
    BuildOptions opt;
    if (!ratios.empty()) opt.ratios = BlockRatios::parse(ratios);
    opt.ranges = {parseRangeSpec(range)};
    opt.overwrite = true;
    path_ = dir_.file("tm.octv");
    buildOctreeVolume(src, path_, opt);
    file_ = format::OctvFile::open(path_);
  }
  TmSetup tmSetup(const std::string& preset, TmMethod m = TmMethod::kTemplate) const {
    TmSetup s;
    s.method = m;
    s.transferFunction = TransferFunction::preset(preset, 0, 255);
    s.threads = 2;
    return s;
  }
  RenderSetup referenceSetup(const std::string& preset) const {
    RenderSetup s;
    s.method = RcMethod::kReference;
    s.transferFunction = TransferFunction::preset(preset, 0, 255);
    return s;
  }

  test::TempDir dir_;
  std::vector<uint8_t> voxels_;
  std::string path_;
  std::unique_ptr<format::OctvFile> file_;
};

// Classifying before interpolating differs from classifying after wherever the
// transfer function bends inside a cell. For the translucent preset (piecewise
// linear, gentle) on these smooth blobs that costs about 40-46 dB at 8 bits; 36 dB
// leaves room for view-to-view variation, while a missing or doubled slice, a
// shifted texture or a lost block costs far more (a doubled slice at these opacities
// alone drops the PSNR below 30 dB).
constexpr double kMinPsnrUnshaded = 36.0;

// Post-classified TM against the reference, per channel: measured at most 1.9e-4
// (surface, shaded) over the hard views, 4.7e-5 unshaded; a wrong table entry, a
// half-texel shift or a doubled slice costs 1e-2 and more.
constexpr double kMaxPostClassifiedDifference = 1e-3;

TEST_F(TmRendererTest, UnshadedMatchesTheReferenceOnHardViews) {
  build(blobs({40, 44, 36}, 2), {40, 44, 36}, "vis=20:255");
  TmRenderer tm(*file_, tmSetup("translucent"));
  Renderer ref(*file_, referenceSetup("translucent"));
  for (const CameraSpec& c : hardViews(80)) {
    FrameOptions f;
    f.camera = c;
    f.shading = false;
    const Image a = tm.render(f), b = ref.render(f);
    const ImageDifference d = compareImages(a, b);
    EXPECT_GE(d.psnr, kMinPsnrUnshaded) << describe(c) << ": RMSE " << d.rmse;
  }
}

TEST_F(TmRendererTest, TemplatesAndBruteForceDrawTheSameImage) {
  build(blobs({40, 44, 36}, 3), {40, 44, 36}, "vis=20:255");
  TmRenderer tm(*file_, tmSetup("surface")), brute(*file_, tmSetup("surface", TmMethod::kBrute));
  for (const CameraSpec& c : hardViews(72)) {
    FrameOptions f;
    f.camera = c;
    const ImageDifference d = compareImages(tm.render(f), brute.render(f));
    // Polygons agree to ~1e-12 voxel; float texture coordinates may move a filter
    // weight by one rounding step.
    EXPECT_LE(d.maxAbs, 1e-4) << describe(c);
  }
}

TEST_F(TmRendererTest, ShadedStaysCloseToTheReference) {
  build(blobs({48, 40, 44}, 4), {48, 40, 44}, "vis=20:255");
  TmRenderer tm(*file_, tmSetup("translucent"));
  Renderer ref(*file_, referenceSetup("translucent"));
  FrameOptions f;
  f.camera.width = f.camera.height = 96;
  f.camera.azimuthDeg = 41;
  f.lighting.depthCue = 0.3f;
  f.earlyTermination = false;
  f.exactShading = true;  // the shader lights by the formula; so does the reference here
  const ImageDifference d = compareImages(tm.render(f), ref.render(f));
  // Shading the interpolated classified colour (TM) against classifying the
  // interpolated value (RC) adds the normal's filtering to the difference.
  EXPECT_GE(d.psnr, 32.0) << "RMSE " << d.rmse;
}

// Seams: where a block face crosses the image, a wrong border (clamped instead of
// the neighbour's voxels) or a slice drawn by both blocks shows as a line. The wave
// is cut into 8^3 blocks, so faces cross every part of the image. Its transfer
// function is linear in opacity with one colour, so classifying before or after
// interpolation agree and any deviation from the reference is the method's own: the
// largest per-pixel deviation is bounded, and the same bound fails with either
// safeguard removed.
TEST_F(TmRendererTest, NoSeamsAlongBlockFaces) {
  const glm::u32vec3 d{64, 48, 56};
  build(wave(d), d, "all=0:255", "8:1");
  const std::string tfText =
      "octvol-tf 1\ninterpolation linear\n0 0.9 0.7 0.4 0\n255 0.9 0.7 0.4 0.25\n";
  const std::string tfPath = dir_.file("wave.tf");
  test::writeFile(tfPath, tfText.data(), tfText.size());
  const TransferFunction tf = TransferFunction::load(tfPath);
  TmSetup s = tmSetup("ramp");
  s.transferFunction = tf;
  s.textureFormat = TextureFormat::kRgba16;  // the method's error, not 8-bit quantization
  RenderSetup r = referenceSetup("ramp");
  r.transferFunction = tf;
  Renderer ref(*file_, r);
  auto worst = [&](const TmSetup& setup) {
    TmRenderer tm(*file_, setup);
    double m = 0;
    for (const CameraSpec& c : hardViews(96)) {
      FrameOptions f;
      f.camera = c;
      f.shading = false;
      f.earlyTermination = false;  // the reference marches to the end, as TM does
      const Image ti = tm.render(f), ri = ref.render(f);
      const double md = compareImages(ti, ri).maxAbs;
      m = std::max(m, md);
    }
    return m;
  };
  ASSERT_GE(TmRenderer(*file_, s).setupStats().blocks, 8u * 6 * 7)
      << "the wave must cross many faces";
  // Measured 1e-4 (16-bit textures, float filter weights); clamped borders alone
  // give about 4.5e-3 on this smooth field, a sharper one more.
  constexpr double kBound = 1e-3;
  const double seamless = worst(s);
  EXPECT_LE(seamless, kBound);
  TmSetup noBorders = s;
  noBorders.borders = false;
  const double clamped = worst(noBorders);
  EXPECT_GT(clamped, 2 * kBound) << "without borders the faces should show";
  TmSetup noOwnership = s;
  noOwnership.ownership = false;
  const double doubled = worst(noOwnership);
  EXPECT_GT(doubled, 2 * kBound) << "slices on shared faces drawn twice should show";
  std::printf(
      "largest deviation from the reference: %.5f seamless, %.5f without borders, %.5f "
      "without the ownership test\n",
      seamless, clamped, doubled);
}

TEST_F(TmRendererTest, TextureBudgetChangesUploadsNotTheImage) {
  build(blobs({64, 64, 64}, 5), {64, 64, 64}, "vis=20:255");
  TmSetup unlimited = tmSetup("surface");
  TmSetup tight = unlimited;
  tight.textureMemory = 64 * 1024;
  TmRenderer a(*file_, unlimited), b(*file_, tight);
  FrameOptions f;
  f.camera.width = f.camera.height = 64;
  f.shading = false;
  TmFrameStats sa, sb;
  a.render(f, &sa);
  const Image first = a.render(f, &sa);  // second frame: everything resident
  EXPECT_EQ(sa.uploads, 0u);
  EXPECT_EQ(sa.evictions, 0u);
  EXPECT_EQ(sa.binds, sa.blocksDrawn);
  ASSERT_GT(a.textureBytes(), 4 * tight.textureMemory)
      << "the volume must not fit the tight budget";
  b.render(f, &sb);
  const Image second = b.render(f, &sb);
  EXPECT_GT(sb.evictions, 0u);
  EXPECT_GT(sb.uploads, 0u);
  EXPECT_LE(sb.residentBytes, tight.textureMemory);
  EXPECT_TRUE(identical(first, second));
}

TEST_F(TmRendererTest, SubvolumeAndHalfStepsFollowTheReference) {
  build(blobs({40, 40, 40}, 6), {40, 40, 40}, "vis=20:255");
  TmSetup s = tmSetup("translucent");
  s.subvolumeLo = glm::ivec3(5, 0, 8);
  s.subvolumeHi = glm::ivec3(33, 40, 30);
  RenderSetup r = referenceSetup("translucent");
  r.subvolumeLo = s.subvolumeLo;
  r.subvolumeHi = s.subvolumeHi;
  TmRenderer tm(*file_, s);
  Renderer ref(*file_, r);
  for (double step : {1.0, 0.5}) {
    FrameOptions f;
    f.camera.width = f.camera.height = 80;
    f.camera.step = step;
    f.shading = false;
    f.earlyTermination = false;
    const ImageDifference d = compareImages(tm.render(f), ref.render(f));
    EXPECT_GE(d.psnr, kMinPsnrUnshaded) << "step " << step;
  }
}

// Post-classification (TextureFormat::kValue): the shader interpolates the value and
// classifies it with the raycaster's own table and arithmetic, so TM draws the
// reference's image, on the steep surface preset as on the gentle translucent one,
// shaded or not. What is left is compositing order (back to front here, front to back
// there) in float, llvmpipe's filtering, and half-float gradients. The same views
// pre-classified miss the bound by far, so the bound tells the two apart. The two
// renderers draw in turn, each in its own GL context (a backend that drew in
// whichever context was made last failed this test).
TEST_F(TmRendererTest, PostClassifiedDrawsTheReferenceImage) {
  build(blobs({40, 44, 36}, 2), {40, 44, 36}, "vis=20:255");
  for (const char* preset : {"surface", "translucent"})
    for (bool shading : {false, true}) {
      TmSetup post = tmSetup(preset), pre = tmSetup(preset);
      post.textureFormat = TextureFormat::kValue;
      pre.textureFormat = TextureFormat::kRgba16;
      TmRenderer tmPost(*file_, post), tmPre(*file_, pre);
      Renderer ref(*file_, referenceSetup(preset));
      double worstPost = 0, worstPre = 0;
      for (const CameraSpec& c : hardViews(80)) {
        FrameOptions f;
        f.camera = c;
        f.shading = shading;
        f.earlyTermination = false;
        f.exactShading = true;  // the shader lights by the formula, not rc's normal table
        const Image truth = ref.render(f);
        const ImageDifference d = compareImages(tmPost.render(f), truth);
        EXPECT_LE(d.maxAbs, kMaxPostClassifiedDifference)
            << preset << (shading ? " shaded, " : " unshaded, ") << describe(c);
        worstPost = std::max(worstPost, d.maxAbs);
        worstPre = std::max(worstPre, compareImages(tmPre.render(f), truth).maxAbs);
      }
      std::printf("%s %s: largest deviation from the reference %.2e post-classified, %.2e pre\n",
                  preset, shading ? "shaded" : "unshaded", worstPost, worstPre);
      EXPECT_GT(worstPre, 10 * kMaxPostClassifiedDifference) << preset;
    }
}

// Value textures do not depend on the step or the transfer function's table: a new
// step changes the shader's table and re-uploads nothing (pre-classified textures
// are all re-classified and re-uploaded), and the image follows the new step.
TEST_F(TmRendererTest, PostClassifiedTexturesSurviveANewStep) {
  build(blobs({40, 40, 40}, 6), {40, 40, 40}, "vis=20:255");
  TmSetup post = tmSetup("surface"), pre = tmSetup("surface");
  post.textureFormat = TextureFormat::kValue;
  TmRenderer tmPost(*file_, post), tmPre(*file_, pre);
  Renderer ref(*file_, referenceSetup("surface"));
  FrameOptions f;
  f.camera.width = f.camera.height = 64;
  f.earlyTermination = false;
  f.exactShading = true;
  TmFrameStats st;
  tmPost.render(f, &st);
  tmPre.render(f);
  ASSERT_GT(st.uploads, 0u);
  f.camera.step = 0.5;
  const Image a = tmPost.render(f, &st);
  EXPECT_EQ(st.uploads, 0u);
  EXPECT_EQ(st.blocksClassified, 0u);
  EXPECT_LE(compareImages(a, ref.render(f)).maxAbs, kMaxPostClassifiedDifference);
  TmFrameStats preStats;
  tmPre.render(f, &preStats);
  EXPECT_GT(preStats.uploads, 0u);
  EXPECT_EQ(preStats.blocksClassified, preStats.blocksDrawn);
}

TEST_F(TmRendererTest, MipIsRefused) {
  build(blobs({24, 24, 24}, 7), {24, 24, 24}, "vis=20:255");
  TmRenderer tm(*file_, tmSetup("surface"));
  FrameOptions f;
  f.camera.width = f.camera.height = 16;
  f.mip = true;
  EXPECT_THROW(tm.render(f), UsageError);
}

// Perspective: texture mapping draws each block as one rectangle per sample depth and
// reads each fragment's sample from the raycaster's rays (lib/tm/eye_cover.h), so
// post-classified tm takes the reference's samples there too and meets the same bound
// as in a parallel view, on the hard views at two fields of view, the wider one with
// the eye inside the volume and an oblique clipping plane. tm covers each depth by its slab of the
// block, tm-brute by the whole footprint: the same fragments survive the shader, so the images are
// identical (a slab of no thickness, t / |w|max on both sides, fails this). Rectangles that miss
// the pixel at the corners' projected bound, or an ownership test half a voxel too wide (samples
// drawn by two blocks), break it by far more (measured: 0.9 and more).
TEST_F(TmRendererTest, PostClassifiedDrawsTheReferenceImageUnderPerspective) {
  build(blobs({40, 44, 36}, 2), {40, 44, 36}, "vis=20:255");
  for (const char* preset : {"surface", "translucent"}) {
    TmSetup post = tmSetup(preset);
    post.textureFormat = TextureFormat::kValue;
    TmRenderer tm(*file_, post), brute(*file_, [&] {
      TmSetup b = post;
      b.method = TmMethod::kBrute;
      return b;
    }());
    Renderer ref(*file_, referenceSetup(preset));
    double worst = 0;
    for (double fov : {35.0, 100.0})
      for (const CameraSpec& view : hardViews(64)) {
        FrameOptions f;
        f.camera = view;
        f.camera.fieldOfViewDeg = fov;
        f.earlyTermination = false;
        f.exactShading = true;
        if (fov > 90) f.clip = {{glm::dvec3(1, 2, -1), -3.0}};
        if (fov > 90) f.camera.eyeDistance = 0.6;  // inside the volume: a fly-through
        const Image a = tm.render(f), truth = ref.render(f);
        const ImageDifference d = compareImages(a, truth);
        EXPECT_LE(d.maxAbs, kMaxPostClassifiedDifference)
            << preset << " fov " << fov << ", " << describe(view);
        worst = std::max(worst, d.maxAbs);
        // The two covers keep the same fragments.
        EXPECT_TRUE(identical(a, brute.render(f))) << preset << " fov " << fov;
      }
    std::printf("%s perspective: largest deviation from the reference %.2e post-classified\n",
                preset, worst);
  }
}

// Pre-classified tm under perspective stays as close to the reference as it does in a
// parallel view of the same camera (classifying before interpolation is the only
// difference left): its PSNR may not drop more than 2 dB below the parallel one.
TEST_F(TmRendererTest, PreClassifiedPerspectiveIsAsCloseAsParallel) {
  build(blobs({40, 44, 36}, 2), {40, 44, 36}, "vis=20:255");
  TmRenderer tm(*file_, tmSetup("translucent"));
  Renderer ref(*file_, referenceSetup("translucent"));
  FrameOptions f;
  f.camera.width = f.camera.height = 80;
  f.shading = false;
  const double parallel = compareImages(tm.render(f), ref.render(f)).psnr;
  f.camera.fieldOfViewDeg = 60;
  const double perspective = compareImages(tm.render(f), ref.render(f)).psnr;
  EXPECT_GE(perspective, parallel - 2.0) << "parallel " << parallel << " dB";
  std::printf("pre-classified tm against the reference: %.1f dB parallel, %.1f perspective\n",
              parallel, perspective);
  EXPECT_GE(perspective, kMinPsnrUnshaded);
}

// Counting a frame's blocks for a progress display changes no pixel; the count
// reaches its total: the blocks classified (the first frame's) and the blocks drawn.
TEST_F(TmRendererTest, CountingProgressChangesNothingAndReachesTheTotal) {
  build(blobs({40, 40, 40}, 8), {40, 40, 40}, "vis=20:255");
  TmRenderer counted(*file_, tmSetup("surface")), plain(*file_, tmSetup("surface"));
  FrameOptions f;
  f.camera.width = f.camera.height = 64;
  WorkCounter work;
  TmFrameStats st;
  Image a, b;
  counted.render(f, a, &st, &work);
  plain.render(f, b);
  EXPECT_TRUE(identical(a, b));
  EXPECT_GT(st.blocksDrawn, 0u);
  EXPECT_EQ(work.total(), st.blocksClassified + st.blocksDrawn);
  EXPECT_EQ(work.done(), work.total());
  f.camera.azimuthDeg += 20;  // textures made: only drawing is left to count
  counted.render(f, a, &st, &work);
  plain.render(f, b);
  EXPECT_TRUE(identical(a, b));
  EXPECT_EQ(st.blocksClassified, 0u);
  EXPECT_EQ(work.total(), st.blocksDrawn);
  EXPECT_EQ(work.done(), work.total());
}

}  // namespace
}  // namespace octvol
