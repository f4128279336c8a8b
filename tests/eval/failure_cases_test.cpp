// Where the methods fail: rc, rc-brute, tm and tm-brute against the whole-volume
// reference raycaster on the inputs each is most likely to get wrong. One test per
// case; each asserts the method's stated guarantee and records what it measured as
// test properties, which --gtest_output=json:FILE writes into the test's entry:
//   <method>_max_abs, <method>_psnr_db   worst over the case's views, against the
//                                        reference ("inf" dB: identical images)
//   <method>_bound                       what was held
//   verdict                              "holds", or "fails: <why>"
// and prints one summary line per method.
//
// The guarantees held (the bounds of tests/rc/renderer_test.cpp and
// tests/tm/tm_renderer_test.cpp, with their reasoning):
//   rc        bit-identical to rc-brute (same samples, same code, same order), and
//             within 1/255 per channel of the reference (which lacks only the
//             transparent-cell skip and block-level early termination, neither of
//             which changes a pixel beyond float rounding);
//   rc-brute  within 1/255 of the reference;
//   tm        within 1e-4 of tm-brute (polygons agree to ~1e-12 voxel; float texture
//             coordinates may move a filter weight by a rounding step); against the
//             reference, within 1e-3 where classifying before interpolating equals
//             classifying after: one colour, opacity linear over every value present,
//             16-bit textures, step 1, no early termination (TM has none): measured
//             4e-6 to 1.2e-4, while switching off TmSetup::borders costs 4e-3 to 0.9
//             and TmSetup::ownership (samples on shared faces drawn twice) 0.08 to 1;
//             elsewhere a looser bound that says why;
//   tm-brute  the same bounds as tm against the reference.
// RC frames are shaded with early termination (the raycasters' defaults); TM frames
// and their reference are unshaded unless said otherwise, without early termination.
#include <gtest/gtest.h>

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <glm/common.hpp>
#include <glm/geometric.hpp>
#include <limits>
#include <map>
#include <memory>
#include <random>
#include <span>
#include <string>
#include <vector>

#include "format/brick_codec.h"
#include "format/reader.h"
#include "lib/blocks/block_order.h"
#include "lib/build/builder.h"
#include "lib/image/metrics.h"
#include "lib/rc/renderer.h"
#include "lib/select/block_ratios.h"
#include "lib/tm/tm_renderer.h"
#include "lib/tm/zplane_template.h"
#include "tests/memory_source.h"
#include "tests/scenes.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

constexpr double kInf = std::numeric_limits<double>::infinity();
constexpr double kRcBound = 1.0 / 255.0;
constexpr double kTmVsBruteBound = 1e-4;
constexpr double kTmExactBound = 1e-3;
// At a step s other than 1 the alpha correction 1 - (1 - a)^s bends (convex for
// s < 1), so classifying voxels and then interpolating overestimates opacity by up
// to f''(a) da^2 / 8 per sample (da: the opacity change across a cell, 0.08 on the
// steepest blobs here: 3e-4 a sample, of one sign along a ray). Measured 1.5e-3 on
// blobs at step 0.5 and 2.3e-3 on the anisotropic volume (2.5 voxels deep per step);
// a missing border or a doubled slice still costs more (4e-3 to 1).
constexpr double kTmOtherStepBound = 4e-3;
// tm_renderer_test.cpp's bound for the translucent preset on smooth data (measured
// 40-46 dB there; a doubled slice alone drops below 30 dB).
constexpr double kTmTranslucentPsnr = 36.0;

// ---- volumes ----------------------------------------------------------------

size_t at(const glm::u32vec3& d, uint32_t x, uint32_t y, uint32_t z) {
  return x + size_t(d.x) * (y + size_t(d.y) * z);
}

// Soft blobs, peaking at `top`, and empty space between: surfaces at every angle.
std::vector<uint8_t> blobs(const glm::u32vec3& d, uint64_t seed, double top = 255) {
  return test::blobs(d, seed, {.top = top});
}

using test::describe;
using test::identical;
using test::wave;

// 12^2 + 16^2 + 21^2 = 29^2: the view's pixel is exactly 29 / 58 = 0.5 voxel at zoom 1
// on a 58-pixel image, and for axis-aligned views every grid quantity is a multiple
// of 1/8, so block corners, faces and samples meet the grid exactly where intended.
// Even x and y put the volume centre (where k = 0) at half-integers, odd z at an
// integer: samples land exactly on block faces along x and y, and half-way between
// grid planes along z.
const glm::u32vec3 kExactDims{12, 16, 21};
constexpr uint32_t kExactImage = 58;

// ---- transfer functions -----------------------------------------------------

// One colour, opacity linear from 0 at lo to 0.25 at hi: classification commutes with
// trilinear interpolation for values in [lo, hi] at step 1 (the alpha correction
// 1 - (1 - a)^step is the identity there), so TM's only difference from the
// reference vanishes.
TransferFunction linearTf(double lo, double hi) {
  return TransferFunction(
      {TfPoint{lo, 0.9f, 0.7f, 0.4f, 0.0f}, TfPoint{hi, 0.9f, 0.7f, 0.4f, 0.25f}},
      TfInterpolation::kLinear);
}

// ---- views ------------------------------------------------------------------

CameraSpec view(const glm::dvec3& direction, uint32_t size, double zoom = 1,
                glm::dvec2 pan = {0, 0}, double step = 1) {
  CameraSpec c;
  c.width = c.height = size;
  c.direction = direction;
  c.up = std::abs(glm::normalize(direction).z) > 0.9 ? glm::dvec3(0, 1, 0) : glm::dvec3(0, 0, 1);
  c.zoom = zoom;
  c.pan = pan;
  c.step = step;
  return c;
}

std::vector<CameraSpec> axisViews(uint32_t size, double zoom = 1, glm::dvec2 pan = {0, 0},
                                  double step = 1) {
  std::vector<CameraSpec> v;
  for (int axis = 0; axis < 3; ++axis)
    for (double sign : {1.0, -1.0}) {
      glm::dvec3 d(0);
      d[axis] = sign;
      v.push_back(view(d, size, zoom, pan, step));
    }
  return v;
}

// ---- measuring --------------------------------------------------------------

std::string number(double v) {
  if (std::isinf(v)) return v > 0 ? "inf" : "-inf";
  char s[32];
  std::snprintf(s, sizeof s, "%.6g", v);
  return s;
}

size_t nonFinite(const Image& a) {
  return size_t(
      std::count_if(a.data().begin(), a.data().end(), [](float v) { return !std::isfinite(v); }));
}

float peak(const Image& a) {
  float m = 0;
  for (float v : a.data()) m = std::max(m, std::abs(v));
  return m;
}

// One method's worst frame of a case. A NaN or Inf pixel counts as an infinite error
// (compareImages' maximum would skip it).
struct Worst {
  double maxAbs = 0, psnr = kInf;
  std::string boundText;
  size_t nonFiniteValues = 0;
  ImageDifference add(const Image& a, const Image& reference) {
    ImageDifference d = compareImages(a, reference);
    const size_t bad = nonFinite(a);
    nonFiniteValues += bad;
    if (bad > 0) d.maxAbs = kInf, d.psnr = -kInf;
    maxAbs = std::max(maxAbs, d.maxAbs);
    psnr = std::min(psnr, d.psnr);
    return d;
  }
};

// What one pass renders, and what it holds each method to.
struct Plan {
  bool rc = true;           // render rc and rc-brute
  TransferFunction rcTf;    // shaded, early termination on
  std::string rcSelection;  // empty: chosen by the support
  TransferFunction tmTf;    // unshaded unless tmShading, no early termination
  std::string tmSelection;
  bool tmShading = false;
  TextureFormat tmFormat = TextureFormat::kRgba16;
  std::string tmSuffix;             // names "tm<suffix>", "tm-brute<suffix>"
  double tmMaxAbs = kTmExactBound;  // against the reference at step 1; kInf: not held
  double tmMinPsnr = -kInf;         // against the reference
  bool expectEmpty = false;         // every image (reference included) all zero
};

class FailureCases : public testing::Test {
 protected:
  template <class T>
  void build(const std::vector<T>& voxels, const glm::u32vec3& d, VoxelType type,
             const std::vector<std::string>& ranges, const std::string& ratios = "",
             NanPolicy nan = NanPolicy::kReject) {
    test::MemorySource src(voxels, d, type);
    BuildOptions opt;
    for (const std::string& r : ranges) opt.ranges.push_back(parseRangeSpec(r));
    if (!ratios.empty()) opt.ratios = BlockRatios::parse(ratios);
    opt.nan = nan;
    opt.overwrite = true;
    file_.reset();
    path_ = dir_.file("case.octv");
    buildOctreeVolume(src, path_, opt);
    file_ = format::OctvFile::open(path_);
  }

  // The header's spacing, rewritten with its checksum.
  void patchSpacing(const glm::dvec3& s) {
    file_.reset();
    test::setSpacing(path_, s);
    file_ = format::OctvFile::open(path_);
  }

  std::vector<format::BlockRecord> blocksFor(const TransferFunction& tf,
                                             const std::string& selection = "") const {
    return chooseSelection(*file_, selection, tf.supportLo(), tf.supportHi()).blocks;
  }

  Worst& method(const std::string& name) {
    for (auto& [n, w] : worst_)
      if (n == name) return w;
    worst_.push_back({name, Worst{}});
    return worst_.back().second;
  }

  void fail(const std::string& why) { failures_.push_back(why); }

  // Renders every view with every method of `plan` and checks each frame against its
  // bound; what failed is collected for finish().
  void measure(const std::vector<CameraSpec>& views, const Plan& plan) {
    std::unique_ptr<Renderer> rc, rcBrute, rcRef;
    if (plan.rc) {
      RenderSetup s;
      s.transferFunction = plan.rcTf;
      s.selection = plan.rcSelection;
      s.method = RcMethod::kTemplate;
      rc = std::make_unique<Renderer>(*file_, s);
      s.method = RcMethod::kBrute;
      rcBrute = std::make_unique<Renderer>(*file_, s);
      s.method = RcMethod::kReference;
      rcRef = std::make_unique<Renderer>(*file_, s);
      blocks_ = std::max<uint64_t>(blocks_, rc->setupStats().blocks);
    }
    TmSetup ts;
    ts.transferFunction = plan.tmTf;
    ts.selection = plan.tmSelection;
    ts.textureFormat = plan.tmFormat;
    ts.threads = 2;
    TmRenderer tm(*file_, ts);
    ts.method = TmMethod::kBrute;
    TmRenderer tmBrute(*file_, ts);
    RenderSetup rs;
    rs.method = RcMethod::kReference;
    rs.transferFunction = plan.tmTf;
    Renderer tmRef(*file_, rs);
    blocks_ = std::max<uint64_t>(blocks_, tm.setupStats().blocks);

    const std::string tmName = "tm" + plan.tmSuffix, tmBruteName = "tm-brute" + plan.tmSuffix;
    // The exact bound holds at step 1 only (see kTmOtherStepBound).
    auto tmMaxAbs = [&](const CameraSpec& c) {
      return c.step == 1 || plan.tmMaxAbs != kTmExactBound ? plan.tmMaxAbs : kTmOtherStepBound;
    };
    const std::string tmBoundText =
        (plan.tmMaxAbs < kInf ? "max-abs <= " + number(plan.tmMaxAbs) : std::string()) +
        (plan.tmMaxAbs == kTmExactBound ? " (" + number(kTmOtherStepBound) + " at step != 1)"
                                        : std::string()) +
        (plan.tmMinPsnr > -kInf ? (plan.tmMaxAbs < kInf ? ", " : "") + std::string("PSNR >= ") +
                                      number(plan.tmMinPsnr) + " dB"
                                : std::string());
    for (const CameraSpec& c : views) {
      const std::string where = describe(c);
      ++views_;
      auto checkEmpty = [&](const std::string& name, const Image& a) {
        if (plan.expectEmpty && peak(a) != 0.0f)
          fail(name + " draws something (" + number(peak(a)) + ") at " + where);
      };
      if (plan.rc) {
        FrameOptions f;
        f.camera = c;
        const Image ref = rcRef->render(f), a = rc->render(f), b = rcBrute->render(f);
        checkEmpty("reference", ref);
        checkEmpty("rc", a);
        checkEmpty("rc-brute", b);
        if (!identical(a, b)) fail("rc differs from rc-brute at " + where);
        for (auto [name, image] : {std::pair{"rc", &a}, std::pair{"rc-brute", &b}}) {
          Worst& w = method(name);
          w.boundText = "max-abs <= 1/255";
          const ImageDifference d = w.add(*image, ref);
          if (!(d.maxAbs <= kRcBound))
            fail(std::string(name) + " max-abs " + number(d.maxAbs) + " > 1/255 at " + where);
        }
      }
      FrameOptions f;
      f.camera = c;
      f.shading = plan.tmShading;
      f.earlyTermination = false;  // TM composites every slice; so must the reference
      f.exactShading = true;       // and lights by the formula, not rc's normal table
      const Image ref = tmRef.render(f), a = tm.render(f), b = tmBrute.render(f);
      checkEmpty("reference", ref);
      checkEmpty(tmName, a);
      checkEmpty(tmBruteName, b);
      const double between = nonFinite(a) + nonFinite(b) > 0 ? kInf : compareImages(a, b).maxAbs;
      tmVsBrute_ = std::max(tmVsBrute_, between);
      if (!(between <= kTmVsBruteBound))
        fail(tmName + " vs " + tmBruteName + " max-abs " + number(between) + " > 1e-4 at " + where);
      for (auto [name, image] : {std::pair{tmName, &a}, std::pair{tmBruteName, &b}}) {
        Worst& w = method(name);
        w.boundText = tmBoundText;
        const ImageDifference d = w.add(*image, ref);
        if (!(d.maxAbs <= tmMaxAbs(c)))
          fail(name + " max-abs " + number(d.maxAbs) + " > " + number(tmMaxAbs(c)) + " at " +
               where);
        if (!(d.psnr >= plan.tmMinPsnr))
          fail(name + " PSNR " + number(d.psnr) + " dB < " + number(plan.tmMinPsnr) + " at " +
               where);
      }
    }
  }

  // Records the properties, prints one line per method, and asserts that every bound
  // held. `inherent`, when given, is a failure the bounds were loosened for (the
  // verdict then says "fails: <inherent>" while the test passes).
  void finish(const std::string& inherent = "") {
    const std::string test = testing::UnitTest::GetInstance()->current_test_info()->name();
    for (const auto& [name, w] : worst_) {
      RecordProperty(name + "_max_abs", number(w.maxAbs));
      RecordProperty(name + "_psnr_db", number(w.psnr));
      RecordProperty(name + "_bound", w.boundText);
      std::printf(
          "[%s] %-22s max-abs %-11s PSNR %-8s dB  (bound: %s)%s\n", test.c_str(), name.c_str(),
          number(w.maxAbs).c_str(), number(w.psnr).c_str(), w.boundText.c_str(),
          w.nonFiniteValues ? (" " + std::to_string(w.nonFiniteValues) + " NaN/Inf values").c_str()
                            : "");
    }
    RecordProperty("tm_vs_tm-brute_max_abs", number(tmVsBrute_));
    RecordProperty("frames", views_);
    RecordProperty("blocks", int(blocks_));
    std::string verdict = "holds";
    if (!failures_.empty())
      verdict =
          "fails: " + failures_.front() +
          (failures_.size() > 1 ? " (and " + std::to_string(failures_.size() - 1) + " more)" : "");
    else if (!inherent.empty())
      verdict = "fails: " + inherent;
    RecordProperty("verdict", verdict);
    std::printf("[%s] verdict: %s\n", test.c_str(), verdict.c_str());
    std::string all;
    for (const std::string& f : failures_) all += "\n  " + f;
    ASSERT_TRUE(failures_.empty()) << failures_.size() << " bound(s) exceeded:" << all;
  }

  test::TempDir dir_;
  std::string path_;
  std::unique_ptr<format::OctvFile> file_;
  std::vector<std::pair<std::string, Worst>> worst_;
  std::vector<std::string> failures_;
  double tmVsBrute_ = 0;
  int views_ = 0;
  uint64_t blocks_ = 0;
};

// The usual plan: rc with the surface preset, tm with the linear transfer function
// over [0, 255] (held to 1e-3), on uint8 data. Files carry "vis=40:255" for rc and
// "all=0:255" for tm's support.
Plan standardPlan() {
  Plan p;
  p.rcTf = TransferFunction::preset("surface", 0, 255);
  p.tmTf = linearTf(0, 255);
  return p;
}
const std::vector<std::string> kStandardRanges = {"vis=40:255", "all=0:255"};

// `pre`'s tm pass again with value textures (classification in the shader, as rc
// classifies), named "tm<suffix>-post" and held to the exact bound.
Plan postClassified(Plan pre) {
  pre.tmFormat = TextureFormat::kValue;
  pre.tmSuffix += "-post";
  pre.tmMaxAbs = kTmExactBound;
  pre.tmMinPsnr = -kInf;
  return pre;
}

// ---- geometry probes --------------------------------------------------------

// How block corners meet the grid: a component of the unrounded displacement (the
// value placeBlock rounds) exactly half-way between integers, or exactly on one.
struct Placements {
  int halfWay = 0, onGrid = 0;
};
Placements placements(const ViewGrid& g, std::span<const format::BlockRecord> blocks) {
  Placements p;
  for (const format::BlockRecord& b : blocks) {
    const glm::dvec3 u = g.gridFromVolume * (glm::dvec3(b.x, b.y, b.z) - 0.5 - g.baseD);
    bool half = false, on = false;
    for (int ax = 0; ax < 3; ++ax) {
      const double f = u[ax] - std::floor(u[ax]);
      half = half || std::abs(f - 0.5) < 1e-9;
      on = on || std::min(f, 1 - f) < 1e-9;
    }
    p.halfWay += half;
    p.onGrid += on;
  }
  return p;
}

// Rays that run inside a block-face plane: an axis the ray does not move along, on
// which its origin sits exactly on a face of the block grid (faces at multiples of
// `blockSize`, less 0.5), inside the volume.
int grazingRays(const ViewGrid& g, const glm::u32vec3& dims, int blockSize) {
  int n = 0;
  for (uint32_t j = 0; j < g.height; ++j)
    for (uint32_t i = 0; i < g.width; ++i) {
      const glm::vec3 o = g.rayOrigin(int32_t(i), int32_t(j));
      for (int ax = 0; ax < 3; ++ax) {
        if (g.ez[ax] != 0.0f) continue;
        const float face = o[ax] + 0.5f;
        if (face >= 0 && face < float(dims[ax]) && std::fmod(face, float(blockSize)) == 0.0f) {
          ++n;
          break;
        }
      }
    }
  return n;
}

// Polygon cuts of one block by plane: area and centroid in grid (x, y), for the
// polygons that have area and do not graze a face of the grown box (those lie in
// the margin, outside the half-open box the fragment shader keeps, and exist for
// one method or the other as rounding puts the face on either side of the plane).
struct Cut {
  double area = 0;
  glm::dvec2 centroid{0};
};
std::map<int32_t, Cut> cuts(const TmPolygons& p, double edge) {
  std::map<int32_t, Cut> out;
  for (const TmPolygon& poly : p.polygons) {
    const TmVertex* v = &p.vertices[poly.first];
    bool grazes = false;
    for (int ax = 0; ax < 3 && !grazes; ++ax)
      for (double side : {0.0, edge}) {
        bool flat = true;
        for (uint32_t i = 0; i < poly.count; ++i)
          flat = flat && std::abs(v[i].local[ax] - side) < 1e-6;
        grazes = grazes || flat;
      }
    if (grazes) continue;
    double area2 = 0;
    glm::dvec2 c(0);
    for (uint32_t i = 0; i < poly.count; ++i) {
      const glm::dvec2 a(v[i].grid), b(v[(i + 1) % poly.count].grid);
      const double cross = a.x * b.y - b.x * a.y;
      area2 += cross;
      c += (a + b) * cross;
    }
    if (std::abs(area2) < 2e-9) continue;
    out[poly.plane] = {std::abs(0.5 * area2), c / (3.0 * area2)};
  }
  return out;
}

// "" when pasted and intersected polygons of a block at `bottom` agree (every cut of
// area > 1e-6 pixel^2 on both sides, area and centroid within 1e-6), else why not.
std::string comparePolygons(const TmTemplate& t, const glm::dvec3& bottom) {
  TmPolygons pasted, cut;
  t.paste(bottom, pasted);
  intersectPlanes(t.shape(), bottom, cut);
  const auto a = cuts(pasted, t.shape().edge()), b = cuts(cut, t.shape().edge());
  for (int pass = 0; pass < 2; ++pass)
    for (const auto& [plane, x] : pass ? b : a) {
      const auto& other = pass ? a : b;
      const auto it = other.find(plane);
      if (it == other.end()) {
        if (x.area > 1e-6)
          return "plane " + std::to_string(plane) + " only " + (pass ? "intersected" : "pasted");
        continue;
      }
      if (std::abs(x.area - it->second.area) > 1e-6 * std::max(1.0, x.area) ||
          glm::length(x.centroid - it->second.centroid) > 1e-6)
        return "plane " + std::to_string(plane) + ": area " + number(x.area) + " vs " +
               number(it->second.area);
    }
  return "";
}

// ---- the cases --------------------------------------------------------------

// 1. View directions with zero components: rays parallel to four of a block's faces,
// a ray/box slab test with zero divisors, a template of squares with one subtemplate.
TEST_F(FailureCases, AxisAlignedViews) {
  const glm::u32vec3 d{40, 44, 36};
  build(blobs(d, 1), d, VoxelType::kUInt8, kStandardRanges);
  std::vector<CameraSpec> views = axisViews(80);
  for (const CameraSpec& c : axisViews(80, 1, {0, 0}, 0.5)) views.push_back(c);
  measure(views, standardPlan());
  finish();
}

// 2. Directions a hair off an axis: the rays cross a face plane once over the whole
// volume, the template's k intervals grow long and thin, and subtemplate ends crowd
// together (q_i within 1e-5 of each other). On the exact volume with pixel centres
// exactly on the face planes (pan 0.5), where a ray a hair off crosses a face
// somewhere along the volume.
TEST_F(FailureCases, HairOffAxisViews) {
  build(wave(kExactDims), kExactDims, VoxelType::kUInt8, kStandardRanges, "4:1");
  std::vector<CameraSpec> views;
  for (double eps : {1e-7, 1e-6, 1e-5})
    for (glm::dvec2 pan : {glm::dvec2(0.5, 0.5), glm::dvec2(0, 0)}) {
      views.push_back(view({1, eps, 0}, kExactImage, 1, pan));
      views.push_back(view({-eps, -1, eps}, kExactImage, 1, pan));
      views.push_back(view({eps, 0, -1}, kExactImage, 1, pan));
    }
  measure(views, standardPlan());
  finish();
}

// 3. Block corners exactly half-way between grid points: placeBlock rounds a tie, and
// the template's extended block must hold the block at offset exactly +-0.5 (in
// pixels and in steps). With the exact volume and no pan, every block corner sits at
// x.5 in i and j for axis-aligned views, and at x.5 in k along z (odd depth); at
// steps 1, 0.5 and 2, samples fall exactly on the faces along x and y.
TEST_F(FailureCases, HalfCellBlockOffsets) {
  build(wave(kExactDims), kExactDims, VoxelType::kUInt8, kStandardRanges, "4:1");
  std::vector<CameraSpec> views;
  for (double zoom : {1.0, 2.0})
    for (double step : {1.0, 0.5, 2.0})
      for (const CameraSpec& c : axisViews(kExactImage, zoom, {0, 0}, step)) views.push_back(c);
  // The geometry really is the case: count the ties.
  const auto blocks = blocksFor(standardPlan().rcTf);
  int halfWay = 0, onGrid = 0, tiedViews = 0;
  for (const CameraSpec& c : views) {
    const Placements p = placements(makeViewGrid(c, kExactDims, glm::dvec3(1)), blocks);
    halfWay += p.halfWay, onGrid += p.onGrid;
    tiedViews += p.halfWay == int(blocks.size());
  }
  RecordProperty("blocks_with_half_offsets", halfWay);
  RecordProperty("blocks_with_integer_offsets", onGrid);
  EXPECT_EQ(tiedViews, int(views.size())) << "every block of every view should tie somewhere";
  measure(views, standardPlan());
  finish();
}

// 4. Rays running inside block-face planes: axis-aligned views whose pixel centres lie
// exactly on the planes x = o - 0.5 (pan 0.5 on the exact volume), so the half-open
// box test decides, ray by ray, which of two blocks holds every sample of the ray.
// Includes the planes at the volume's low faces (inside the clip box) and high faces
// (outside it).
TEST_F(FailureCases, RaysInsideBlockFaces) {
  build(wave(kExactDims), kExactDims, VoxelType::kUInt8, kStandardRanges, "4:1");
  std::vector<CameraSpec> views;
  for (double zoom : {1.0, 2.0})
    for (double step : {1.0, 0.5})
      for (const CameraSpec& c : axisViews(kExactImage, zoom, {0.5, 0.5}, step)) views.push_back(c);
  int grazing = 0, grazingViews = 0;
  for (const CameraSpec& c : views) {
    const int n = grazingRays(makeViewGrid(c, kExactDims, glm::dvec3(1)), kExactDims, 4);
    grazing += n;
    grazingViews += n > 0;
  }
  RecordProperty("rays_inside_face_planes", grazing);
  EXPECT_EQ(grazingViews, int(views.size())) << "every view should have rays inside faces";
  measure(views, standardPlan());
  finish();
}

// 5. TM subtemplate switch points. On a 45-degree diagonal two or three corners tie
// in grid z, so subintervals vanish; at step 1/sqrt(2) along an xy diagonal of the
// exact volume every block's offset q equals the subinterval end 1 - 2 margin (its +x
// corner lies on a plane), up to the float rounding of the grid's base (~5e-7), and
// exactly when a pan of 28.5 pixels puts the volume centre on pixel column 0 (base
// then has no irrational part), so paste picks a subtemplate at its very end. Held:
// pasted and intersected polygons agree for every block at its own q and with q moved
// exactly onto, and one ulp either side of, every subinterval end; tm agrees with
// tm-brute and the reference in the image.
TEST_F(FailureCases, SubtemplateSwitchPoints) {
  build(wave(kExactDims), kExactDims, VoxelType::kUInt8, kStandardRanges, "8:0.5,4:1");
  const double diagonalStep = 1 / std::sqrt(2.0);
  std::vector<CameraSpec> views = {
      view({1, 1, 0}, kExactImage, 1, {0, 0}, diagonalStep),
      view({1, 1, 0}, kExactImage, 1, {28.5, 0}, diagonalStep),
      view({1, -1, 0}, kExactImage, 1, {28.5, 0.5}, diagonalStep),
      view({1, -1, 0}, kExactImage, 1, {0, 0}, diagonalStep),
      view({-1, -1, 0}, kExactImage, 1, {0.5, 0.5}, diagonalStep),
      view({0, 1, 1}, kExactImage, 1, {0, 0}, diagonalStep),
      view({1, 1, 1}, kExactImage, 1, {0, 0}, 1 / std::sqrt(3.0)),
      view({1, -1, 1}, kExactImage),
      view({1, 1, 0}, kExactImage),
      view({-1, 0, 1}, kExactImage, 2),
  };
  // Samples on the view plane through the centre (not a third of a step past it), so
  // that these views put block bottoms exactly on the switch points.
  for (CameraSpec& c : views) c.depthPhase = 0;
  const auto blocks = blocksFor(standardPlan().tmTf);
  int atSwitch = 0, nearSwitch = 0, compared = 0;
  std::vector<std::string> polygonFailures;
  for (const CameraSpec& c : views) {
    const ViewGrid g = makeViewGrid(c, kExactDims, glm::dvec3(1));
    const double margin = tmMargin(g);
    std::map<int, std::unique_ptr<TmTemplate>> templates;
    for (const format::BlockRecord& b : blocks) {
      auto& t = templates[b.log2Size];
      if (!t) t = std::make_unique<TmTemplate>(TmBlockShape(g, b.log2Size, margin));
      const glm::dvec3 bottom = t->shape().place(b);
      const double k = std::floor(bottom.z), q = bottom.z - k;
      for (const auto& sub : t->subtemplates()) {
        const double apart = std::min(std::abs(q - sub.qLo), 1 - std::abs(q - sub.qLo));
        atSwitch += apart == 0;
        nearSwitch += apart < 1e-5;
      }
      std::vector<double> offsets = {q};
      for (const auto& sub : t->subtemplates())
        for (double s : {sub.qLo, std::nextafter(sub.qLo, 0.0), std::nextafter(sub.qLo, 1.0)})
          if (s >= 0 && s < 1) offsets.push_back(s);
      for (double s : offsets) {
        const std::string why = comparePolygons(*t, {bottom.x, bottom.y, k + s});
        ++compared;
        if (!why.empty() && polygonFailures.size() < 5)
          polygonFailures.push_back(describe(c) + " block " + std::to_string(b.x) + "," +
                                    std::to_string(b.y) + "," + std::to_string(b.z) + " q " +
                                    number(s) + ": " + why);
      }
    }
  }
  RecordProperty("blocks_at_switch_points", atSwitch);
  RecordProperty("blocks_within_1e-5_of_switch_points", nearSwitch);
  RecordProperty("polygon_comparisons", compared);
  for (const std::string& f : polygonFailures) fail("tm polygons: " + f);
  EXPECT_GE(atSwitch, 2 * int(blocks.size())) << "the panned diagonals should put q on q_i";
  EXPECT_GE(nearSwitch, 5 * int(blocks.size())) << "the diagonals should put q near q_i";
  measure(views, standardPlan());
  finish();
}

// 6. One-voxel-thin structures: a plane (x = 16, the first voxel of a block, so its
// cells straddle a face) and a line along z (x = 27, y = 24) through several blocks,
// value 200 in empty space. rc's blocks are small and sparse here; the selection
// rule must give them the plane's neighbours. tm with the linear function is held to
// 1e-3 (its samples, polygons and ownership are right here). With the translucent
// preset tm fails its smooth-data bound, inherently: a one-voxel structure is all
// edge, and the preset bends inside every cell around it: classifying the voxels
// (200: alpha 0.22 in its colour; 0: clear) and interpolating gives alpha 0.11
// half-way, where the reference classifies the interpolated 100 (alpha 0.065, a
// darker colour). Measured 18.8 dB (36 dB on smooth blobs); held to 15 dB. Geometric
// errors on top (a sample drawn twice: 18.1 dB here) show against the linear bound.
// Post-classified tm (value textures) classifies the interpolated value, as the
// reference does, and is held to the linear bound with the translucent preset
// (measured 8.6e-6).
TEST_F(FailureCases, OneVoxelThinStructures) {
  const glm::u32vec3 d{40, 40, 40};
  std::vector<uint8_t> v(size_t(d.x) * d.y * d.z, 0);
  for (uint32_t z = 0; z < d.z; ++z) {
    for (uint32_t y = 0; y < d.y; ++y) v[at(d, 16, y, z)] = 200;
    v[at(d, 27, 24, z)] = 200;
  }
  build(v, d, VoxelType::kUInt8, {"vis=20:255", "all=0:255"}, "8:0.6,4:1");
  const std::vector<CameraSpec> views = {
      view({1, 0, 0}, 80),           view({0, 1, 0}, 80),       view({0, 0, -1}, 80),
      view({1, 1e-6, 0}, 80),        view({0.3, 0.9, 0.2}, 80), view({-0.7, 0.2, 0.5}, 80),
      view({0.2, -0.4, 0.9}, 80, 2), view({1, 1, 1}, 80, 1.5),
  };
  measure(views, standardPlan());
  Plan translucent;
  translucent.rc = false;
  translucent.tmTf = TransferFunction::preset("translucent", 0, 255);
  translucent.tmFormat = TextureFormat::kRgba8;
  translucent.tmSuffix = "-translucent";
  translucent.tmMaxAbs = kInf;
  translucent.tmMinPsnr = 15;
  measure(views, translucent);
  // What is ours to fix: classify after interpolating, as rc does (value textures).
  measure(views, postClassified(translucent));
  finish("tm with the translucent preset: PSNR " + number(method("tm-translucent").psnr) +
         " dB against the reference (36 dB on smooth data): classification before "
         "interpolation on one-voxel structures; post-classified tm (--texture-format value) "
         "holds at max-abs " +
         number(method("tm-translucent-post").maxAbs) +
         ", as do rc, rc-brute and tm with a linear transfer function");
}

// 7. Zoom x8 (a block spans hundreds of pixels: large templates, few blocks per tile)
// and x1/8 (a block is a pixel or less: everything is rim).
TEST_F(FailureCases, ZoomEightAndOneEighth) {
  const glm::u32vec3 d{40, 44, 36};
  build(blobs(d, 7), d, VoxelType::kUInt8, kStandardRanges);
  std::vector<CameraSpec> views;
  for (double zoom : {8.0, 0.125}) {
    views.push_back(view({0.3, 0.5, 0.8}, 64, zoom));
    views.push_back(view({-0.6, 0.2, 0.4}, 64, zoom));
    views.push_back(view({1, 0, 0}, 64, zoom, {3.5, -7}));
    views.push_back(view({0, 0, 1}, 64, zoom));
  }
  measure(views, standardPlan());
  finish();
}

// 8. Non-cubic volumes: 130x6x40 (blocks clipped to a 6-voxel slab, a root far larger
// than the data), on a non-square image, then the same file with anisotropic spacing
// 0.8 x 1.0 x 2.5 patched into the header (the grid is then sheared per axis and the
// step is in the smallest spacing).
TEST_F(FailureCases, NonCubicAndAnisotropic) {
  const glm::u32vec3 d{130, 6, 40};
  build(blobs(d, 8), d, VoxelType::kUInt8, kStandardRanges);
  std::vector<CameraSpec> views = {view({1, 0, 0}, 64), view({0, 1, 0}, 96), view({0, 0, -1}, 96),
                                   view({0.3, 0.9, 0.3}, 96), view({-0.5, 0.2, -0.8}, 80, 1.5)};
  views[1].height = 40;  // non-square
  views[3].width = 72;
  measure(views, standardPlan());
  patchSpacing({0.8, 1.0, 2.5});
  for (CameraSpec& c : views) c.step = c.step == 1 ? 0.5 : 1;
  measure(views, standardPlan());
  finish();
}

// 9. An empty selection: a stored range holding no voxel ("none" above the data's
// maximum of 180), picked by a transfer function inside it and by name, and a volume
// of nothing but background (no brick stored). Every image must be empty, with no
// crash.
TEST_F(FailureCases, EmptySelection) {
  const glm::u32vec3 d{32, 36, 28};
  build(blobs(d, 9, 180), d, VoxelType::kUInt8, {"vis=40:255", "none=200:255"});
  ASSERT_EQ(blocksFor(linearTf(200, 255)).size(), 0u) << "the range should hold no voxel";
  Plan p;
  p.rcTf = TransferFunction::preset("surface", 200, 255);
  p.tmTf = linearTf(200, 255);
  p.expectEmpty = true;
  const std::vector<CameraSpec> views = {view({1, 0, 0}, 48), view({0.3, -0.8, 0.5}, 48)};
  measure(views, p);
  p.rcSelection = p.tmSelection = "none";  // the same, by name
  measure(views, p);
  const std::vector<uint8_t> nothing(size_t(d.x) * d.y * d.z, 0);
  build(nothing, d, VoxelType::kUInt8, {});
  p = Plan();
  p.rcTf = TransferFunction::preset("surface", 0, 255);
  p.tmTf = linearTf(1, 255);
  p.expectEmpty = true;
  measure(views, p);
  finish();
}

// 10. A full selection: a range holding every voxel, so blocks tile the whole volume
// (checked voxel by voxel) and every face of every block lies inside the data.
TEST_F(FailureCases, FullSelection) {
  const glm::u32vec3 d{36, 40, 44};
  build(blobs(d, 10), d, VoxelType::kUInt8, {"all=0:255"}, "16:0.5,8:0.6,4:1");
  std::vector<uint8_t> cover(size_t(d.x) * d.y * d.z, 0);
  const auto blocks = blocksFor(linearTf(0, 255));
  for (const format::BlockRecord& b : blocks) {
    const uint32_t s = 1u << b.log2Size;
    for (uint32_t z = b.z; z < std::min(b.z + s, d.z); ++z)
      for (uint32_t y = b.y; y < std::min(b.y + s, d.y); ++y)
        for (uint32_t x = b.x; x < std::min(b.x + s, d.x); ++x) ++cover[at(d, x, y, z)];
  }
  ASSERT_TRUE(std::all_of(cover.begin(), cover.end(), [](uint8_t c) { return c == 1; }))
      << "the blocks should tile the volume";
  RecordProperty("selection_blocks", int(blocks.size()));
  Plan p = standardPlan();
  p.rcTf = TransferFunction::preset("ramp", 0, 255);
  std::vector<CameraSpec> views = {
      view({1, 0, 0}, 72),  view({0, -1, 0}, 72),          view({1, 1, 0}, 72),
      view({1, -1, 1}, 72), view({0.42, -0.71, 0.33}, 72), view({-0.2, -0.9, -0.4}, 72, 1.6)};
  measure(views, p);
  p.rcTf = TransferFunction::preset("surface", 0, 255);  // picks "all" too: it covers
  measure(views, p);
  finish();
}

// 11. Float volumes holding NaN and Inf (built with --nan empty). What they mean:
// NaN is empty for every range; +-Inf lies outside every transfer function's support
// (control points are finite and the function is zero beyond them), so an Inf voxel
// is invisible, and so is any sample interpolated from a NaN or Inf corner (the blend
// is NaN or +-Inf, which classifies as transparent). A voxel next to one has no
// usable gradient; the renderers must still give finite pixels, shaded or not.
// tm classifies voxels before interpolating: a NaN/Inf texel is transparent black and
// its finite neighbours blend into it, where rc sees nothing within one voxel of it,
// so tm's bound against the reference is a PSNR one: these holes touch few pixels,
// measured 38.4 dB (shaded) and 39.2 dB (unshaded), held to 34 dB; post-classified tm
// (value textures) discards the samples rc discards and is held to 1e-3 (measured
// 8.3e-5, shaded). Before the fix in
// lib/shade/gradient.cpp, rc and the reference crashed (a NaN gradient indexed the
// shininess table) and shaded tm gave NaN pixels.
TEST_F(FailureCases, NanAndInfVoxels) {
  const glm::u32vec3 d{36, 32, 40};
  const std::vector<uint8_t> bytes = blobs(d, 11);
  std::vector<float> v(bytes.size());
  for (size_t i = 0; i < v.size(); ++i) v[i] = float(bytes[i]) / 255.0f;
  std::mt19937_64 rng(11);
  const float nan = std::numeric_limits<float>::quiet_NaN(),
              inf = std::numeric_limits<float>::infinity();
  int inside = 0;
  for (int n = 0; n < 120; ++n) {
    const size_t i = size_t(rng() % v.size());
    inside += v[i] > 0.3f;
    v[i] = n % 3 == 0 ? nan : n % 3 == 1 ? inf : -inf;
  }
  for (uint32_t z = 0; z < d.z; ++z) v[at(d, 15, 16, z)] = nan;  // a NaN line on a block face
  ASSERT_GT(inside, 5) << "some NaN/Inf voxels should sit inside the blobs";
  build(v, d, VoxelType::kFloat32, {"vis=0.1:1", "all=0:1"}, "", NanPolicy::kEmpty);
  // What the header says the values span (octrender scales presets to it).
  RecordProperty("stored_value_min", number(file_->header().valueMin));
  RecordProperty("stored_value_max", number(file_->header().valueMax));
  Plan p;
  p.rcTf = TransferFunction::preset("surface", 0, 1);
  p.tmTf = linearTf(0, 1);
  p.tmMaxAbs = kInf;
  p.tmMinPsnr = 34;
  const std::vector<CameraSpec> views = {view({1, 0, 0}, 72), view({0, 0, 1}, 72),
                                         view({0.3, -0.8, 0.5}, 72), view({-0.6, 0.5, -0.4}, 72)};
  measure(views, p);
  Plan shaded;  // tm's gradients are filtered textures: NaN there would spread
  shaded.rc = false;
  shaded.tmTf = TransferFunction::preset("translucent", 0, 1);
  shaded.tmShading = true;
  shaded.tmFormat = TextureFormat::kRgba8;
  shaded.tmSuffix = "-shaded";
  shaded.tmMaxAbs = kInf;
  shaded.tmMinPsnr = 34;
  measure(views, shaded);
  // Post-classified, a sample next to a NaN or Inf is transparent exactly where rc's is.
  measure(views, postClassified(shaded));
  finish();
}

// 12. Transfer functions whose support leaves the stored values (0..200; stored range
// 40:255): partly below the minimum and above the maximum (no stored selection
// covers it: blocks are derived from the min/max nodes), wholly above the maximum or
// below the minimum (the derived selection is empty: so must the image be), and
// partly above with a bend inside the data.
TEST_F(FailureCases, SupportOutsideStoredValues) {
  const glm::u32vec3 d{40, 36, 44};
  build(blobs(d, 12, 200), d, VoxelType::kUInt8, {"vis=40:255"});
  const std::vector<CameraSpec> views = {view({0, 1, 0}, 64), view({0.4, -0.7, 0.3}, 64),
                                         view({-0.3, -0.2, 0.9}, 64, 1.4)};
  // Beyond both ends: linear over every value present, so tm is held to 1e-3.
  Plan p;
  p.rcTf = TransferFunction::preset("surface", -100, 400);
  p.tmTf = linearTf(-100, 400);
  EXPECT_TRUE(chooseSelection(*file_, "", -100, 400).derived);
  measure(views, p);
  // Wholly above the maximum, and wholly below the minimum: nothing to draw.
  for (glm::dvec2 range : {glm::dvec2(250, 500), glm::dvec2(-300, -1)}) {
    Plan empty;
    empty.rcTf = TransferFunction::preset("surface", range.x, range.y);
    empty.tmTf = linearTf(range.x, range.y);
    empty.expectEmpty = true;
    EXPECT_EQ(blocksFor(empty.tmTf).size(), 0u);
    measure(views, empty);
  }
  // Partly above, starting inside the data: opacity bends at 100, where pre- and
  // post-classification differ; held to the translucent preset's PSNR bound.
  Plan bend;
  bend.rcTf = TransferFunction::preset("ramp", 100, 400);
  bend.tmTf = linearTf(100, 400);
  bend.tmSuffix = "-bend";
  bend.tmMaxAbs = kInf;
  bend.tmMinPsnr = kTmTranslucentPsnr;
  measure(views, bend);
  finish();
}

}  // namespace
}  // namespace octvol
