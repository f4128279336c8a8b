// The camera lives in the file's world (RAS+), not in its stored axes: one
// asymmetric object stored in every one of the 48 axis orders and flips renders the
// same image from the same world view, an oblique affine renders what index space
// renders from the rotated view, and --index-space keeps the stored axes.
#include <gtest/gtest.h>

#include <algorithm>
#include <array>
#include <cmath>
#include <string>
#include <vector>

#include "format/reader.h"
#include "lib/build/build_flags.h"
#include "lib/build/builder.h"
#include "lib/rc/renderer.h"
#include "lib/tm/tm_renderer.h"
#include "tests/memory_source.h"
#include "tests/scenes.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

using test::identical;
using test::maxDifference;

constexpr float kTolerance = 1.0f / 255.0f;

// The object, in world voxel units on the grid 0..dims-1 (RAS+): a ball, a bump on
// its right (+x), a rod to the front (+y) and a knob on top (+z), each smooth over
// about 3 voxels, so that no flip or turn of it is the same object.
const glm::ivec3 kWorldDims(22, 18, 14);

uint8_t objectAt(const glm::dvec3& p) {
  struct Ball {
    glm::dvec3 c;
    double r;
  };
  const std::array<Ball, 3> balls{{{{9, 8, 6}, 4.0}, {{15, 8, 6}, 2.5}, {{9, 8, 11}, 2.0}}};
  double v = 0;
  for (const Ball& b : balls) v = std::max(v, 128.0 + 40.0 * (b.r - glm::length(p - b.c)));
  // The rod: distance to the segment (9, 8..16, 6).
  const glm::dvec3 q(p.x, std::clamp(p.y, 8.0, 16.0), p.z);
  v = std::max(v, 128.0 + 40.0 * (1.5 - glm::length(p - glm::dvec3(9, q.y, 6))));
  return uint8_t(std::clamp(v, 0.0, 255.0));
}

// One storage of the object: index axis c holds world axis perm[c], reversed where
// flip[c]. worldFromIndex has column c = +-e_perm[c] and an origin that puts index 0
// at the world's far end on flipped axes.
struct Storage {
  std::array<int, 3> perm{0, 1, 2};
  std::array<bool, 3> flip{false, false, false};

  glm::u32vec3 dims() const {
    return {uint32_t(kWorldDims[perm[0]]), uint32_t(kWorldDims[perm[1]]),
            uint32_t(kWorldDims[perm[2]])};
  }
  glm::dmat4 affine() const {
    glm::dmat4 a(0.0);
    a[3][3] = 1;
    for (int c = 0; c < 3; ++c) {
      a[c][perm[c]] = flip[c] ? -1.0 : 1.0;
      if (flip[c]) a[3][perm[c]] = double(kWorldDims[perm[c]] - 1);
    }
    return a;
  }
  std::string name() const {
    // The orientation code: where each index axis points (R/L, A/P, S/I).
    const char* toward[3][2] = {{"R", "L"}, {"A", "P"}, {"S", "I"}};
    std::string s;
    for (int c = 0; c < 3; ++c) s += toward[perm[c]][flip[c] ? 1 : 0];
    return s;
  }
};

std::vector<Storage> allStorages() {
  std::vector<Storage> out;
  std::array<int, 3> p{0, 1, 2};
  do {
    for (int f = 0; f < 8; ++f) out.push_back({p, {bool(f & 1), bool(f & 2), bool(f & 4)}});
  } while (std::next_permutation(p.begin(), p.end()));
  return out;
}

// Builds the object stored as `s` (brick 8, so that blocks cut it many ways).
std::unique_ptr<format::OctvFile> build(test::TempDir& dir, const Storage& s) {
  const glm::u32vec3 d = s.dims();
  const glm::dmat4 a = s.affine();
  std::vector<uint8_t> v(size_t(d.x) * d.y * d.z);
  for (uint32_t z = 0; z < d.z; ++z)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t x = 0; x < d.x; ++x)
        v[(size_t(z) * d.y + y) * d.x + x] = objectAt(glm::dvec3(a * glm::dvec4(x, y, z, 1)));
  test::MemorySource source(v, d, VoxelType::kUInt8);
  source.mutableInfo().affine = a;
  source.mutableInfo().affineSource = "test";
  BuildOptions opt;
  opt.brickLog2 = 3;
  opt.overwrite = true;
  const std::string path = dir.file(s.name() + ".octv");
  buildOctreeVolume(source, path, opt);
  return format::OctvFile::open(path);
}

// World views: the face (azimuth 0, elevation 0), the default, from the left and
// behind, from below, and one rolled.
std::vector<CameraSpec> worldViews() {
  std::vector<CameraSpec> views;
  for (const std::array<double, 3>& v : std::vector<std::array<double, 3>>{
           {0, 0, 0}, {30, 20, 0}, {-110, 45, 0}, {200, -30, 0}, {75, 10, 35}}) {
    CameraSpec c;
    c.width = c.height = 48;
    c.azimuthDeg = v[0], c.elevationDeg = v[1], c.rollDeg = v[2];
    views.push_back(c);
  }
  return views;
}

RenderSetup setupIn(CameraSpace space, RcMethod method = RcMethod::kTemplate) {
  RenderSetup s = test::surfaceSetup(method);
  s.space = space;
  return s;
}

TEST(WorldSpace, EveryAxisOrderAndFlipRendersTheSameImage) {
  test::TempDir dir;
  const auto ras = build(dir, Storage{});
  Renderer truth(*ras, setupIn(CameraSpace::kWorld));
  std::vector<Image> expected;
  for (const CameraSpec& c : worldViews()) {
    FrameOptions f;
    f.camera = c;
    expected.push_back(truth.render(f));
  }
  for (const Storage& s : allStorages()) {
    const auto file = build(dir, s);
    Renderer r(*file, setupIn(CameraSpace::kWorld));
    const std::vector<CameraSpec> views = worldViews();
    for (size_t v = 0; v < views.size(); ++v) {
      FrameOptions f;
      f.camera = views[v];
      EXPECT_LE(maxDifference(r.render(f), expected[v]), kTolerance)
          << s.name() << " azimuth " << views[v].azimuthDeg << " elevation "
          << views[v].elevationDeg;
    }
  }
}

// The same test would pass for a renderer that ignores the storage if the object
// were symmetric: in index space the flipped and turned storages must differ.
TEST(WorldSpace, InIndexSpaceTheStoredAxesShowThrough) {
  test::TempDir dir;
  const auto ras = build(dir, Storage{});
  const auto lpi = build(dir, Storage{{0, 1, 2}, {true, true, true}});
  const auto asl = build(dir, Storage{{1, 2, 0}, {false, false, true}});
  FrameOptions f;
  f.camera = worldViews()[0];
  const Image a = Renderer(*ras, setupIn(CameraSpace::kIndex)).render(f);
  EXPECT_LE(maxDifference(a, Renderer(*ras, setupIn(CameraSpace::kWorld)).render(f)), kTolerance)
      << "an RAS file with a unit affine is its own world";
  EXPECT_GT(maxDifference(a, Renderer(*lpi, setupIn(CameraSpace::kIndex)).render(f)), 0.2f);
  EXPECT_GT(maxDifference(a, Renderer(*asl, setupIn(CameraSpace::kIndex)).render(f)), 0.2f);
}

// Azimuth 0, elevation 0 faces the subject: the rod (anterior, +y) points at the
// eye and so covers the image centre; the bump (the subject's right, +x) lies on the
// image's left, and the knob (superior) above the centre.
TEST(WorldSpace, AzimuthZeroFacesTheSubjectWithSuperiorUp) {
  test::TempDir dir;
  const auto file = build(dir, Storage{{2, 0, 1}, {true, false, true}});  // stored "IRP"
  FrameOptions f;
  f.camera = worldViews()[0];
  f.camera.width = f.camera.height = 96;
  const Image img = Renderer(*file, setupIn(CameraSpace::kWorld)).render(f);
  // Pixels per world voxel at zoom 1: the bounding sphere fits the image.
  const double diameter = glm::length(glm::dvec3(kWorldDims));
  const double px = 96.0 / diameter;
  const double cx = 47.5, cy = 47.5;  // the volume centre (10.5, 8.5, 6.5)
  auto alphaAt = [&](double worldX, double worldZ) {
    const int i = int(std::lround(cx - (worldX - 10.5) * px));  // right of subject: image left
    const int j = int(std::lround(cy - (worldZ - 6.5) * px));   // superior: image up
    return img.pixel(uint32_t(i), uint32_t(j))[3];
  };
  EXPECT_GT(alphaAt(16.5, 6), 0.5f) << "the bump on the subject's right is on the image's left";
  EXPECT_LT(alphaAt(1.5, 6), 0.1f) << "nothing as far out on the subject's left";
  EXPECT_GT(alphaAt(9, 13), 0.5f) << "the knob is above";
  EXPECT_LT(alphaAt(9, 0), 0.1f) << "nothing as far out below";
}

// octbuild --affine gives a raw volume its world: the object stored LPS, read raw
// with the LPS map, renders as the RAS file does.
TEST(WorldSpace, ARawVolumeTakesItsWorldFromTheAffineFlag) {
  test::TempDir dir;
  const Storage lps{{0, 1, 2}, {true, true, false}};
  const glm::u32vec3 d = lps.dims();
  const glm::dmat4 a = lps.affine();
  std::vector<uint8_t> v(size_t(d.x) * d.y * d.z);
  for (uint32_t z = 0; z < d.z; ++z)
    for (uint32_t y = 0; y < d.y; ++y)
      for (uint32_t x = 0; x < d.x; ++x)
        v[(size_t(z) * d.y + y) * d.x + x] = objectAt(glm::dvec3(a * glm::dvec4(x, y, z, 1)));
  test::writeFile(dir.file("lps.raw"), v);
  BuildFlags flags;
  flags.dims = std::to_string(d.x) + "," + std::to_string(d.y) + "," + std::to_string(d.z);
  std::string text;
  for (int r = 0; r < 3; ++r)
    for (int c = 0; c < 4; ++c) text += (text.empty() ? "" : ",") + std::to_string(a[c][r]);
  flags.affine = text;
  BuildOptions opt;
  opt.brickLog2 = 3;
  const std::string path = dir.file("lps.octv");
  buildOctreeVolume(*openVolume(dir.file("lps.raw"), volumeOverridesFromFlags(flags)), path, opt);
  const auto file = format::OctvFile::open(path);
  EXPECT_TRUE(file->world().oriented);
  const auto ras = build(dir, Storage{});
  for (const CameraSpec& c : worldViews()) {
    FrameOptions f;
    f.camera = c;
    EXPECT_LE(maxDifference(Renderer(*file, setupIn(CameraSpace::kWorld)).render(f),
                            Renderer(*ras, setupIn(CameraSpace::kWorld)).render(f)),
              kTolerance);
  }
}

// An oblique affine (a turn and anisotropic spacing): the world view equals the index
// view turned back by the same rotation, and the three raycasting paths still agree.
class ObliqueWorld : public testing::Test {
 protected:
  void SetUp() override {
    const glm::u32vec3 d(20, 16, 12);
    voxels_.resize(size_t(d.x) * d.y * d.z);
    for (uint32_t z = 0; z < d.z; ++z)
      for (uint32_t y = 0; y < d.y; ++y)
        for (uint32_t x = 0; x < d.x; ++x)
          voxels_[(size_t(z) * d.y + y) * d.x + x] = objectAt(glm::dvec3(x, y, z));
    test::MemorySource source(voxels_, d, VoxelType::kUInt8);
    test::setObliqueWorld(source.mutableInfo());
    BuildOptions opt;
    opt.brickLog2 = 3;
    const std::string path = dir_.file("oblique.octv");
    buildOctreeVolume(source, path, opt);
    file_ = format::OctvFile::open(path);
  }
  test::TempDir dir_;
  std::vector<uint8_t> voxels_;
  std::unique_ptr<format::OctvFile> file_;
};

TEST_F(ObliqueWorld, RendersWhatIndexSpaceRendersFromTheTurnedView) {
  Renderer world(*file_, setupIn(CameraSpace::kWorld));
  Renderer index(*file_, setupIn(CameraSpace::kIndex));
  for (const CameraSpec& c : test::hardViews(40, 4)) {
    FrameOptions a, b;
    a.camera = c;
    b.camera = test::obliqueTurnedBack(c);
    const Image wi = world.render(a), ii = index.render(b);
    EXPECT_LE(maxDifference(wi, ii), kTolerance) << test::describe(c);
  }
  // And it is not index space's own view.
  FrameOptions f;
  f.camera = worldViews()[0];
  f.camera.direction = glm::dvec3(0, -1, 0);
  EXPECT_GT(maxDifference(world.render(f), index.render(f)), 0.2f);
}

TEST_F(ObliqueWorld, TheRaycastingPathsAgreeOnAnObliqueGrid) {
  Renderer rc(*file_, setupIn(CameraSpace::kWorld, RcMethod::kTemplate));
  Renderer brute(*file_, setupIn(CameraSpace::kWorld, RcMethod::kBrute));
  Renderer ref(*file_, setupIn(CameraSpace::kWorld, RcMethod::kReference));
  for (const CameraSpec& c : test::hardViews(40, 6)) {
    FrameOptions f;
    f.camera = c;
    const Image a = rc.render(f);
    EXPECT_TRUE(identical(a, brute.render(f))) << test::describe(c);
    EXPECT_LE(maxDifference(a, ref.render(f)), kTolerance) << test::describe(c);
  }
}

// Texture mapping places its slices by the same grid: the oblique world view agrees
// with index space's turned view there too.
TEST_F(ObliqueWorld, TextureMappingFollowsTheWorldToo) {
  TmSetup s;
  s.transferFunction = TransferFunction::preset("surface", 0, 255);
  s.space = CameraSpace::kWorld;
  TmRenderer world(*file_, s);
  s.space = CameraSpace::kIndex;
  TmRenderer index(*file_, s);
  for (const CameraSpec& c : test::hardViews(40)) {
    FrameOptions a, b;
    a.camera = c;
    b.camera = test::obliqueTurnedBack(c);
    EXPECT_LE(maxDifference(world.render(a), index.render(b)), kTolerance) << test::describe(c);
  }
}

}  // namespace
}  // namespace octvol
