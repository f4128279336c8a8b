// Synthetic volumes for tests, benchmarks and the README demo.
//
// Design: every generator is a pure function of (kind, dims, type, seed) and of the
// voxel's integer coordinates, so a volume can be produced slab by slab in any
// split and on any number of threads and still come out byte for byte the same.
// Nothing the size of the volume is ever held: the knot, vessel and demo volumes
// are unions of tapered tubes ("capsules") whose centre-line segments are made
// once, in the constructor, and binned by z, so filling a slab only visits the
// segments that reach it. Overlapping tubes combine by taking the maximum, which
// does not depend on the order they are visited in. Marschner-Lobb is evaluated
// analytically per voxel.
//
// Voxel (i, j, k) sits at the integer position (i, j, k); values are in [0, 1] and
// stored either as float32 (the value) or as uint8 (round(255 * value)). The
// background of the tube volumes is exactly 0 in both types.
#pragma once

#include <cstdint>
#include <glm/vec3.hpp>
#include <optional>
#include <string_view>
#include <vector>

namespace octvol::samples {

enum class SampleKind {
  kKnot,           // a tube around a (2,3) torus knot: the paper's "knot" dataset
  kVessels,        // a sparse branching vessel tree, like the paper's "Human Vessels"
  kMarschnerLobb,  // the Marschner-Lobb test signal, f_M = 6, alpha = 0.25
  kDemo,           // a small knot plus two thin vessels, for the README demo
};

// A uint8 voxel stores round(kUint8Scale * value); a float32 voxel the value itself.
inline constexpr double kUint8Scale = 255.0;

struct SampleSpec {
  SampleKind kind = SampleKind::kKnot;
  glm::u32vec3 dims{0};  // voxels in x, y, z; each in [1, 2^31]
  bool float32 = false;  // float32 voxels holding the value; else uint8
  uint64_t seed = 1;     // picks the vessel tree; the other kinds ignore it

  uint64_t voxelBytes() const { return float32 ? 4 : 1; }
  uint64_t sliceBytes() const { return uint64_t(dims.x) * dims.y * voxelBytes(); }
  uint64_t totalBytes() const { return sliceBytes() * dims.z; }
  // Stored value per unit of value (before uint8 rounding).
  double valueScale() const { return float32 ? 1.0 : kUint8Scale; }
};

// The kind's usual size: knot 256^3, vessels 419x419x1218, Marschner-Lobb 41^3,
// demo 64x64x48; all uint8, seed 1.
SampleSpec defaultSpec(SampleKind kind);
// "knot", "vessels", "marschner-lobb" (also "ml"), "demo"; nullopt otherwise.
std::optional<SampleKind> parseSampleKind(std::string_view name);
const char* sampleKindName(SampleKind kind);

// The Marschner-Lobb function (f_M = 6, alpha = 0.25) at a point of [-1, 1]^3;
// its value lies in [0, 1]. The volume samples it at -1 + 2 i / (n - 1) per axis
// (the standard grid, whose end voxels sit on the faces of the cube; an axis of
// one voxel samples 0).
double marschnerLobb(double x, double y, double z);
// Its gradient (d/dx, d/dy, d/dz) at a point of [-1, 1]^3 (exact; finite on the z axis).
glm::dvec3 marschnerLobbGradient(double x, double y, double z);
// Where voxel coordinate v (continuous, voxel centres at integers) of an axis of n
// voxels lies in the function's domain: -1 + 2 v / (n - 1), 0 for n = 1. The volume
// stores the function at integer v; the analytic truth evaluates it between them.
inline double marschnerLobbCoord(double v, uint32_t n) {
  return n > 1 ? -1.0 + 2.0 * v / double(n - 1) : 0.0;
}
// d marschnerLobbCoord / dv: the chain-rule factor from domain to voxel units.
inline double marschnerLobbCoordScale(uint32_t n) { return n > 1 ? 2.0 / double(n - 1) : 0.0; }

// One piece of a tube's centre line, in voxel coordinates. The tube's value at a
// point falls from peak on the centre line to 0 at distance `reach`, both taken
// linearly between the ends at the point's nearest position on the segment.
struct TubeSegment {
  glm::vec3 p0{0.0f}, p1{0.0f};
  float reach0 = 0.0f, reach1 = 0.0f;
  float peak0 = 0.0f, peak1 = 0.0f;
};

// Makes one kind of volume, a slab at a time. The constructor builds the tube
// geometry (a few MB for the usual sizes, never more than about 100 MB) and throws
// UsageError on bad dims;
// after that the generator is immutable, so fillSlab may be called from several
// threads at once.
class SampleGenerator;
// The smallest and largest stored voxel value of the volume, as octbuild records
// them in the file (valueMin, valueMax), e.g. 0 and 255 for a uint8 volume using
// the whole range. Generates the volume slab by slab.
struct ValueRange {
  double lo = 0, hi = 0;
};
ValueRange storedValueRange(const SampleGenerator& generator);

class SampleGenerator {
 public:
  explicit SampleGenerator(const SampleSpec& spec);

  const SampleSpec& spec() const { return spec_; }
  // The tube centre lines (empty for Marschner-Lobb), for tests and statistics.
  const std::vector<TubeSegment>& segments() const { return segments_; }

  // Fills dst with slices [z0, z0 + nz), x fastest, then y, then z: nz * dims.x *
  // dims.y voxels of uint8_t or float, as spec().float32 says. dst is the caller's;
  // nothing is kept. The slices must lie inside the volume (checked).
  void fillSlab(uint32_t z0, uint32_t nz, void* dst) const;

 private:
  template <typename T>
  void fillTubes(uint32_t z0, uint32_t nz, T* dst) const;
  template <typename T>
  void fillMarschnerLobb(uint32_t z0, uint32_t nz, T* dst) const;
  void binSegments();

  SampleSpec spec_;
  std::vector<TubeSegment> segments_;
  // Segments by z: bin b lists (ascending) the segments that may reach a slice in
  // [b * kBinSlices, (b + 1) * kBinSlices).
  static constexpr uint32_t kBinSlices = 16;
  std::vector<size_t> binStart_;  // bin b's entries are binEntries_[binStart_[b], binStart_[b+1])
  std::vector<uint32_t> binEntries_;
};

}  // namespace octvol::samples
