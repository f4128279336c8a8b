// Label maps: two regions with ids 1 and 3 side by side render in their own colours
// only, never in the colour of id 2 that a trilinear blend of their ids passes
// through, at every view; the raycasting paths agree on them; the flags are checked.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "format/error.h"
#include "lib/build/builder.h"
#include "lib/build/export.h"
#include "lib/rc/renderer.h"
#include "lib/render/real_values.h"
#include "lib/render/render_args.h"
#include "lib/shade/label_classifier.h"
#include "lib/tm/tm_renderer.h"
#include "tests/memory_source.h"
#include "tests/scenes.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

const char* kTable = R"(# id name r g b
1 left_ball 255 0 0
2 between 0 0 255
3 right_ball 0 255 0
)";

class LabelMap : public testing::Test {
 protected:
  void SetUp() override {
    const glm::u32vec3 d(36, 28, 26);
    std::vector<uint8_t> v(size_t(d.x) * d.y * d.z, 0);
    for (uint32_t z = 0; z < d.z; ++z)
      for (uint32_t y = 0; y < d.y; ++y)
        for (uint32_t x = 0; x < d.x; ++x) {
          const glm::dvec3 p(x, y, z);
          uint8_t& c = v[(size_t(z) * d.y + y) * d.x + x];
          if (glm::length(p - glm::dvec3(12, 14, 13)) < 8) c = 1;
          if (glm::length(p - glm::dvec3(24, 13, 12)) < 8) c = 3;  // overlaps 1: they touch
        }
    test::MemorySource source(v, d, VoxelType::kUInt8);
    BuildOptions opt;
    opt.brickLog2 = 3;
    const std::string path = dir_.file("labels.octv");
    buildOctreeVolume(source, path, opt);
    file_ = format::OctvFile::open(path);
    test::writeFile(dir_.file("t.txt"), kTable, std::strlen(kTable));
    table_ = ColorTable::load(dir_.file("t.txt"));
  }
  RenderSetup setup(RcMethod m) const {
    RenderSetup s;
    s.method = m;
    s.labels = table_;
    s.transferFunction = LabelClassifier::support(table_);
    return s;
  }
  test::TempDir dir_;
  std::unique_ptr<format::OctvFile> file_;
  ColorTable table_;
};

// Premultiplied pixels of an opaque red or green region, lit: (x + s, s, s) or
// (s, x + s, s) times coverage, with s the white highlight. Blue never exceeds the
// smaller of red and green; unlit, it is 0.
int bluePixels(const Image& img) {
  int n = 0;
  for (uint32_t y = 0; y < img.height(); ++y)
    for (uint32_t x = 0; x < img.width(); ++x) {
      const float* p = img.pixel(x, y);
      if (p[2] > std::min(p[0], p[1]) + 1e-5f) ++n;
    }
  return n;
}

TEST_F(LabelMap, NoColourAppearsBetweenTwoLabelsAtAnyView) {
  Renderer rc(*file_, setup(RcMethod::kTemplate));
  for (const bool shading : {false, true})
    for (const CameraSpec& c : test::hardViews(48, 8)) {
      FrameOptions f;
      f.camera = c;
      f.shading = shading;
      const Image img = rc.render(f);
      EXPECT_EQ(bluePixels(img), 0) << test::describe(c) << (shading ? " lit" : " unlit");
      bool red = false, green = false;
      for (uint32_t y = 0; y < img.height(); ++y)
        for (uint32_t x = 0; x < img.width(); ++x) {
          const float* p = img.pixel(x, y);
          if (!shading && p[3] > 0) {
            // One opaque sample per pixel: exactly the label's colour.
            EXPECT_TRUE((p[0] == 1 && p[1] == 0) || (p[0] == 0 && p[1] == 1))
                << x << "," << y << " " << test::describe(c);
          }
          red |= p[0] > 0.5f && p[1] < 0.1f;
          green |= p[1] > 0.5f && p[0] < 0.1f;
        }
      EXPECT_TRUE(red && green) << "both labels in view: " << test::describe(c);
    }
}

// Why it matters: the same ids through a transfer function (trilinear values) show
// id 2's blue along the border of 1 and 3.
TEST_F(LabelMap, TrilinearIdsWouldShowTheColourBetween) {
  RenderSetup s;
  s.transferFunction =
      TransferFunction({{0.5, 1, 0, 0, 0}, {1, 1, 0, 0, 1}, {2, 0, 0, 1, 1}, {3, 0, 1, 0, 1}},
                       TfInterpolation::kLinear);
  Renderer rc(*file_, s);
  FrameOptions f;
  f.camera.width = f.camera.height = 64;
  f.camera.direction = glm::dvec3(0, 0, -1);
  f.camera.up = glm::dvec3(0, 1, 0);
  f.shading = false;
  EXPECT_GT(bluePixels(rc.render(f)), 10);
}

// Texture mapping reads label colours nearest-texel: no blue there either, and unlit,
// no pixel mixes red and green (linear filtering would blend them to yellow where
// the regions meet).
TEST_F(LabelMap, TextureMappingShowsNoColourBetweenEither) {
  TmSetup s;
  s.labels = table_;
  s.transferFunction = LabelClassifier::support(table_);
  TmRenderer tm(*file_, s);
  for (const bool shading : {false, true})
    for (const CameraSpec& c : test::hardViews(40)) {
      FrameOptions f;
      f.camera = c;
      f.shading = shading;
      const Image img = tm.render(f);
      EXPECT_EQ(bluePixels(img), 0) << test::describe(c) << (shading ? " lit" : " unlit");
      EXPECT_GT(test::maxDifference(img, Image(40, 40)), 0.5f) << "drew nothing?";
      int mixed = 0;
      for (uint32_t y = 0; !shading && y < img.height(); ++y)
        for (uint32_t x = 0; x < img.width(); ++x)
          if (std::min(img.pixel(x, y)[0], img.pixel(x, y)[1]) > 1e-3f) ++mixed;
      EXPECT_EQ(mixed, 0) << test::describe(c);
    }
}

TEST_F(LabelMap, ThePathsAgree) {
  Renderer rc(*file_, setup(RcMethod::kTemplate));
  Renderer brute(*file_, setup(RcMethod::kBrute));
  Renderer ref(*file_, setup(RcMethod::kReference));
  for (const CameraSpec& c : test::hardViews(40, 4)) {
    FrameOptions f;
    f.camera = c;
    const Image a = rc.render(f);
    EXPECT_TRUE(test::identical(a, brute.render(f))) << test::describe(c);
    EXPECT_LE(test::maxDifference(a, ref.render(f)), 1.0f / 255.0f) << test::describe(c);
  }
}

// A selection per label: octbuild --range right=3:3 stores the blocks of label 3, and a
// table that shows label 3 alone draws from it (the support is [2.5, 3.5], which the
// integer selection 3:3 covers), with fewer blocks than the whole map's selection and
// the same image, bit for bit, on every path. A table showing 1 and 3 is not drawn
// from it. (The selection rule: lib/blocks/block_order.cpp, selectionCovers.)
TEST_F(LabelMap, ATableShowingOneLabelDrawsFromThatLabelsSelection) {
  const glm::u32vec3 d = file_->dims();
  std::vector<uint8_t> v(size_t(d.x) * d.y * d.z);
  readVoxels(*file_, glm::u32vec3(0), d, v.data());
  test::MemorySource source(v, d, VoxelType::kUInt8);
  BuildOptions opt;
  opt.brickLog2 = 3;
  opt.labels = true;
  opt.ranges = {parseRangeSpec("all=1:3"), parseRangeSpec("right=3:3")};
  buildOctreeVolume(source, dir_.file("per_label.octv"), opt);
  const auto perLabel = format::OctvFile::open(dir_.file("per_label.octv"));
  const char* kRightOnly = "3 right_ball 0 255 0\n";
  test::writeFile(dir_.file("right.txt"), kRightOnly, std::strlen(kRightOnly));
  const ColorTable right = ColorTable::load(dir_.file("right.txt"));
  auto setupFor = [&](RcMethod m, const ColorTable& t, const std::string& selection) {
    RenderSetup s;
    s.method = m;
    s.labels = t;
    s.transferFunction = LabelClassifier::support(t);
    s.selection = selection;
    return s;
  };
  Renderer chosen(*perLabel, setupFor(RcMethod::kTemplate, right, ""));
  EXPECT_NE(chosen.setupStats().selectionNote.find("selection right"), std::string::npos)
      << chosen.setupStats().selectionNote;
  Renderer whole(*perLabel, setupFor(RcMethod::kTemplate, right, "all"));
  EXPECT_LT(chosen.setupStats().blocks, whole.setupStats().blocks);
  Renderer brute(*perLabel, setupFor(RcMethod::kBrute, right, ""));
  Renderer ref(*perLabel, setupFor(RcMethod::kReference, right, ""));
  for (const CameraSpec& c : test::hardViews(40, 2)) {
    FrameOptions f;
    f.camera = c;
    const Image a = chosen.render(f);
    EXPECT_TRUE(test::identical(a, whole.render(f))) << test::describe(c);
    EXPECT_TRUE(test::identical(a, brute.render(f))) << test::describe(c);
    EXPECT_LE(test::maxDifference(a, ref.render(f)), 1.0f / 255.0f) << test::describe(c);
  }
  Renderer both(*perLabel, setupFor(RcMethod::kTemplate, table_, ""));
  EXPECT_NE(both.setupStats().selectionNote.find("selection all"), std::string::npos)
      << both.setupStats().selectionNote;
}

TEST_F(LabelMap, FlagsAreChecked) {
  RenderArgs a;
  a.file = "x.octv";
  a.output = "x.png";
  a.labels = true;
  EXPECT_NO_THROW(optionsFromArgs(a));
  a.mip = true;
  EXPECT_THROW(optionsFromArgs(a), UsageError);
  a.mip = false;
  a.method = "tm";
  EXPECT_NO_THROW(optionsFromArgs(a));
  a.textureFormat = "value";
  EXPECT_THROW(optionsFromArgs(a), UsageError);
  a.textureFormat = "rgba8";
  a.method = "rc";
  a.preset = "bone";
  EXPECT_THROW(optionsFromArgs(a), UsageError);
  a.preset.clear();
  RenderOptions o = optionsFromArgs(a);
  // Without --lut: a generated palette over the file's ids.
  const ColorTable generated = labelColours(o, *file_);
  EXPECT_NE(generated.find(1), nullptr);
  EXPECT_NE(generated.find(3), nullptr);
  o.lut = dir_.file("t.txt");
  EXPECT_EQ(labelColours(o, *file_).find(2)->b, 255);
}

}  // namespace
}  // namespace octvol
