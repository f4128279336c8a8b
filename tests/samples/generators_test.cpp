// The synthetic volumes: bit-identical across runs, slab splits and thread counts;
// Marschner-Lobb against its formula; the tube volumes against a brute-force
// evaluation of every segment at every voxel; sparsity and background; octsample's
// files read back byte for byte.
#include "samples/generators.h"

#include <gtest/gtest.h>
#include <tbb/global_control.h>
#include <zlib.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <glm/geometric.hpp>
#include <numbers>
#include <vector>

#include "format/error.h"
#include "tests/test_util.h"

namespace octvol::samples {
namespace {

SampleSpec specOf(SampleKind kind, glm::u32vec3 dims, bool float32 = false, uint64_t seed = 1) {
  SampleSpec spec = defaultSpec(kind);
  spec.dims = dims;
  spec.float32 = float32;
  spec.seed = seed;
  return spec;
}

// The whole volume, made in slabs of `slab` slices.
std::vector<uint8_t> generate(const SampleSpec& spec, uint32_t slab) {
  const SampleGenerator generator(spec);
  std::vector<uint8_t> out(spec.totalBytes());
  for (uint32_t z = 0; z < spec.dims.z; z += slab) {
    const uint32_t nz = std::min(slab, spec.dims.z - z);
    generator.fillSlab(z, nz, out.data() + z * spec.sliceBytes());
  }
  return out;
}

double nonZeroFraction(const std::vector<uint8_t>& v) {
  return double(std::count_if(v.begin(), v.end(), [](uint8_t b) { return b != 0; })) /
         double(v.size());
}

uint8_t at(const std::vector<uint8_t>& v, const glm::u32vec3& dims, uint32_t x, uint32_t y,
           uint32_t z) {
  return v[(size_t(z) * dims.y + y) * dims.x + x];
}

bool cornersAreZero(const std::vector<uint8_t>& v, const glm::u32vec3& d) {
  for (uint32_t c = 0; c < 8; ++c) {
    const uint32_t x = c & 1 ? d.x - 1 : 0, y = c & 2 ? d.y - 1 : 0, z = c & 4 ? d.z - 1 : 0;
    if (at(v, d, x, y, z) != 0) return false;
  }
  return true;
}

// The formula as printed in Marschner and Lobb (1994), written out again here.
double marschnerLobbReference(double x, double y, double z) {
  const double pi = std::numbers::pi, fm = 6.0, alpha = 0.25;
  const double rho = std::cos(2.0 * pi * fm * std::cos(pi * std::hypot(x, y) / 2.0));
  return (1.0 - std::sin(pi * z / 2.0) + alpha * (1.0 + rho)) / (2.0 * (1.0 + alpha));
}

// Each voxel's value straight from the definition, in double: the largest value of
// any segment, with no binning or culling.
std::vector<double> bruteForceTubes(const SampleGenerator& g, uint32_t z0, uint32_t nz) {
  const glm::u32vec3 d = g.spec().dims;
  std::vector<double> out(size_t(d.x) * d.y * nz, 0.0);
  for (const TubeSegment& s : g.segments()) {
    const glm::dvec3 p0(s.p0), ab = glm::dvec3(s.p1) - p0;
    const double len2 = glm::dot(ab, ab);
    for (uint32_t z = z0; z < z0 + nz; ++z) {
      for (uint32_t y = 0; y < d.y; ++y) {
        for (uint32_t x = 0; x < d.x; ++x) {
          const glm::dvec3 w = glm::dvec3(x, y, z) - p0;
          const double t = len2 > 0.0 ? std::clamp(glm::dot(w, ab) / len2, 0.0, 1.0) : 0.0;
          const glm::dvec3 off = w - t * ab;
          const double reach = s.reach0 + t * (double(s.reach1) - s.reach0);
          const double u = 1.0 - glm::dot(off, off) / (reach * reach);
          if (u <= 0.0) continue;
          double& v = out[(size_t(z - z0) * d.y + y) * d.x + x];
          v = std::max(v, (s.peak0 + t * (double(s.peak1) - s.peak0)) * u * u);
        }
      }
    }
  }
  return out;
}

void expectMatchesBruteForce(const SampleSpec& spec, uint32_t z0, uint32_t nz) {
  ASSERT_TRUE(spec.float32);
  const SampleGenerator g(spec);
  std::vector<float> got(size_t(spec.dims.x) * spec.dims.y * nz);
  g.fillSlab(z0, nz, got.data());
  const std::vector<double> want = bruteForceTubes(g, z0, nz);
  size_t bad = 0;
  for (size_t i = 0; i < got.size(); ++i) bad += std::abs(got[i] - want[i]) > 1e-4;
  EXPECT_EQ(bad, 0u) << "of " << got.size() << " voxels";
}

// ---- Names and specs ----------------------------------------------------------------

TEST(Generators, NamesRoundTrip) {
  for (SampleKind k :
       {SampleKind::kKnot, SampleKind::kVessels, SampleKind::kMarschnerLobb, SampleKind::kDemo}) {
    EXPECT_EQ(parseSampleKind(sampleKindName(k)), k);
  }
  EXPECT_EQ(parseSampleKind("ml"), SampleKind::kMarschnerLobb);
  EXPECT_FALSE(parseSampleKind("Knot").has_value());
  EXPECT_FALSE(parseSampleKind("").has_value());
}

TEST(Generators, DefaultSizes) {
  EXPECT_EQ(defaultSpec(SampleKind::kKnot).dims, glm::u32vec3(256, 256, 256));
  EXPECT_EQ(defaultSpec(SampleKind::kVessels).dims, glm::u32vec3(419, 419, 1218));
  EXPECT_EQ(defaultSpec(SampleKind::kMarschnerLobb).dims, glm::u32vec3(41, 41, 41));
  const SampleSpec demo = defaultSpec(SampleKind::kDemo);
  EXPECT_EQ(demo.dims, glm::u32vec3(64, 64, 48));
  EXPECT_FALSE(demo.float32);
  EXPECT_EQ(demo.totalBytes(), 64u * 64u * 48u);
}

TEST(Generators, RejectsBadDims) {
  EXPECT_THROW(SampleGenerator(specOf(SampleKind::kKnot, {0, 8, 8})), UsageError);
  EXPECT_THROW(SampleGenerator(specOf(SampleKind::kVessels, {8, 8, 0})), UsageError);
  EXPECT_THROW(SampleGenerator(specOf(SampleKind::kDemo, {(1u << 31) + 1, 1, 1})), UsageError);
}

// ---- Determinism ----------------------------------------------------------------------

TEST(Generators, SameSpecSameBytes) {
  for (SampleKind k :
       {SampleKind::kKnot, SampleKind::kVessels, SampleKind::kMarschnerLobb, SampleKind::kDemo}) {
    const SampleSpec spec = specOf(k, {37, 29, 53});
    EXPECT_EQ(generate(spec, 53), generate(spec, 53)) << sampleKindName(k);
  }
  // The seed picks the tree.
  const SampleSpec a = specOf(SampleKind::kVessels, {48, 40, 96}, false, 1);
  const SampleSpec b = specOf(SampleKind::kVessels, {48, 40, 96}, false, 2);
  EXPECT_NE(generate(a, 96), generate(b, 96));
}

TEST(Generators, SlabSplitDoesNotMatter) {
  for (SampleKind k :
       {SampleKind::kKnot, SampleKind::kVessels, SampleKind::kMarschnerLobb, SampleKind::kDemo}) {
    for (bool f : {false, true}) {
      const SampleSpec spec = specOf(k, {33, 27, 70}, f);
      const std::vector<uint8_t> whole = generate(spec, 70);
      EXPECT_EQ(generate(spec, 1), whole) << sampleKindName(k);
      EXPECT_EQ(generate(spec, 7), whole) << sampleKindName(k);
      EXPECT_EQ(generate(spec, 16), whole) << sampleKindName(k);
    }
  }
}

TEST(Generators, ThreadCountDoesNotMatter) {
  const SampleSpec vessels = specOf(SampleKind::kVessels, {80, 72, 160});
  const SampleSpec knot = specOf(SampleKind::kKnot, {64, 64, 64}, true);
  const std::vector<uint8_t> v = generate(vessels, 32), k = generate(knot, 32);
  tbb::global_control one(tbb::global_control::max_allowed_parallelism, 1);
  EXPECT_EQ(generate(vessels, 32), v);
  EXPECT_EQ(generate(knot, 32), k);
}

// ---- Marschner-Lobb --------------------------------------------------------------------

TEST(Generators, MarschnerLobbKnownValues) {
  // On the z axis rho_r = cos(12 pi) = 1: value (1 - sin(pi z / 2) + 0.5) / 2.5.
  EXPECT_NEAR(marschnerLobb(0, 0, 0), 0.6, 1e-12);
  EXPECT_NEAR(marschnerLobb(0, 0, 1), 0.2, 1e-12);
  EXPECT_NEAR(marschnerLobb(0, 0, -1), 1.0, 1e-12);
  // At r = 1, cos(pi r / 2) = 0 so rho_r = 1 again.
  EXPECT_NEAR(marschnerLobb(1, 0, 0), 0.6, 1e-12);
  EXPECT_NEAR(marschnerLobb(0, -1, 0), 0.6, 1e-12);
  // Where cos(pi r / 2) = 1/12, rho_r = cos(pi) = -1: the ripple's trough.
  const double r = 2.0 / std::numbers::pi * std::acos(1.0 / 12.0);
  EXPECT_NEAR(marschnerLobb(r, 0, 0), 0.4, 1e-12);
  for (double x : {-0.9, -0.31, 0.2, 0.77}) {
    for (double z : {-0.6, 0.05, 0.95}) {
      EXPECT_NEAR(marschnerLobb(x, 0.4 * x + 0.1, z), marschnerLobbReference(x, 0.4 * x + 0.1, z),
                  1e-12);
    }
  }
}

TEST(Generators, MarschnerLobbVolumeSamplesStandardGrid) {
  const SampleSpec spec = specOf(SampleKind::kMarschnerLobb, {41, 41, 41}, true);
  std::vector<float> v(41 * 41 * 41);
  SampleGenerator(spec).fillSlab(0, 41, v.data());
  const SampleSpec spec8 = specOf(SampleKind::kMarschnerLobb, {41, 41, 41});
  const std::vector<uint8_t> v8 = generate(spec8, 41);
  auto coord = [](uint32_t i) { return -1.0 + 2.0 * i / 40.0; };
  float lo = 1.0f, hi = 0.0f;
  for (uint32_t z = 0; z < 41; ++z) {
    for (uint32_t y = 0; y < 41; ++y) {
      for (uint32_t x = 0; x < 41; ++x) {
        const size_t i = (size_t(z) * 41 + y) * 41 + x;
        const double want = marschnerLobbReference(coord(x), coord(y), coord(z));
        ASSERT_NEAR(v[i], want, 1e-6) << x << "," << y << "," << z;
        ASSERT_EQ(v8[i], uint8_t(std::lround(255.0 * want))) << x << "," << y << "," << z;
        lo = std::min(lo, v[i]);
        hi = std::max(hi, v[i]);
      }
    }
  }
  EXPECT_GE(lo, 0.0f);
  EXPECT_LE(hi, 1.0f);
  // The centre voxel is the origin; voxel z = 0 is the face z = -1.
  EXPECT_NEAR(v[(20 * 41 + 20) * 41 + 20], 0.6, 1e-6);
  EXPECT_NEAR(v[(0 * 41 + 20) * 41 + 20], 1.0, 1e-6);
}

// ---- Tube volumes ------------------------------------------------------------------------

TEST(Generators, TubesMatchBruteForce) {
  expectMatchesBruteForce(specOf(SampleKind::kVessels, {40, 36, 80}, true), 0, 80);
  expectMatchesBruteForce(specOf(SampleKind::kKnot, {32, 30, 28}, true), 10, 5);
  expectMatchesBruteForce(specOf(SampleKind::kDemo, {64, 64, 48}, true), 20, 3);
}

TEST(Generators, KnotIsSparseWithZeroBackground) {
  const SampleSpec spec = specOf(SampleKind::kKnot, {64, 64, 64});
  const std::vector<uint8_t> v = generate(spec, 64);
  const double f = nonZeroFraction(v);
  EXPECT_GT(f, 0.03);
  EXPECT_LT(f, 0.07);
  EXPECT_TRUE(cornersAreZero(v, spec.dims));
  EXPECT_EQ(at(v, spec.dims, 32, 32, 32), 0);  // the knot winds around the centre
  EXPECT_GE(*std::max_element(v.begin(), v.end()), 250);
}

TEST(Generators, VesselsAreSparseWithZeroBackground) {
  const SampleSpec spec = specOf(SampleKind::kVessels, {96, 96, 192});
  const std::vector<uint8_t> v = generate(spec, 32);
  const double f = nonZeroFraction(v);
  EXPECT_GT(f, 0.001);
  EXPECT_LT(f, 0.05);
  EXPECT_TRUE(cornersAreZero(v, spec.dims));
  EXPECT_GE(*std::max_element(v.begin(), v.end()), 200);
  // Every slice is crossed by some vessel: the trunk runs the whole depth.
  for (uint32_t z = 0; z < spec.dims.z; ++z) {
    const auto slice = v.begin() + ptrdiff_t(z * spec.sliceBytes());
    ASSERT_TRUE(
        std::any_of(slice, slice + ptrdiff_t(spec.sliceBytes()), [](uint8_t b) { return b != 0; }))
        << "slice " << z;
  }
}

TEST(Generators, FloatAndUint8Agree) {
  for (SampleKind k : {SampleKind::kKnot, SampleKind::kVessels, SampleKind::kDemo}) {
    const SampleSpec f = specOf(k, {40, 40, 60}, true);
    const std::vector<uint8_t> bytes = generate(f, 60);
    const std::vector<uint8_t> v8 = generate(specOf(k, {40, 40, 60}), 60);
    for (size_t i = 0; i < v8.size(); ++i) {
      float v;
      std::memcpy(&v, bytes.data() + 4 * i, 4);
      ASSERT_EQ(v8[i], uint8_t(v * 255.0f + 0.5f)) << sampleKindName(k) << " voxel " << i;
      ASSERT_TRUE(v >= 0.0f && v <= 1.0f);
    }
  }
}

TEST(Generators, DemoHasKnotAndFainterVessels) {
  const SampleSpec spec = defaultSpec(SampleKind::kDemo);
  const std::vector<uint8_t> v = generate(spec, 48);
  ASSERT_EQ(v.size(), 64u * 64u * 48u);
  const double f = nonZeroFraction(v);
  EXPECT_GT(f, 0.02);
  EXPECT_LT(f, 0.15);
  EXPECT_TRUE(cornersAreZero(v, spec.dims));
  EXPECT_GE(*std::max_element(v.begin(), v.end()), 250);
  // The corner vessels peak at about 0.55 * 255.
  uint8_t vesselPeak = 0;
  for (uint32_t z = 0; z < 48; ++z) {
    for (uint32_t y = 0; y < 12; ++y) {
      for (uint32_t x = 0; x < 12; ++x)
        vesselPeak = std::max(vesselPeak, at(v, spec.dims, x, y, z));
    }
  }
  EXPECT_GT(vesselPeak, 100);
  EXPECT_LT(vesselPeak, 160);
}

// ---- octsample --------------------------------------------------------------------------

std::vector<uint8_t> readGzip(const std::string& path) {
  std::vector<uint8_t> out;
  gzFile f = gzopen(path.c_str(), "rb");
  if (!f) return out;
  char buf[1 << 16];
  int n;
  while ((n = gzread(f, buf, sizeof buf)) > 0) out.insert(out.end(), buf, buf + n);
  gzclose(f);
  return out;
}

TEST(Generators, OctsampleWritesRawAndNifti) {
  test::TempDir dir;
  const std::string raw = dir.file("knot.raw");
  test::RunResult r = test::run(test::tool("octsample") + " knot --dims 20,24,28 -o " + raw);
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_EQ(r.out, "knot 20x24x28 uint8 -> " + raw + "\n");
  EXPECT_EQ(test::readFile(raw), generate(specOf(SampleKind::kKnot, {20, 24, 28}), 28));

  const std::string nii = dir.file("demo.nii.gz");
  r = test::run(test::tool("octsample") + " demo --float -q -o " + nii);
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_EQ(r.out, "");
  const std::vector<uint8_t> file = readGzip(nii);
  ASSERT_EQ(file.size(), 352u + 64u * 64u * 48u * 4u);
  int32_t sizeofHdr;
  int16_t dim[4], datatype, bitpix;
  float voxOffset;
  std::memcpy(&sizeofHdr, file.data(), 4);
  std::memcpy(dim, file.data() + 40, 8);
  std::memcpy(&datatype, file.data() + 70, 2);
  std::memcpy(&bitpix, file.data() + 72, 2);
  std::memcpy(&voxOffset, file.data() + 108, 4);
  EXPECT_EQ(sizeofHdr, 348);
  EXPECT_EQ(dim[0], 3);
  EXPECT_EQ(dim[1], 64);
  EXPECT_EQ(dim[2], 64);
  EXPECT_EQ(dim[3], 48);
  EXPECT_EQ(datatype, 16);
  EXPECT_EQ(bitpix, 32);
  EXPECT_EQ(voxOffset, 352.0f);
  EXPECT_EQ(std::memcmp(file.data() + 344, "n+1", 4), 0);
  const std::vector<uint8_t> want = generate(specOf(SampleKind::kDemo, {64, 64, 48}, true), 48);
  EXPECT_TRUE(std::equal(want.begin(), want.end(), file.begin() + 352));
}

TEST(Generators, OctsampleFailsCleanly) {
  test::TempDir dir;
  const std::string out = dir.file("x.raw");
  // Bad command lines exit 1; a folder that does not exist is an I/O error (4), as
  // for octbuild and octrender.
  for (const auto& [args, code] :
       std::vector<std::pair<std::string, int>>{{"bogus -o " + out, 1},
                                                {"knot --dims 0,4,4 -o " + out, 1},
                                                {"knot --dims 4,4 -o " + out, 1},
                                                {"knot --dims 4,a,4 -o " + out, 1},
                                                {"knot -o " + dir.file("x.bin"), 1},
                                                {"knot -o " + dir.file("missing") + "/x.raw", 4},
                                                {"knot -o -", 1}}) {
    const test::RunResult r = test::run(test::tool("octsample") + " " + args);
    EXPECT_EQ(r.exitCode, code) << args << ": " << r.out;
    EXPECT_NE(r.out.find("octsample: "), std::string::npos) << args << ": " << r.out;
  }
  // Nothing left behind, not even a temporary file.
  EXPECT_TRUE(std::filesystem::is_empty(dir.path()));
}

}  // namespace
}  // namespace octvol::samples

// The committed demo input is what the generator makes: regenerate it with
// `octsample demo -o samples/demo.nii.gz` if the demo's definition changes.
#include "lib/volume/volume_source.h"

namespace octvol::samples {
namespace {

TEST(Generators, CommittedDemoMatchesTheGenerator) {
  auto src = openNiftiVolume(std::string(OCTVOL_SOURCE_DIR) + "/samples/demo.nii.gz");
  const SampleSpec spec = defaultSpec(SampleKind::kDemo);
  ASSERT_EQ(src->info().dims, spec.dims);
  std::vector<uint8_t> got(spec.totalBytes()), want(spec.totalBytes());
  src->readSlab(0, spec.dims.z, got.data());
  SampleGenerator(spec).fillSlab(0, spec.dims.z, want.data());
  EXPECT_TRUE(got == want) << "samples/demo.nii.gz is stale";
}

}  // namespace
}  // namespace octvol::samples
