// RcTemplate, placeBlock, boxFootprint and intersectRay against brute force. On
// random views (direction, up, roll, zoom, pan, step, image size, anisotropic
// spacing) and random blocks (4..32 voxels at aligned origins, clipped to the volume
// or to a subvolume), each pixel gets, by every path the renderer can take
// (renderer.cpp's `keep`), exactly the samples k whose positions lie in the block's
// half-open box, found by testing every k in [kNear, kFar]. Two blocks sharing a
// face never take the same sample, and the blocks of an octree level (or of a random
// octree cut) tile every ray through the volume with no gap and no repeat (Open
// VKL's interval iterator tests). Then intersectRay's edge cases, on hand-made grids
// whose rays and samples lie exactly on faces, edges and corners.
#include "lib/rc/rc_template.h"

#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <functional>
#include <glm/geometric.hpp>
#include <glm/matrix.hpp>
#include <memory>
#include <optional>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "format/error.h"
#include "tests/scenes.h"

namespace octvol {
namespace {

// ---- views and blocks ----------------------------------------------------------

struct View {
  CameraSpec camera;
  glm::u32vec3 dims{0};
  glm::dvec3 spacing{1};
};

std::string describe(const View& v) {
  std::ostringstream s;
  s << test::describe(v.camera) << " up (" << v.camera.up.x << "," << v.camera.up.y << ","
    << v.camera.up.z << ") roll " << v.camera.rollDeg << ", dims " << v.dims.x << "x" << v.dims.y
    << "x" << v.dims.z << " spacing (" << v.spacing.x << "," << v.spacing.y << "," << v.spacing.z
    << ")";
  return s.str();
}

glm::dvec3 upFor(const glm::dvec3& d) {
  return std::abs(glm::normalize(d).z) > 0.9 ? glm::dvec3(0, 1, 0) : glm::dvec3(0, 0, 1);
}

// FailureCases' exact volume: a bounding sphere of diameter 29 voxels over 58 pixels
// makes a pixel 0.5 voxel at zoom 1, so on axis-aligned views ray origins (pan 0.5)
// and samples (steps 1 and 0.5) fall exactly on block faces, and block corners sit
// exactly half-way between grid points (placeBlock's rounding ties).
std::vector<View> exactViews() {
  std::vector<View> views;
  auto add = [&](glm::dvec3 d, double zoom, glm::dvec2 pan, double step) {
    View v;
    v.dims = {12, 16, 21};
    v.camera.width = v.camera.height = 58;
    v.camera.direction = d;
    v.camera.up = upFor(d);
    v.camera.zoom = zoom;
    v.camera.pan = pan;
    v.camera.step = step;
    views.push_back(v);
  };
  for (int axis = 0; axis < 3; ++axis)
    for (double sign : {1.0, -1.0})
      for (double zoom : {1.0, 2.0})
        for (glm::dvec2 pan : {glm::dvec2(0), glm::dvec2(0.5)})
          for (double step : {1.0, 0.5}) {
            glm::dvec3 d(0);
            d[axis] = sign;
            add(d, zoom, pan, step);
          }
  for (glm::dvec2 pan : {glm::dvec2(0), glm::dvec2(0.5)}) {
    add({1, 1e-7, 0}, 1, pan, 1);
    add({-1e-6, -1, 1e-6}, 1, pan, 1);
    add({1e-5, 0, -1}, 1, pan, 0.5);
  }
  add({1, 1, 0}, 1, {0, 0}, 1 / std::sqrt(2.0));
  add({1, -1, 1}, 1, {0.5, 0.5}, 1 / std::sqrt(3.0));
  add({0, 1, 1}, 2, {0, 0}, 1);
  return views;
}

class Random {
 public:
  explicit Random(uint64_t seed) : rng_(seed) {}
  double uniform(double a, double b) { return std::uniform_real_distribution<double>(a, b)(rng_); }
  int pick(int n) { return std::uniform_int_distribution<int>(0, n - 1)(rng_); }  // 0..n-1
  double normal() { return std::normal_distribution<double>(0, 1)(rng_); }
  glm::dvec3 direction() {
    const glm::dvec3 d(normal(), normal(), normal());
    return glm::length(d) < 1e-3 ? glm::dvec3(1, 0, 0) : d;
  }

 private:
  std::mt19937_64 rng_;
};

// A random view of a random volume of 6..64 voxels a side, half of them anisotropic;
// a quarter of the directions along an axis or a hair off one.
View randomView(Random& r) {
  View v;
  for (int a = 0; a < 3; ++a) v.dims[a] = uint32_t(6 + r.pick(59));
  if (r.pick(2))
    for (int a = 0; a < 3; ++a) v.spacing[a] = std::exp(r.uniform(std::log(0.5), std::log(2.0)));
  CameraSpec& c = v.camera;
  c.width = uint32_t(4 + r.pick(45));
  c.height = uint32_t(4 + r.pick(45));
  glm::dvec3 d = r.direction();
  if (r.pick(4) == 0) {
    const int axis = r.pick(3);
    d = glm::dvec3(0);
    d[axis] = r.pick(2) ? 1 : -1;
    if (r.pick(2)) d[(axis + 1 + r.pick(2)) % 3] = r.pick(2) ? 1e-6 : -1e-7;
  }
  c.direction = d;
  do {
    c.up = r.pick(2) ? glm::dvec3(0, 0, 1) : r.direction();
  } while (glm::length(glm::cross(glm::normalize(d), glm::normalize(c.up))) < 0.05);
  c.rollDeg = r.pick(2) ? r.uniform(-180, 180) : 0;
  c.zoom = std::exp(r.uniform(std::log(0.25), std::log(4.0)));
  switch (r.pick(3)) {
    case 0:
      c.pan = {0, 0};
      break;
    case 1:
      c.pan = {0.5, 0.5};
      break;
    default:
      c.pan = {r.uniform(-0.5, 0.5) * c.width, r.uniform(-0.5, 0.5) * c.height};
  }
  const double steps[] = {1, 0.5, 2};
  c.step = r.pick(4) < 3 ? steps[r.pick(3)] : r.uniform(0.4, 2.5);
  return v;
}

std::vector<View> views(int randomViews, uint64_t seed) {
  std::vector<View> v = exactViews();
  Random r(seed);
  for (int n = 0; n < randomViews; ++n) v.push_back(randomView(r));
  return v;
}

ViewGrid gridOf(const View& v) { return makeViewGrid(v.camera, v.dims, v.spacing); }

format::BlockRecord block(uint32_t x, uint32_t y, uint32_t z, int log2Size) {
  format::BlockRecord b{};
  b.x = x, b.y = y, b.z = z;
  b.log2Size = uint8_t(log2Size);
  return b;
}

// A block of 2^log2Size voxels at a random origin aligned to its size, inside `dims`.
format::BlockRecord randomBlock(Random& r, const glm::u32vec3& dims, int log2Size) {
  const uint32_t s = 1u << log2Size;
  auto origin = [&](uint32_t n) { return s * uint32_t(r.pick(int((n + s - 1) / s))); };
  return block(origin(dims.x), origin(dims.y), origin(dims.z), log2Size);
}

// The whole volume, or (one time in two) a random subvolume that may stick out of it.
ClipBox randomClip(Random& r, const glm::u32vec3& dims) {
  if (r.pick(2)) return subvolumeClip(dims, std::nullopt, std::nullopt);
  glm::ivec3 lo, hi;
  for (int a = 0; a < 3; ++a) {
    lo[a] = -2 + r.pick(int(dims[a]) + 2);  // -2 .. dims - 1
    const int first = std::max(lo[a], 0) + 1;
    hi[a] = first + r.pick(int(dims[a]) + 3 - first);  // .. dims + 2
  }
  return subvolumeClip(dims, lo, hi);
}

std::string describe(const format::BlockRecord& b, const ClipBox& box) {
  std::ostringstream s;
  s << "block (" << b.x << "," << b.y << "," << b.z << ") size " << (1 << b.log2Size) << ", box [("
    << box.lo.x << "," << box.lo.y << "," << box.lo.z << "), (" << box.hi.x << "," << box.hi.y
    << "," << box.hi.z << "))";
  return s.str();
}

// ---- the three ways to a pixel's samples ---------------------------------------

std::string str(const KInterval& k) {
  return k.empty() ? "none" : "[" + std::to_string(k.k0) + ", " + std::to_string(k.k1) + "]";
}

bool same(const KInterval& a, const KInterval& b) {
  return (a.empty() && b.empty()) || (a.k0 == b.k0 && a.k1 == b.k1);
}

bool covers(const KInterval& outer, const KInterval& inner) {
  return inner.empty() || (outer.k0 <= inner.k0 && inner.k1 <= outer.k1);
}

bool inside(const PixelRect& r, int i, int j) {
  return i >= r.lo.x && i <= r.hi.x && j >= r.lo.y && j <= r.hi.y;
}

// Brute force: every sample k in [kNear, kFar] of pixel (i, j) whose position, as
// the renderer computes it, lies in `box`. `runs` counts the separate runs: a ray
// meets a box once, and trim() relies on it.
struct Samples {
  KInterval k;
  int runs = 0;
};
Samples bruteForce(const ViewGrid& g, int i, int j, const ClipBox& box) {
  Samples s;
  const glm::vec3 origin = g.rayOrigin(i, j);
  bool in = false;
  for (int k = g.kNear; k <= g.kFar; ++k) {
    const bool now = box.contains(origin + float(k) * g.ez);
    if (now && !in && ++s.runs == 1) s.k.k0 = k;
    if (now) s.k.k1 = k;
    in = now;
  }
  return s;
}

KInterval trimmed(const ViewGrid& g, int i, int j, const ClipBox& box, KInterval k) {
  trim(g, i, j, box, k);
  return k;
}

// One template per block size, built on first use (as the renderer does per frame).
class Templates {
 public:
  explicit Templates(const ViewGrid& g) : grid_(g) {}
  const RcTemplate& get(int log2Size) {
    auto& t = templates_.at(size_t(log2Size));
    if (!t)
      t = std::make_unique<RcTemplate>(grid_, log2Size, RcTemplate::fullRect(grid_, log2Size));
    return *t;
  }

 private:
  const ViewGrid& grid_;
  std::array<std::unique_ptr<RcTemplate>, 8> templates_;
};

// A block as renderer.cpp's template path projects it (its BlockJob): the template's
// rect moved by the block's displacement; per pixel the pasted interval where the
// template is certain and one ray/box intersection on the rim, trimmed to the box.
struct Placed {
  const ViewGrid* grid;
  const RcTemplate* tmpl;
  glm::ivec3 shift;
  ClipBox box;

  Placed(const ViewGrid& g, const RcTemplate& t, const format::BlockRecord& b, const ClipBox& clip)
      : grid(&g), tmpl(&t), shift(*placeBlock(g, b)), box(blockBox(b, clip)) {}
  // The template's rect moved to the block, not yet clipped to the image.
  PixelRect rect() const {
    return {tmpl->rect().lo + glm::ivec2(shift), tmpl->rect().hi + glm::ivec2(shift)};
  }
  const RcTemplate::Entry& entry(int i, int j) const { return tmpl->at(i - shift.x, j - shift.y); }
  KInterval pasted(int i, int j) const {
    const KInterval& s = entry(i, j).span;
    return {s.k0 + shift.z, s.k1 + shift.z};
  }
  // What the renderer marches for pixel (i, j) of the image.
  KInterval samples(int i, int j) const {
    if (!inside(rect(), i, j) || entry(i, j).span.empty()) return {};
    KInterval k = entry(i, j).certain ? pasted(i, j) : intersectRay(*grid, i, j, box);
    trim(*grid, i, j, box, k);
    return k;
  }
};

// Collects failures, shows the first few.
class Failures {
 public:
  void add(const std::string& what) {
    if (++count_ <= 6) shown_ += "\n  " + what;
  }
  int count() const { return count_; }
  std::string report() const { return std::to_string(count_) + " failures, first:" + shown_; }

 private:
  int count_ = 0;
  std::string shown_;
};

// ---- each pixel's samples in one block -----------------------------------------

// For every pixel of the image: intersectRay() holds the samples in the box and
// trims to exactly them; wherever the template is certain its pasted interval does
// too; any pixel with samples lies in boxFootprint() and in the template's rect at
// the block's displacement, with a nonempty entry (the renderer skips empty ones);
// and so the renderer's template path gives every pixel exactly its samples.
TEST(RcTemplate, EveryPathGivesEachPixelExactlyTheSamplesInTheBlock) {
  Random r(11);
  Failures failures;
  long certainHits = 0, rimHits = 0, certainMisses = 0, blocks = 0;
  for (const View& v : views(600, 12)) {
    const ViewGrid g = gridOf(v);
    Templates templates(g);
    for (int n = 0; n < 8; ++n) {
      const format::BlockRecord b = randomBlock(r, v.dims, 2 + r.pick(4));
      const ClipBox clip = randomClip(r, v.dims);
      if (blocksMeeting({&b, 1}, clip).empty()) continue;  // the renderer drops these
      ++blocks;
      const Placed p(g, templates.get(b.log2Size), b, clip);
      const PixelRect footprint = boxFootprint(g, p.box);
      for (int j = 0; j < int(g.height); ++j)
        for (int i = 0; i < int(g.width); ++i) {
          const Samples truth = bruteForce(g, i, j, p.box);
          auto fail = [&](const std::string& what) {
            failures.add(describe(v) + ", " + describe(b, p.box) + ", pixel (" + std::to_string(i) +
                         "," + std::to_string(j) + ") holds samples " + str(truth.k) + ": " + what);
          };
          if (truth.runs > 1) fail("they are not one run");
          const KInterval hit = intersectRay(g, i, j, p.box);
          if (!covers(hit, truth.k)) fail("intersectRay gives " + str(hit));
          const KInterval hitTrimmed = trimmed(g, i, j, p.box, hit);
          if (!same(hitTrimmed, truth.k)) fail("intersectRay trimmed gives " + str(hitTrimmed));
          const bool inRect = inside(p.rect(), i, j);
          if (!truth.k.empty()) {
            if (!inside(footprint, i, j)) fail("outside boxFootprint");
            if (!inRect)
              fail("outside the template's rect at shift (" + std::to_string(p.shift.x) + "," +
                   std::to_string(p.shift.y) + ")");
            else if (p.entry(i, j).span.empty())
              fail("the template's entry is empty");
          }
          if (inRect && p.entry(i, j).certain) {
            const KInterval paste = p.pasted(i, j);
            if (!covers(paste, truth.k)) fail("the certain pasted interval is " + str(paste));
            const KInterval pasteTrimmed = trimmed(g, i, j, p.box, paste);
            if (!same(pasteTrimmed, truth.k)) fail("pasted and trimmed: " + str(pasteTrimmed));
            truth.k.empty() ? ++certainMisses : ++certainHits;
          } else if (!truth.k.empty()) {
            ++rimHits;
          }
          const KInterval got = p.samples(i, j);
          if (!same(got, truth.k)) fail("the renderer's template path gives " + str(got));
        }
    }
  }
  EXPECT_EQ(failures.count(), 0) << failures.report();
  // Both of the template's paths were taken, on many blocks.
  EXPECT_GT(blocks, 1000);
  EXPECT_GT(certainHits, 100000);
  EXPECT_GT(rimHits, 10000);
  RecordProperty("certain_pixels_hit", int(certainHits));
  RecordProperty("certain_pixels_clipped_away", int(certainMisses));
  RecordProperty("rim_pixels_hit", int(rimHits));
}

// Neighbours across a face (the same size, or half the size on part of the face):
// no pixel's sample goes to both, and two neighbours of one size together take
// exactly the samples of the box they make up. The exact views put samples on the
// shared face itself, which the lower box's half-open face must leave to the upper.
TEST(RcTemplate, BlocksSharingAFaceNeverShareASample) {
  Random r(21);
  Failures failures;
  long onFace = 0, pairs = 0;
  for (const View& v : views(300, 22)) {
    const ViewGrid g = gridOf(v);
    Templates templates(g);
    for (int n = 0; n < 8; ++n) {
      const int log2 = 2 + r.pick(4), axis = r.pick(3);
      const format::BlockRecord a = randomBlock(r, v.dims, log2);
      const uint32_t s = 1u << log2;
      glm::u32vec3 o(a.x, a.y, a.z);
      o[axis] += s;
      const bool half = log2 > 2 && r.pick(2);
      if (half)
        for (int other : {(axis + 1) % 3, (axis + 2) % 3}) o[other] += r.pick(2) * s / 2;
      if (o[axis] >= v.dims[axis]) continue;  // no neighbour inside the volume
      const format::BlockRecord b = block(o.x, o.y, o.z, half ? log2 - 1 : log2);
      const ClipBox clip = randomClip(r, v.dims);
      const Placed pa(g, templates.get(a.log2Size), a, clip);
      const Placed pb(g, templates.get(b.log2Size), b, clip);
      const ClipBox both{glm::min(pa.box.lo, pb.box.lo), glm::max(pa.box.hi, pb.box.hi)};
      const float face = glm::vec3(a.x, a.y, a.z)[axis] + float(s) - 0.5f;  // the shared face
      ++pairs;
      for (int j = 0; j < int(g.height); ++j)
        for (int i = 0; i < int(g.width); ++i) {
          const KInterval ka = pa.samples(i, j), kb = pb.samples(i, j);
          auto fail = [&](const std::string& what) {
            failures.add(describe(v) + ", " + describe(a, pa.box) + " and " + describe(b, pb.box) +
                         ", pixel (" + std::to_string(i) + "," + std::to_string(j) +
                         "): " + str(ka) + " and " + str(kb) + ": " + what);
          };
          if (!ka.empty() && !kb.empty() && std::max(ka.k0, kb.k0) <= std::min(ka.k1, kb.k1))
            fail("they overlap");
          const glm::vec3 origin = g.rayOrigin(i, j);
          for (const KInterval& k : {ka, kb})
            for (int kk = k.k0; kk <= k.k1; ++kk)
              onFace += (origin + float(kk) * g.ez)[axis] == face;
          if (half) continue;
          const Samples truth = bruteForce(g, i, j, both);
          KInterval joined = ka.empty() ? kb : ka;
          if (!ka.empty() && !kb.empty()) {
            const KInterval& first = ka.k0 < kb.k0 ? ka : kb;
            const KInterval& second = ka.k0 < kb.k0 ? kb : ka;
            if (second.k0 != first.k1 + 1) fail("they leave a gap");
            joined = {first.k0, second.k1};
          }
          if (!same(joined, truth.k)) fail("the box of both holds " + str(truth.k));
        }
    }
  }
  EXPECT_EQ(failures.count(), 0) << failures.report();
  EXPECT_GT(pairs, 500);
  EXPECT_GT(onFace, 1000) << "samples should lie exactly on shared faces";
  RecordProperty("samples_on_shared_faces", int(onFace));
}

// ---- an octree level tiles each ray ----------------------------------------------

// Every block's samples by the template path, gathered per pixel, must be the
// samples of the pixel inside `clip`, each exactly once.
void expectTiling(const ViewGrid& g, Templates& templates,
                  const std::vector<format::BlockRecord>& blocks, const ClipBox& clip,
                  const std::string& what, Failures& failures) {
  std::vector<std::vector<KInterval>> runs(size_t(g.width) * g.height);
  for (const format::BlockRecord& b : blocksMeeting(blocks, clip)) {
    const Placed p(g, templates.get(b.log2Size), b, clip);
    const PixelRect rect = p.rect();
    for (int j = std::max(rect.lo.y, 0); j <= std::min(rect.hi.y, int(g.height) - 1); ++j)
      for (int i = std::max(rect.lo.x, 0); i <= std::min(rect.hi.x, int(g.width) - 1); ++i) {
        const KInterval k = p.samples(i, j);
        if (!k.empty()) runs[size_t(j) * g.width + size_t(i)].push_back(k);
      }
  }
  for (int j = 0; j < int(g.height); ++j)
    for (int i = 0; i < int(g.width); ++i) {
      std::vector<KInterval>& got = runs[size_t(j) * g.width + size_t(i)];
      std::sort(got.begin(), got.end(),
                [](const KInterval& a, const KInterval& b) { return a.k0 < b.k0; });
      const Samples truth = bruteForce(g, i, j, clip);
      std::string why;
      if (truth.k.empty() != got.empty())
        why = truth.k.empty() ? "samples outside the volume" : "no block takes them";
      else if (!got.empty() && got.front().k0 != truth.k.k0)
        why = "the first block starts at " + std::to_string(got.front().k0);
      else if (!got.empty() && got.back().k1 != truth.k.k1)
        why = "the last block ends at " + std::to_string(got.back().k1);
      for (size_t n = 1; n < got.size() && why.empty(); ++n)
        if (got[n].k0 != got[n - 1].k1 + 1)
          why = (got[n].k0 <= got[n - 1].k1 ? "a repeat: " : "a gap: ") + str(got[n - 1]) +
                " then " + str(got[n]);
      if (!why.empty())
        failures.add(what + ", pixel (" + std::to_string(i) + "," + std::to_string(j) +
                     "): samples " + str(truth.k) + " in " + std::to_string(got.size()) +
                     " blocks, " + why);
    }
}

// All blocks of one size, at every aligned origin in the volume.
std::vector<format::BlockRecord> level(const glm::u32vec3& dims, int log2Size) {
  std::vector<format::BlockRecord> blocks;
  const uint32_t s = 1u << log2Size;
  for (uint32_t z = 0; z < dims.z; z += s)
    for (uint32_t y = 0; y < dims.y; y += s)
      for (uint32_t x = 0; x < dims.x; x += s) blocks.push_back(block(x, y, z, log2Size));
  return blocks;
}

// A random cut through the octree over `dims`: leaves of 4..64 voxels.
void randomCut(Random& r, const glm::u32vec3& dims, glm::u32vec3 o, int log2Size,
               std::vector<format::BlockRecord>& out) {
  if (o.x >= dims.x || o.y >= dims.y || o.z >= dims.z) return;
  if (log2Size == 2 || (log2Size <= 6 && r.pick(3) == 0)) {
    out.push_back(block(o.x, o.y, o.z, log2Size));
    return;
  }
  const uint32_t h = 1u << (log2Size - 1);
  for (int c = 0; c < 8; ++c)
    randomCut(r, dims, o + glm::u32vec3(c & 1, (c >> 1) & 1, (c >> 2) & 1) * h, log2Size - 1, out);
}

TEST(RcTemplate, AnOctreeLevelTilesEveryRayWithNoGapAndNoRepeat) {
  Random r(31);
  Failures failures;
  for (const View& v : views(200, 32)) {
    const ViewGrid g = gridOf(v);
    Templates templates(g);
    const ClipBox clip = randomClip(r, v.dims);
    const std::string what = describe(v) + ", clip " + describe(block(0, 0, 0, 0), clip);
    for (int log2 = 2; log2 <= 5; ++log2)
      expectTiling(g, templates, level(v.dims, log2), clip,
                   what + ", level of size " + std::to_string(1 << log2), failures);
    int rootLog2 = 0;
    while ((1u << rootLog2) < std::max({v.dims.x, v.dims.y, v.dims.z})) ++rootLog2;
    std::vector<format::BlockRecord> cut;
    randomCut(r, v.dims, glm::u32vec3(0), rootLog2, cut);
    expectTiling(g, templates, cut, clip, what + ", a random cut", failures);
  }
  EXPECT_EQ(failures.count(), 0) << failures.report();
}

// ---- intersectRay's edge cases ---------------------------------------------------

// A grid given by hand, with exactly representable vectors.
ViewGrid handGrid(glm::vec3 base, glm::vec3 ex, glm::vec3 ey, glm::vec3 ez, uint32_t w, uint32_t h,
                  int kNear, int kFar) {
  ViewGrid g;
  g.width = w, g.height = h;
  g.base = base, g.ex = ex, g.ey = ey, g.ez = ez;
  g.baseD = glm::dvec3(base);
  g.gridFromVolume = glm::inverse(glm::dmat3(glm::dvec3(ex), glm::dvec3(ey), glm::dvec3(ez)));
  g.kNear = kNear, g.kFar = kFar;
  return g;
}

// Rays along +x through (y, z) = (-2 + i, -2 + j), samples at x = -8 + k.
ViewGrid alongX() { return handGrid({-8, -2, -2}, {0, 1, 0}, {0, 0, 1}, {1, 0, 0}, 9, 9, 0, 20); }

// Every pixel of `g` holds `expected(i, j)` of `box`: by brute force, and by
// intersectRay (which holds them) trimmed; pixels with samples lie in boxFootprint.
void expectSamples(const ViewGrid& g, const ClipBox& box,
                   const std::function<KInterval(int, int)>& expected) {
  const PixelRect footprint = boxFootprint(g, box);
  for (int j = 0; j < int(g.height); ++j)
    for (int i = 0; i < int(g.width); ++i) {
      SCOPED_TRACE("pixel (" + std::to_string(i) + "," + std::to_string(j) + ")");
      const KInterval want = expected(i, j);
      const Samples truth = bruteForce(g, i, j, box);
      EXPECT_TRUE(same(truth.k, want)) << str(truth.k) << " by brute force, want " << str(want);
      const KInterval hit = intersectRay(g, i, j, box);
      EXPECT_TRUE(covers(hit, want)) << str(hit);
      EXPECT_TRUE(same(trimmed(g, i, j, box, hit), want)) << str(trimmed(g, i, j, box, hit));
      if (!want.empty()) {
        EXPECT_TRUE(inside(footprint, i, j));
      }
    }
}

// Samples [k0, k1] where i and j lie in [lo, hi], none elsewhere.
std::function<KInterval(int, int)> square(int lo, int hi, KInterval k) {
  return [=](int i, int j) { return i >= lo && i <= hi && j >= lo && j <= hi ? k : KInterval{}; };
}

const ClipBox kCube4{glm::vec3(0), glm::vec3(4)};  // [0, 4)^3

// Rays inside the planes of the faces: the low face (y = 0, z = 0) belongs to the
// box, the high face (y = 4, z = 4) does not, from either direction along x; a ray a
// hair (1e-3, under intersectRay's slack) outside is found by intersectRay and
// trimmed away.
TEST(IntersectRay, RaysParallelToAFace) {
  expectSamples(alongX(), kCube4, square(2, 5, {8, 11}));
  const ViewGrid back =
      handGrid({12, -2, -2}, {0, 1, 0}, {0, 0, 1}, {-1, 0, 0}, 9, 9, 0, 20);  // x = 12 - k
  expectSamples(back, kCube4, square(2, 5, {9, 12}));
  for (float hair : {-1e-3f, 1e-3f}) {
    SCOPED_TRACE("rays moved by " + std::to_string(hair));
    const ViewGrid g =
        handGrid({-8, -2 + hair, -2 + hair}, {0, 1, 0}, {0, 0, 1}, {1, 0, 0}, 9, 9, 0, 20);
    expectSamples(g, kCube4, hair < 0 ? square(3, 6, {8, 11}) : square(2, 5, {8, 11}));
    EXPECT_FALSE(intersectRay(g, 2, 3, kCube4).empty()) << "within the slack of the face";
  }
  // Half steps: the sample on the low face x = 0 is in, the one on x = 4 is out.
  const ViewGrid halfSteps =
      handGrid({-8, -2, -2}, {0, 1, 0}, {0, 0, 1}, {0.5f, 0, 0}, 9, 9, 0, 40);
  expectSamples(halfSteps, kCube4, square(2, 5, {16, 23}));
}

// Rays along the box's edges: those on the low edges are in, those on an edge with a
// high face are out. Diagonal rays in the xy plane, x + y = c: through the corner
// (0, 0) one sample lies exactly on the box's low edge; through (3, 3) none (it lies
// on two high faces); through x + y = 4 one sample between two excluded ones.
TEST(IntersectRay, RaysGrazingAnEdge) {
  const ClipBox cube3{glm::vec3(0), glm::vec3(3)};
  const ViewGrid alongZ =
      handGrid({-1, -1, -6}, {1, 0, 0}, {0, 1, 0}, {0, 0, 1}, 6, 6, 0, 14);  // z = -6 + k
  expectSamples(alongZ, cube3, square(1, 3, {6, 8}));
  // Pixel i's ray: (x, y) = (-7 + i + k, 3 + i - k), so x + y = 2i - 4; z = -1 + j.
  const ViewGrid diagonal = handGrid({-7, 3, -1}, {1, 1, 0}, {0, 0, 1}, {1, -1, 0}, 8, 5, 0, 14);
  expectSamples(diagonal, cube3, [](int i, int j) -> KInterval {
    if (j < 1 || j > 3) return {};
    if (i == 2 || i == 4) return {5, 5};
    if (i == 3) return {4, 6};
    return {};
  });
}

// Boxes beside, above and below the image: an empty footprint and no samples
// anywhere, by intersectRay and by the template at the block's displacement; a box
// across the image's edge: a footprint clipped to the image.
TEST(IntersectRay, BoxesOutsideTheImage) {
  const ViewGrid g = alongX();  // the image covers y, z in [-2, 6]
  for (const ClipBox& box : {ClipBox{{0, 20, 0}, {4, 24, 4}}, ClipBox{{0, -14, 0}, {4, -10, 4}},
                             ClipBox{{0, 0, 30}, {4, 4, 34}}, ClipBox{{0, 0, -9}, {4, 4, -5}}}) {
    SCOPED_TRACE(describe(block(0, 0, 0, 0), box));
    EXPECT_TRUE(boxFootprint(g, box).empty());
    expectSamples(g, box, [](int, int) { return KInterval{}; });
  }
  const ClipBox across{{0, 4, 0}, {4, 12, 4}};  // y from 4: pixels 6..13
  const PixelRect r = boxFootprint(g, across);
  EXPECT_EQ(r.hi.x, 8);
  EXPECT_LE(r.lo.x, 6);
  EXPECT_GE(r.lo.x, 0);
  expectSamples(g, across, [](int i, int j) {
    return i >= 6 && j >= 2 && j <= 5 ? KInterval{8, 11} : KInterval{};
  });
  // A block off the image by the template path: nothing for any pixel.
  const ClipBox everything{glm::vec3(-1e4f), glm::vec3(1e4f)};
  Templates templates(g);
  for (const format::BlockRecord& b : {block(0, 21, 0, 2), block(0, 0, 40, 3)}) {
    const Placed p(g, templates.get(b.log2Size), b, everything);
    for (int j = 0; j < int(g.height); ++j)
      for (int i = 0; i < int(g.width); ++i) EXPECT_TRUE(p.samples(i, j).empty());
  }
}

// Boxes with no inside: flat ones, whose only plane holds rays and samples, and the
// inverted box of a block outside the clip. intersectRay may return samples for
// them; trimming must leave none, and blocksMeeting must drop such blocks.
// subvolumeClip refuses a subvolume outside the volume and clamps one across it.
TEST(IntersectRay, DegenerateBoxes) {
  const ViewGrid g = alongX();
  const ClipBox flatY{{0, 2, 0}, {4, 2, 4}};  // pixel i = 4's rays lie in y = 2
  const ClipBox flatX{{2, 0, 0}, {2, 4, 4}};  // sample k = 10 lies in x = 2
  const glm::u32vec3 dims(16);
  const format::BlockRecord corner = block(0, 0, 0, 2), far = block(12, 12, 12, 2);
  const ClipBox clip = subvolumeClip(dims, glm::ivec3(8), std::nullopt);
  const ClipBox inverted = blockBox(corner, clip);
  EXPECT_GT(inverted.lo.x, inverted.hi.x);
  for (const ClipBox& box : {flatY, flatX, inverted}) {
    SCOPED_TRACE(describe(block(0, 0, 0, 0), box));
    expectSamples(g, box, [](int, int) { return KInterval{}; });
  }
  const format::BlockRecord both[] = {corner, far};
  const std::vector<format::BlockRecord> kept = blocksMeeting(both, clip);
  ASSERT_EQ(kept.size(), 1u);
  EXPECT_EQ(kept[0].x, 12u);

  EXPECT_THROW(subvolumeClip(dims, glm::ivec3(4), glm::ivec3(4, 8, 8)), UsageError);
  EXPECT_THROW(subvolumeClip(dims, glm::ivec3(16, 0, 0), std::nullopt), UsageError);
  EXPECT_THROW(subvolumeClip(dims, std::nullopt, glm::ivec3(8, 0, 8)), UsageError);
  const ClipBox clamped = subvolumeClip({10, 10, 10}, glm::ivec3(-5, 2, 3), glm::ivec3(4, 50, 7));
  EXPECT_EQ(clamped.lo, glm::vec3(-0.5f, 1.5f, 2.5f));
  EXPECT_EQ(clamped.hi, glm::vec3(3.5f, 9.5f, 6.5f));
}

// A box whose first sample is exactly the grid's first (kNear, on its low face) and
// whose last is kFar or, with kFar on its high face, the one before.
TEST(IntersectRay, BoxTouchingKNearAndKFar) {
  const ViewGrid g =
      handGrid({-3, -1, -1}, {0, 1, 0}, {0, 0, 1}, {1, 0, 0}, 3, 3, 2, 9);  // x = -3 + k
  const ClipBox ray{{-1, 0, 0}, {6, 2, 2}};  // pixels 1..2; kNear at x = -1, kFar at x = 6
  expectSamples(g, ray, square(1, 2, {2, 8}));
  expectSamples(g, {ray.lo, {6.5f, 2, 2}}, square(1, 2, {2, 9}));
  expectSamples(g, {{-1.5f, 0, 0}, ray.hi}, square(1, 2, {2, 8}));
}

}  // namespace
}  // namespace octvol
