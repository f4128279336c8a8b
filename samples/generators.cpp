#include "samples/generators.h"

#include <tbb/blocked_range2d.h>
#include <tbb/parallel_for.h>

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>
#include <glm/vec2.hpp>
#include <limits>
#include <numbers>
#include <string>
#include <type_traits>

#include "format/error.h"

namespace octvol::samples {

// ---- Names and default sizes -------------------------------------------------

SampleSpec defaultSpec(SampleKind kind) {
  SampleSpec spec;
  spec.kind = kind;
  switch (kind) {
    case SampleKind::kKnot:
      spec.dims = {256, 256, 256};
      break;
    case SampleKind::kVessels:
      spec.dims = {419, 419, 1218};
      break;
    case SampleKind::kMarschnerLobb:
      spec.dims = {41, 41, 41};
      break;
    case SampleKind::kDemo:
      spec.dims = {64, 64, 48};
      break;
  }
  return spec;
}

std::optional<SampleKind> parseSampleKind(std::string_view name) {
  if (name == "knot") return SampleKind::kKnot;
  if (name == "vessels") return SampleKind::kVessels;
  if (name == "marschner-lobb" || name == "ml") return SampleKind::kMarschnerLobb;
  if (name == "demo") return SampleKind::kDemo;
  return std::nullopt;
}

const char* sampleKindName(SampleKind kind) {
  switch (kind) {
    case SampleKind::kKnot:
      return "knot";
    case SampleKind::kVessels:
      return "vessels";
    case SampleKind::kMarschnerLobb:
      return "marschner-lobb";
    case SampleKind::kDemo:
      return "demo";
  }
  return "unknown";
}

// ---- Marschner-Lobb ------------------------------------------------------------

double marschnerLobb(double x, double y, double z) {
  constexpr double kFm = 6.0, kAlpha = 0.25, kPi = std::numbers::pi;
  const double r = std::sqrt(x * x + y * y);
  const double rhoR = std::cos(2.0 * kPi * kFm * std::cos(kPi * r / 2.0));
  return (1.0 - std::sin(kPi * z / 2.0) + kAlpha * (1.0 + rhoR)) / (2.0 * (1.0 + kAlpha));
}

glm::dvec3 marschnerLobbGradient(double x, double y, double z) {
  constexpr double kFm = 6.0, kAlpha = 0.25, kPi = std::numbers::pi;
  constexpr double kNorm = 1.0 / (2.0 * (1.0 + kAlpha));
  const double r = std::sqrt(x * x + y * y);
  // d rho / dr = pi^2 f_M sin(2 pi f_M cos(pi r / 2)) sin(pi r / 2); d r / dx = x / r,
  // with sin(pi r / 2) / r -> pi / 2 on the axis.
  const double sinOverR = r > 1e-12 ? std::sin(kPi * r / 2.0) / r : kPi / 2.0;
  const double dRhoOverR =
      kPi * kPi * kFm * std::sin(2.0 * kPi * kFm * std::cos(kPi * r / 2.0)) * sinOverR;
  return {kNorm * kAlpha * dRhoOverR * x, kNorm * kAlpha * dRhoOverR * y,
          -kNorm * (kPi / 2.0) * std::cos(kPi * z / 2.0)};
}

namespace {

// ---- Small helpers -------------------------------------------------------------

// splitmix64: tiny, fast, and the same sequence on every platform, which the
// standard library's distributions do not promise.
class Rng {
 public:
  explicit Rng(uint64_t seed) : state_(seed) {}
  uint64_t next() {
    uint64_t z = (state_ += 0x9e3779b97f4a7c15ull);
    z = (z ^ (z >> 30)) * 0xbf58476d1ce4e5b9ull;
    z = (z ^ (z >> 27)) * 0x94d049bb133111ebull;
    return z ^ (z >> 31);
  }
  double uniform() { return double(next() >> 11) * 0x1.0p-53; }
  float uniform(float lo, float hi) { return lo + (hi - lo) * float(uniform()); }
  // A direction drawn uniformly from the sphere; rejection sampling needs no
  // trigonometry, so the tree does not depend on the maths library's rounding.
  glm::vec3 unitVector() {
    for (;;) {
      glm::vec3 v(uniform(-1.0f, 1.0f), uniform(-1.0f, 1.0f), uniform(-1.0f, 1.0f));
      const float len2 = glm::dot(v, v);
      if (len2 > 1e-4f && len2 <= 1.0f) return v / std::sqrt(len2);
    }
  }

 private:
  uint64_t state_;
};

template <typename T>
T storeValue(float v);
template <>
uint8_t storeValue<uint8_t>(float v) {
  return uint8_t(std::clamp(v, 0.0f, 1.0f) * float(kUint8Scale) + 0.5f);
}
template <>
float storeValue<float>(float v) {
  return v;
}

// ---- Knot ----------------------------------------------------------------------

// The (2,3) torus knot (a trefoil) in units of the volume's scale: it winds twice
// around the z axis and three times through the torus tube. With these sizes the
// strands stay 0.20 apart, more than a tube diameter, so the tube never meets itself.
constexpr float kKnotMajor = 0.25f, kKnotMinor = 0.13f, kKnotHeight = 0.16f;
constexpr float kKnotTube = 0.06f;
constexpr int kKnotPoints = 2000;
// Extent of the knot with its tube, for fitting it into the box: xy 2 * 0.44,
// z 2 * 0.22, each with a margin so the tube does not touch the faces.
constexpr float kKnotExtentXy = 1.0f, kKnotExtentZ = 0.5f;

void addKnot(const glm::vec3& centre, float scale, float peak, std::vector<TubeSegment>& out) {
  const float reach = kKnotTube * scale;
  auto curve = [&](int i) {
    const double t = 2.0 * std::numbers::pi * i / kKnotPoints;
    const double rho = kKnotMajor + kKnotMinor * std::cos(3.0 * t);
    const glm::vec3 unit(float(rho * std::cos(2.0 * t)), float(rho * std::sin(2.0 * t)),
                         float(kKnotHeight * std::sin(3.0 * t)));
    return centre + scale * unit;
  };
  glm::vec3 prev = curve(0);
  for (int i = 1; i <= kKnotPoints; ++i) {
    const glm::vec3 p = curve(i % kKnotPoints);
    out.push_back({prev, p, reach, reach, peak, peak});
    prev = p;
  }
}

// Fits the knot to the box: the largest scale whose extent fits every axis.
float knotScale(const glm::vec3& dims) {
  return std::min({dims.x / kKnotExtentXy, dims.y / kKnotExtentXy, dims.z / kKnotExtentZ});
}

// ---- Vessels -------------------------------------------------------------------

// The vessel tree is self-similar: at the reference size (the paper's 419x419x1218)
// trunks start at 8 voxels radius and branches stop below 1 voxel; other sizes scale
// radii and steps by the cube root of the voxel count, and plant as many trunks as
// keep the filled fraction about the same.
constexpr double kVesselRefVoxels = 419.0 * 419.0 * 1218.0;
constexpr float kVesselRefDepth = 1218.0f;
constexpr float kTrunkRadius = 8.0f;     // at the reference size, in voxels
constexpr float kReachPerRadius = 1.5f;  // the value reaches 0 at 1.5 radii
constexpr float kBranchRatio = 0.7f;     // side branch radius / parent radius there
constexpr float kTaper = 0.8f;           // radius at a branch's end / at its start
constexpr int kBranchesPerVessel = 6;
constexpr float kUpwardShare = 0.4f;              // side branches that run towards -z
constexpr size_t kMaxSegments = size_t(2) << 20;  // bounds memory: 80 MB of segments
constexpr uint32_t kMaxTrunks = 4096;

class VesselTreeBuilder {
 public:
  VesselTreeBuilder(const glm::vec3& dims, uint64_t seed, std::vector<TubeSegment>& out)
      : dims_(dims), rng_(seed), out_(out) {
    const double volumeRatio = double(dims.x) * dims.y * dims.z / kVesselRefVoxels;
    scale_ = float(std::cbrt(volumeRatio));
    minRadius_ = std::max(scale_, 0.7f);
    trunkRadius_ = std::max(kTrunkRadius * scale_, 1.5f * minRadius_);
  }

  void build() {
    // Trunks on a jittered grid over the top face, so they spread over wide volumes.
    // As many as keep the filled fraction near the reference's, rounded to fill the grid.
    const double wanted =
        std::clamp(std::round(double(scale_) * kVesselRefDepth / dims_.z), 1.0, double(kMaxTrunks));
    const uint32_t gx = std::max(1u, uint32_t(std::lround(std::sqrt(wanted * dims_.x / dims_.y))));
    const uint32_t gy = std::max(1u, uint32_t(std::lround(wanted / gx)));
    const uint32_t trunks = gx * gy;
    const glm::vec3 cell(dims_.x / float(gx), dims_.y / float(gy), 0.0f);
    for (uint32_t i = 0; i < trunks; ++i) {
      const glm::vec3 jitter(rng_.uniform(0.4f, 0.6f), rng_.uniform(0.4f, 0.6f), 0.0f);
      const glm::vec3 start = (glm::vec3(float(i % gx), float(i / gx), 0.0f) + jitter) * cell -
                              glm::vec3(0.0f, 0.0f, kReachPerRadius * trunkRadius_);
      const glm::vec3 lean = 0.2f * rng_.unitVector();
      const glm::vec3 dir = glm::normalize(glm::vec3(lean.x, lean.y, 1.0f));
      home_ = glm::vec2(start);
      spread_ = 0.4f * std::min(cell.x, cell.y);
      grow(start, dir, 1.0f, trunkRadius_, dims_.z + 2.0f * kReachPerRadius * trunkRadius_);
    }
  }

 private:
  // The value on the centre line: thin vessels are fainter, as in angiography.
  float peakAt(float radius) const {
    return std::clamp(0.55f + 0.15f * radius / minRadius_, 0.0f, 1.0f);
  }

  bool outside(const glm::vec3& p, float reach) const {
    return p.x < -reach || p.y < -reach || p.z < -reach || p.x > dims_.x + reach ||
           p.y > dims_.y + reach || p.z > dims_.z + reach;
  }

  // A pull back towards the trunk's axis, growing with the distance from it, so a
  // tree stays a loose column instead of piling up against the sides.
  glm::vec3 homePull(const glm::vec3& p) const {
    const glm::vec2 off = (glm::vec2(p) - home_) / spread_;
    return glm::vec3(-0.04f * off, 0.0f);
  }

  // Grows one vessel from p along dir as a chain of short segments that wander and
  // drift along z (towards +z for drift 1, -z for -1), sprouting side branches at
  // random points along the way.
  void grow(glm::vec3 p, glm::vec3 dir, float drift, float radius, float length) {
    const float endRadius = radius * kTaper;
    const bool branches = radius * kBranchRatio >= minRadius_;
    float sproutAt[kBranchesPerVessel];
    for (float& s : sproutAt) s = rng_.uniform(0.1f, 0.9f) * length;
    std::sort(std::begin(sproutAt), std::end(sproutAt));
    int nextSprout = branches ? 0 : kBranchesPerVessel;

    float walked = 0.0f;
    while (walked < length && out_.size() < kMaxSegments) {
      const float r0 = radius + (endRadius - radius) * (walked / length);
      const float step = std::min(std::max(2.5f * r0, 2.5f), length - walked);
      const float r1 = radius + (endRadius - radius) * ((walked + step) / length);
      dir = glm::normalize(dir + 0.15f * rng_.unitVector() + glm::vec3(0.0f, 0.0f, 0.06f * drift) +
                           homePull(p));
      const glm::vec3 q = p + step * dir;
      out_.push_back({p, q, kReachPerRadius * r0, kReachPerRadius * r1, peakAt(r0), peakAt(r1)});
      p = q;
      walked += step;
      if (outside(p, kReachPerRadius * r1)) return;

      while (nextSprout < kBranchesPerVessel && sproutAt[nextSprout] <= walked) {
        ++nextSprout;
        // Leave at 20 to 45 degrees from the z axis, up or down, to a random side.
        const float branchDrift = rng_.uniform() < kUpwardShare ? -1.0f : 1.0f;
        glm::vec3 side = rng_.unitVector();
        side.z = 0.0f;
        if (glm::dot(side, side) < 1e-6f) continue;
        const glm::vec3 branchDir = glm::normalize(
            glm::vec3(0.0f, 0.0f, branchDrift) + rng_.uniform(0.36f, 1.0f) * glm::normalize(side));
        const float branchRadius = r1 * kBranchRatio * rng_.uniform(0.9f, 1.1f);
        grow(p, branchDir, branchDrift, branchRadius, length * rng_.uniform(0.5f, 0.75f));
      }
    }
  }

  glm::vec3 dims_;
  Rng rng_;
  std::vector<TubeSegment>& out_;
  float scale_ = 1.0f;
  float minRadius_ = 1.0f;
  float trunkRadius_ = 8.0f;
  glm::vec2 home_{0.0f};  // the current trunk's start, in xy
  float spread_ = 1.0f;   // how far from home_ its tree roams, about
};

// ---- Demo ----------------------------------------------------------------------

// A knot filling the box, plus two thin, fainter vessels spiralling down two far
// corners: two intensity ranges for the README's range selection to tell apart.
void addDemo(const glm::vec3& dims, std::vector<TubeSegment>& out) {
  const glm::vec3 centre = (dims - 1.0f) * 0.5f;
  addKnot(centre, knotScale(dims), 1.0f, out);
  constexpr int kSteps = 48;
  for (int v = 0; v < 2; ++v) {
    const glm::vec2 corner = v == 0 ? glm::vec2(0.11f * dims.x, 0.11f * dims.y)
                                    : glm::vec2(0.89f * dims.x, 0.89f * dims.y);
    const float wobble = 0.03f * std::min(dims.x, dims.y);
    auto at = [&](int i) {
      const float f = float(i) / kSteps;
      const float angle = 2.0f * std::numbers::pi_v<float> * (1.5f * f + 0.5f * float(v));
      return glm::vec3(corner.x + wobble * std::cos(angle), corner.y + wobble * std::sin(angle),
                       -2.0f + f * (dims.z + 3.0f));
    };
    const float radius0 = 0.025f * std::min(dims.x, dims.y), radius1 = 0.6f * radius0;
    for (int i = 0; i < kSteps; ++i) {
      const float r0 = radius0 + (radius1 - radius0) * float(i) / kSteps;
      const float r1 = radius0 + (radius1 - radius0) * float(i + 1) / kSteps;
      out.push_back({at(i), at(i + 1), kReachPerRadius * r0, kReachPerRadius * r1, 0.55f, 0.55f});
    }
  }
}

// ---- Drawing one tube segment into one slice -------------------------------------

// The part of [0, 1] where a + t * d stays within r of 0, for the 1D or 2D
// distance of a point to the segment's line; false if none.
struct Span {
  float t0, t1;
  float minDist2;  // the least squared distance over the span
};

inline bool spanWithin(float a2, float ad, float d2, float r2, Span& s) {
  // |a + t d|^2 = d2 t^2 + 2 ad t + a2 <= r2
  if (d2 < 1e-12f) {
    if (a2 > r2) return false;
    s = {0.0f, 1.0f, a2};
    return true;
  }
  const float disc = ad * ad - d2 * (a2 - r2);
  if (disc < 0.0f) return false;
  const float root = std::sqrt(disc);
  s.t0 = std::max((-ad - root) / d2, 0.0f);
  s.t1 = std::min((-ad + root) / d2, 1.0f);
  if (s.t0 > s.t1) return false;
  const float tMin = std::clamp(-ad / d2, s.t0, s.t1);
  s.minDist2 = std::max(d2 * tMin * tMin + 2.0f * ad * tMin + a2, 0.0f);
  return true;
}

// Integer coordinates in [lo - margin, hi + margin], clipped to [0, n).
inline bool voxelRange(float lo, float hi, uint32_t n, uint32_t& i0, uint32_t& i1) {
  constexpr float kMargin = 0.05f;  // float slack: the test compares with brute force
  const float a = std::ceil(lo - kMargin), b = std::floor(hi + kMargin);
  if (b < 0.0f || a > float(n - 1) || a > b) return false;
  i0 = uint32_t(std::max(a, 0.0f));
  i1 = uint32_t(std::min(b, float(n - 1))) + 1;
  return true;
}

// The segment's value at q, or a negative number outside its reach. Every voxel's
// value comes from this one function of (q, segment), whatever the slab or thread.
inline float tubeValue(const TubeSegment& s, const glm::vec3& ab, float invLen2,
                       const glm::vec3& q) {
  const glm::vec3 w = q - s.p0;
  const float t = std::clamp(glm::dot(w, ab) * invLen2, 0.0f, 1.0f);
  const glm::vec3 d = w - t * ab;
  const float dist2 = glm::dot(d, d);
  const float reach = s.reach0 + t * (s.reach1 - s.reach0);
  const float reach2 = reach * reach;
  if (!(dist2 < reach2)) return -1.0f;
  const float u = 1.0f - dist2 / reach2;
  return (s.peak0 + t * (s.peak1 - s.peak0)) * u * u;
}

// Raises the voxels of slice z, rows [y0, y1), to the segment's value where it is
// higher. Only the rows and columns the tube can reach are visited.
template <typename T>
void drawSegment(const TubeSegment& s, uint32_t z, uint32_t y0, uint32_t y1,
                 const glm::u32vec3& dims, T* slice) {
  const float fz = float(z);
  const float reach = std::max(s.reach0, s.reach1), reach2 = reach * reach;
  // Most segments of a bin miss a given slice; say so before any real work.
  if (fz < std::min(s.p0.z, s.p1.z) - reach || fz > std::max(s.p0.z, s.p1.z) + reach) return;
  const glm::vec3 ab = s.p1 - s.p0;
  const float len2 = glm::dot(ab, ab);
  const float invLen2 = len2 > 0.0f ? 1.0f / len2 : 0.0f;

  // Where along the segment the tube reaches this slice, and so which rows.
  const float az = s.p0.z - fz;
  Span zs;
  if (!spanWithin(az * az, az * ab.z, ab.z * ab.z, reach2, zs)) return;
  const float half = std::sqrt(std::max(reach2 - zs.minDist2, 0.0f));
  const float ya = s.p0.y + zs.t0 * ab.y, yb = s.p0.y + zs.t1 * ab.y;
  uint32_t r0, r1;
  if (!voxelRange(std::min(ya, yb) - half, std::max(ya, yb) + half, dims.y, r0, r1)) return;
  r0 = std::max(r0, y0);
  r1 = std::min(r1, y1);
  if (r0 >= r1) return;

  auto drawRow = [&](uint32_t y, uint32_t c0, uint32_t c1) {
    T* row = slice + size_t(y) * dims.x;
    for (uint32_t x = c0; x < c1; ++x) {
      const float v = tubeValue(s, ab, invLen2, glm::vec3(float(x), float(y), fz));
      if (v > 0.0f) row[x] = std::max(row[x], storeValue<T>(v));
    }
  };

  for (uint32_t y = r0; y < r1; ++y) {
    // Where the tube reaches this row, and so which columns.
    const float ay = s.p0.y - float(y);
    Span ys;
    if (!spanWithin(ay * ay + az * az, ay * ab.y + az * ab.z, ab.y * ab.y + ab.z * ab.z, reach2,
                    ys)) {
      continue;
    }
    const float xHalf = std::sqrt(std::max(reach2 - ys.minDist2, 0.0f));
    const float xa = s.p0.x + ys.t0 * ab.x, xb = s.p0.x + ys.t1 * ab.x;
    uint32_t c0, c1;
    if (voxelRange(std::min(xa, xb) - xHalf, std::max(xa, xb) + xHalf, dims.x, c0, c1)) {
      drawRow(y, c0, c1);
    }
  }
}

}  // namespace

// ---- SampleGenerator ---------------------------------------------------------------

SampleGenerator::SampleGenerator(const SampleSpec& spec) : spec_(spec) {
  for (int a = 0; a < 3; ++a) {
    if (spec.dims[a] == 0 || spec.dims[a] > (1u << 31)) {
      throw UsageError(std::string(sampleKindName(spec.kind)) + ": dims must be in [1, 2^31] " +
                       "per axis, got " + std::to_string(spec.dims.x) + "x" +
                       std::to_string(spec.dims.y) + "x" + std::to_string(spec.dims.z));
    }
  }
  const glm::vec3 dims(spec.dims);
  switch (spec.kind) {
    case SampleKind::kKnot:
      segments_.reserve(kKnotPoints);
      addKnot((dims - 1.0f) * 0.5f, knotScale(dims), 1.0f, segments_);
      break;
    case SampleKind::kVessels:
      VesselTreeBuilder(dims, spec.seed, segments_).build();
      break;
    case SampleKind::kDemo:
      addDemo(dims, segments_);
      break;
    case SampleKind::kMarschnerLobb:
      break;
  }
  segments_.shrink_to_fit();
  binSegments();
}

void SampleGenerator::binSegments() {
  // Two passes, count then place, so the table is one flat array.
  const uint32_t bins = (spec_.dims.z + kBinSlices - 1) / kBinSlices;
  auto binRange = [&](const TubeSegment& s, uint32_t& b0, uint32_t& b1) {
    const float reach = std::max(s.reach0, s.reach1) + 1.0f;
    const float lo = std::min(s.p0.z, s.p1.z) - reach, hi = std::max(s.p0.z, s.p1.z) + reach;
    if (hi < 0.0f || lo > float(spec_.dims.z - 1)) return false;
    b0 = uint32_t(std::max(lo, 0.0f)) / kBinSlices;
    b1 = std::min(uint32_t(std::min(hi, float(spec_.dims.z - 1))) / kBinSlices, bins - 1) + 1;
    return true;
  };
  binStart_.assign(size_t(bins) + 1, 0);
  uint32_t b0, b1;
  for (const TubeSegment& s : segments_) {
    if (!binRange(s, b0, b1)) continue;
    for (uint32_t b = b0; b < b1; ++b) ++binStart_[b + 1];
  }
  for (uint32_t b = 0; b < bins; ++b) binStart_[b + 1] += binStart_[b];
  binEntries_.resize(binStart_[bins]);
  std::vector<size_t> fill(binStart_.begin(), binStart_.end() - 1);
  for (uint32_t i = 0; i < segments_.size(); ++i) {
    if (!binRange(segments_[i], b0, b1)) continue;
    for (uint32_t b = b0; b < b1; ++b) binEntries_[fill[b]++] = i;
  }
}

void SampleGenerator::fillSlab(uint32_t z0, uint32_t nz, void* dst) const {
  OCTVOL_CHECK(uint64_t(z0) + nz <= spec_.dims.z);
  if (nz == 0) return;
  const bool ml = spec_.kind == SampleKind::kMarschnerLobb;
  if (spec_.float32) {
    float* out = static_cast<float*>(dst);
    ml ? fillMarschnerLobb(z0, nz, out) : fillTubes(z0, nz, out);
  } else {
    uint8_t* out = static_cast<uint8_t*>(dst);
    ml ? fillMarschnerLobb(z0, nz, out) : fillTubes(z0, nz, out);
  }
}

// Work is split over slices and bands of rows, each task owning its voxels, so
// the result cannot depend on how TBB schedules them.
constexpr uint32_t kRowGrain = 64;

template <typename T>
void SampleGenerator::fillTubes(uint32_t z0, uint32_t nz, T* dst) const {
  const glm::u32vec3 dims = spec_.dims;
  const size_t sliceVoxels = size_t(dims.x) * dims.y;
  auto fillRows = [&](const tbb::blocked_range2d<uint32_t>& r) {
    for (uint32_t z = r.rows().begin(); z < r.rows().end(); ++z) {
      T* slice = dst + size_t(z - z0) * sliceVoxels;
      const uint32_t y0 = r.cols().begin(), y1 = r.cols().end();
      std::fill(slice + size_t(y0) * dims.x, slice + size_t(y1) * dims.x, T(0));
      const uint32_t bin = z / kBinSlices;
      for (size_t e = binStart_[bin]; e < binStart_[bin + 1]; ++e) {
        drawSegment(segments_[binEntries_[e]], z, y0, y1, dims, slice);
      }
    }
  };
  tbb::parallel_for(tbb::blocked_range2d<uint32_t>(z0, z0 + nz, 1, 0, dims.y, kRowGrain), fillRows);
}

template <typename T>
void SampleGenerator::fillMarschnerLobb(uint32_t z0, uint32_t nz, T* dst) const {
  const glm::u32vec3 dims = spec_.dims;
  // The standard grid: the first and last voxel of an axis on the cube's faces.
  auto coord = [](uint32_t i, uint32_t n) { return marschnerLobbCoord(double(i), n); };
  auto fillRows = [&](const tbb::blocked_range2d<uint32_t>& r) {
    for (uint32_t z = r.rows().begin(); z < r.rows().end(); ++z) {
      for (uint32_t y = r.cols().begin(); y < r.cols().end(); ++y) {
        T* row = dst + (size_t(z - z0) * dims.y + y) * dims.x;
        for (uint32_t x = 0; x < dims.x; ++x) {
          const double v = marschnerLobb(coord(x, dims.x), coord(y, dims.y), coord(z, dims.z));
          if constexpr (std::is_same_v<T, float>) {
            row[x] = float(v);
          } else {
            row[x] = uint8_t(std::clamp(v, 0.0, 1.0) * kUint8Scale + 0.5);
          }
        }
      }
    }
  };
  tbb::parallel_for(tbb::blocked_range2d<uint32_t>(z0, z0 + nz, 1, 0, dims.y, kRowGrain), fillRows);
}

ValueRange storedValueRange(const SampleGenerator& generator) {
  const SampleSpec& spec = generator.spec();
  const uint32_t slabSlices =
      uint32_t(std::clamp<uint64_t>((uint64_t(64) << 20) / spec.sliceBytes(), 1, 32));
  const size_t slabVoxels = size_t(spec.dims.x) * spec.dims.y * slabSlices;
  ValueRange range{std::numeric_limits<double>::infinity(),
                   -std::numeric_limits<double>::infinity()};
  auto scan = [&](auto& slab) {
    for (uint32_t z = 0; z < spec.dims.z; z += slabSlices) {
      const uint32_t nz = std::min(slabSlices, spec.dims.z - z);
      generator.fillSlab(z, nz, slab.data());
      const auto [lo, hi] = std::minmax_element(
          slab.begin(), slab.begin() + ptrdiff_t(spec.dims.x) * spec.dims.y * nz);
      range.lo = std::min(range.lo, double(*lo));
      range.hi = std::max(range.hi, double(*hi));
    }
  };
  if (spec.float32) {
    std::vector<float> slab(slabVoxels);
    scan(slab);
  } else {
    std::vector<uint8_t> slab(slabVoxels);
    scan(slab);
  }
  return range;
}

}  // namespace octvol::samples
