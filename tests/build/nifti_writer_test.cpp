// The NIfTI-1 writer: what it writes read back by our reader and by nibabel (when
// installed), the qform it derives, exportNifti over a built .octv, and that a
// failed write leaves the target as it was.
#include "lib/build/nifti_writer.h"

#include <gtest/gtest.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <glm/gtc/matrix_transform.hpp>
#include <limits>

#include "format/error.h"
#include "format/reader.h"
#include "format/voxel_type.h"
#include "lib/build/builder.h"
#include "lib/build/export.h"
#include "tests/memory_source.h"
#include "tests/test_util.h"
#include "tests/volume/source_test_util.h"

namespace octvol {
namespace {

using test::contains;
using test::messageOf;

// Voxels whose bytes are random, except that float32 ones are finite numbers (a NaN
// would still round-trip bit for bit, but nibabel's comparisons treat it apart).
std::vector<uint8_t> voxelsFor(const glm::u32vec3& dims, format::VoxelType type, uint64_t seed) {
  const size_t n = size_t(dims.x) * dims.y * dims.z;
  std::vector<uint8_t> bytes = test::randomBytes(n * format::voxelBytes(type), seed);
  if (type == format::VoxelType::kFloat32)
    for (size_t i = 0; i < n; ++i) {
      const float f = float(int32_t(i * 2654435761u % 20001) - 10000) * 0.125f;
      std::memcpy(bytes.data() + 4 * i, &f, 4);
    }
  return bytes;
}

// A fill callback over voxels in memory that checks it is asked for adjacent slabs.
struct Filler {
  const std::vector<uint8_t>& voxels;
  uint64_t sliceBytes;
  uint32_t next = 0;
  void operator()(uint32_t z0, uint32_t nz, void* dst) {
    EXPECT_EQ(z0, next);
    next = z0 + nz;
    std::memcpy(dst, voxels.data() + z0 * sliceBytes, nz * sliceBytes);
  }
};

void writeFrom(const std::string& path, const NiftiWriteHeader& h,
               const std::vector<uint8_t>& voxels, NiftiWriteOptions options = {}) {
  Filler filler{voxels, uint64_t(h.dims.x) * h.dims.y * format::voxelBytes(h.type)};
  writeNifti1(path, h, std::ref(filler), options);
  EXPECT_EQ(filler.next, h.dims.z);
}

// Index to world: an oblique rotation, a flip, the spacing, a translation.
glm::dmat4 obliqueAffine(const glm::dvec3& spacing, bool flip) {
  glm::dmat4 m = glm::translate(glm::dmat4(1.0), glm::dvec3(-90.5, 20.25, 13));
  m = glm::rotate(m, 0.4, glm::normalize(glm::dvec3(1, -2, 0.5)));
  m = glm::scale(m, spacing * glm::dvec3(1, 1, flip ? -1 : 1));
  return m;
}

void expectNear(const glm::dmat4& got, const glm::dmat4& want, double tolerance) {
  for (int c = 0; c < 4; ++c)
    for (int r = 0; r < 4; ++r)
      EXPECT_NEAR(got[c][r], want[c][r], tolerance) << "row " << r << " column " << c;
}

int16_t headerShort(const std::string& path, size_t offset) {
  const std::vector<uint8_t> bytes = test::readFile(path);
  int16_t v;
  std::memcpy(&v, bytes.data() + offset, 2);
  return v;
}

// Turns a plain little-endian file's sform off, so that readers fall back to its qform.
void dropSform(const std::string& path) {
  std::vector<uint8_t> bytes = test::readFile(path);
  bytes[254] = bytes[255] = 0;
  test::writeFile(path, bytes);
}

constexpr format::VoxelType kTypes[] = {format::VoxelType::kUInt8, format::VoxelType::kUInt16,
                                        format::VoxelType::kInt16, format::VoxelType::kFloat32};

TEST(NiftiWriter, ReadsBackThroughOurReaderInEveryTypeOrderAndCompression) {
  test::TempDir dir;
  const glm::u32vec3 dims{7, 5, 9};
  const glm::dvec3 spacing(0.75, 1.5, 2.25);
  uint64_t seed = 3;
  for (format::VoxelType type : kTypes) {
    for (ByteOrder order : {ByteOrder::kLittle, ByteOrder::kBig}) {
      for (const char* name : {"w.nii", "w.nii.gz", "W.NII.GZ"}) {
        for (uint32_t slab : {0u, 1u, 4u}) {
          SCOPED_TRACE(std::string(format::voxelTypeName(type)) + " " + name +
                       (order == ByteOrder::kBig ? " big" : " little") + " slab " +
                       std::to_string(slab));
          const std::vector<uint8_t> voxels = voxelsFor(dims, type, ++seed);
          NiftiWriteHeader h;
          h.dims = dims;
          h.type = type;
          h.spacing = spacing;
          h.sclSlope = 0.5;
          h.sclInter = -3;
          h.spaceUnit = SpaceUnit::kMillimetre;
          h.affine = obliqueAffine(spacing, seed % 2 == 0);
          NiftiWriteOptions options;
          options.byteOrder = order;
          options.slabSlices = slab;
          options.overwrite = true;
          const std::string path = dir.file(name);
          writeFrom(path, h, voxels, options);

          auto src = openNiftiVolume(path);
          const VolumeInfo& info = src->info();
          EXPECT_EQ(info.format, "NIfTI-1");
          EXPECT_EQ(info.dims, dims);
          EXPECT_EQ(info.type, type);
          EXPECT_EQ(info.spacing, glm::dvec3(glm::vec3(spacing)));
          EXPECT_EQ(info.sclSlope, 0.5);
          EXPECT_EQ(info.sclInter, -3.0);
          EXPECT_EQ(info.spaceUnit, SpaceUnit::kMillimetre);
          EXPECT_EQ(info.affineSource, "sform");
          ASSERT_TRUE(info.affine.has_value());
          expectNear(*info.affine, *h.affine, 1e-4);
          EXPECT_EQ(test::readAll(*src, 2), voxels);
        }
      }
    }
  }
}

TEST(NiftiWriter, QformEncodesTheSameAffineWhenItIsARotation) {
  test::TempDir dir;
  const glm::u32vec3 dims{3, 4, 5};
  const std::vector<uint8_t> voxels = voxelsFor(dims, format::VoxelType::kUInt8, 1);
  const glm::dvec3 spacing(0.9, 1.1, 3);
  const std::pair<const char*, glm::dmat4> cases[] = {
      {"oblique", obliqueAffine(spacing, false)},
      {"oblique, flipped", obliqueAffine(spacing, true)},
      {"axis-aligned", glm::scale(glm::dmat4(1.0), spacing)},
      // 180 degrees about y: the quaternion's a is 0.
      {"half turn", glm::scale(glm::rotate(glm::dmat4(1.0), M_PI, glm::dvec3(0, 1, 0)), spacing)},
      // LAS, as FSL writes: x flipped, which qfac puts on z with a half turn.
      {"x flipped", glm::scale(glm::dmat4(1.0), spacing * glm::dvec3(-1, 1, 1))},
  };
  for (const auto& [what, affine] : cases) {
    SCOPED_TRACE(what);
    NiftiWriteHeader h;
    h.dims = dims;
    h.spacing = spacing;
    h.affine = affine;
    const std::string path = dir.file("q.nii");
    NiftiWriteOptions options;
    options.overwrite = true;
    writeFrom(path, h, voxels, options);
    EXPECT_EQ(headerShort(path, 252), 2);  // qform_code: aligned
    EXPECT_EQ(headerShort(path, 254), 2);  // sform_code: aligned
    dropSform(path);
    auto src = openNiftiVolume(path);
    EXPECT_EQ(src->info().affineSource, "qform");
    ASSERT_TRUE(src->info().affine.has_value());
    expectNear(*src->info().affine, affine, 1e-5);
  }
}

TEST(NiftiWriter, NoQformForAShearOrColumnsThatDisagreeWithTheSpacing) {
  test::TempDir dir;
  const glm::u32vec3 dims{2, 2, 2};
  const std::vector<uint8_t> voxels(8, 9);
  glm::dmat4 shear(1.0);
  shear[1][0] = 0.3;                                                        // x grows with j
  glm::dmat4 stretched = glm::scale(glm::dmat4(1.0), glm::dvec3(1, 2, 1));  // spacing is 1
  for (const glm::dmat4& affine : {shear, stretched}) {
    NiftiWriteHeader h;
    h.dims = dims;
    h.affine = affine;
    const std::string path = dir.file("s.nii");
    NiftiWriteOptions options;
    options.overwrite = true;
    writeFrom(path, h, voxels, options);
    EXPECT_EQ(headerShort(path, 252), 0);  // no qform
    EXPECT_EQ(headerShort(path, 254), 2);
    expectNear(*openNiftiVolume(path)->info().affine, affine, 1e-6);
    EXPECT_FALSE(niftiQuaternion(affine, glm::dvec3(1)).valid);
  }
}

TEST(NiftiWriter, WithoutAnAffineNoOrientationIsWritten) {
  test::TempDir dir;
  NiftiWriteHeader h;
  h.dims = {2, 3, 4};
  h.spacing = glm::dvec3(2, 3, 4);
  const std::string path = dir.file("n.nii.gz");
  writeFrom(path, h, std::vector<uint8_t>(24, 1));
  auto src = openNiftiVolume(path);
  EXPECT_FALSE(src->info().affine.has_value());
  EXPECT_EQ(src->info().spacing, glm::dvec3(2, 3, 4));
  EXPECT_EQ(src->info().spaceUnit, SpaceUnit::kUnknown);
}

TEST(NiftiWriter, RefusalsAndFailuresLeaveTheTargetAsItWas) {
  test::TempDir dir;
  const std::string path = dir.file("t.nii.gz");
  auto onlyTarget = [&](bool targetExists) {
    size_t n = 0;
    for (const auto& e : std::filesystem::directory_iterator(dir.path())) {
      (void)e;
      ++n;
    }
    EXPECT_EQ(n, targetExists ? 1u : 0u) << "a temporary was left behind";
    EXPECT_EQ(std::filesystem::exists(path), targetExists);
  };
  NiftiWriteHeader good;
  good.dims = {2, 2, 2};
  const std::vector<uint8_t> voxels(8, 5);

  auto refused = [&](NiftiWriteHeader h, const char* part) {
    const std::string msg = messageOf<InputError>([&] { writeFrom(path, h, voxels); });
    EXPECT_TRUE(contains(msg, part)) << msg;
    EXPECT_TRUE(contains(msg, "t.nii.gz")) << msg;
    onlyTarget(false);
  };
  NiftiWriteHeader h = good;
  h.dims = {40000, 1, 1};
  refused(h, "32767");
  h = good;
  h.spacing.y = 0;
  refused(h, "spacing");
  h = good;
  h.spacing.z = std::numeric_limits<double>::quiet_NaN();
  refused(h, "spacing");
  h = good;
  h.sclSlope = std::numeric_limits<double>::infinity();
  refused(h, "scaling");
  h = good;
  h.affine = glm::dmat4(1.0);
  (*h.affine)[2][1] = std::numeric_limits<double>::quiet_NaN();
  refused(h, "NaN");
  h.affine = glm::dmat4(1.0);
  (*h.affine)[0][3] = 0.5;
  refused(h, "bottom row");
  h.affine = glm::dmat4(1.0);
  (*h.affine)[2] = glm::dvec4(0);
  (*h.affine)[3][3] = 1;
  refused(h, "singular");
  h.affine = glm::dmat4(1e39);
  (*h.affine)[3][3] = 1;
  refused(h, "out-of-range");

  NiftiWriteOptions badLevel;
  badLevel.gzipLevel = 12;
  EXPECT_THROW(writeFrom(path, good, voxels, badLevel), UsageError);
  onlyTarget(false);

  // A callback that fails part way: nothing appears.
  NiftiWriteOptions thin;
  thin.slabSlices = 1;
  EXPECT_THROW(writeNifti1(
                   path, good,
                   [](uint32_t z0, uint32_t, void*) {
                     if (z0 == 1) throw InputError("the source failed");
                   },
                   thin),
               InputError);
  onlyTarget(false);

  // An existing target is replaced only when allowed.
  writeFrom(path, good, voxels);
  const std::vector<uint8_t> before = test::readFile(path);
  NiftiWriteHeader other = good;
  other.spacing = glm::dvec3(3);
  EXPECT_THROW(writeFrom(path, other, voxels), IoError);
  EXPECT_EQ(test::readFile(path), before);
  onlyTarget(true);
  NiftiWriteOptions overwrite;
  overwrite.overwrite = true;
  writeFrom(path, other, voxels, overwrite);
  EXPECT_EQ(openNiftiVolume(path)->info().spacing, glm::dvec3(3));
  onlyTarget(true);
}

TEST(NiftiWriter, ExportNiftiGivesBackTheBuiltVolume) {
  test::TempDir dir;
  const glm::u32vec3 dims{37, 20, 45};  // several brick layers, the last one partial
  std::vector<uint16_t> v(size_t(dims.x) * dims.y * dims.z);
  for (size_t i = 0; i < v.size(); ++i) v[i] = uint16_t((i * 37) % 4000);
  test::MemorySource src(v, dims, VoxelType::kUInt16);
  buildOctreeVolume(src, dir.file("v.octv"), {});
  auto file = format::OctvFile::open(dir.file("v.octv"));
  const glm::dmat4 affine = obliqueAffine(glm::dvec3(1.0), true);
  for (const char* name : {"e.nii", "e.nii.gz"}) {
    for (ByteOrder order : {ByteOrder::kLittle, ByteOrder::kBig}) {
      SCOPED_TRACE(name);
      ExportOptions options;
      options.byteOrder = order;
      options.overwrite = true;
      double last = 0;
      options.progress = [&](double f) {
        EXPECT_GT(f, last);
        last = f;
      };
      exportNifti(*file, dir.file(name), options, affine, SpaceUnit::kMillimetre);
      EXPECT_EQ(last, 1.0);
      auto back = openNiftiVolume(dir.file(name));
      EXPECT_EQ(back->info().dims, dims);
      EXPECT_EQ(back->info().type, VoxelType::kUInt16);
      EXPECT_EQ(back->info().spaceUnit, SpaceUnit::kMillimetre);
      expectNear(*back->info().affine, affine, 1e-5);
      EXPECT_TRUE(test::readAll(*back, 7) == src.bytes());
    }
  }
  exportNifti(*file, dir.file("plain.nii"), {}, std::nullopt, SpaceUnit::kUnknown);
  EXPECT_FALSE(openNiftiVolume(dir.file("plain.nii"))->info().affine.has_value());
}

// ---- nibabel ----

bool haveNibabel() { return test::run("/usr/bin/python3 -c 'import nibabel'").exitCode == 0; }

// Checks one written file with nibabel: voxels (unscaled, against a raw copy), the
// affine it picks (sform), the qform alone, zooms, scaling and units.
constexpr const char* kCheckScript = R"(
import sys, numpy as np, nibabel as nib
failed = False
for line in open(sys.argv[1]):
    args = line.split()
    path, raw, dtype, nx, ny, nz = args[0:6]
    want = np.array([float(v) for v in args[6:22]]).reshape(4, 4)
    qform_code = int(args[22])
    img = nib.load(path)
    h = img.header
    data = np.asanyarray(img.dataobj.get_unscaled())
    ref = np.fromfile(raw, dtype=np.dtype(dtype).newbyteorder('<'))
    ref = ref.reshape(int(nz), int(ny), int(nx)).transpose(2, 1, 0)
    problems = []
    if data.shape != ref.shape: problems.append('shape %s' % (data.shape,))
    elif not np.array_equal(data, ref): problems.append('voxels differ')
    if not np.allclose(img.affine, want, atol=1e-4): problems.append('affine\n%s' % img.affine)
    if int(h['sform_code']) != 2: problems.append('sform_code %d' % h['sform_code'])
    if int(h['qform_code']) != qform_code: problems.append('qform_code %d' % h['qform_code'])
    if qform_code and not np.allclose(h.get_qform(), want, atol=1e-4):
        problems.append('qform\n%s' % h.get_qform())
    if h.get_xyzt_units()[0] != 'mm': problems.append('units %s' % (h.get_xyzt_units(),))
    # nibabel moves the scaling from the header to the array proxy.
    if (img.dataobj.slope, img.dataobj.inter) != (0.5, -3.0):
        problems.append('scaling %s %s' % (img.dataobj.slope, img.dataobj.inter))
    for p in problems: print('%s: %s' % (path, p))
    failed = failed or bool(problems)
print('failed' if failed else 'ok')
sys.exit(1 if failed else 0)
)";

TEST(NiftiWriter, NibabelReadsTheSameVoxelsAndAffine) {
  if (!haveNibabel()) GTEST_SKIP() << "nibabel is not installed for /usr/bin/python3";
  test::TempDir dir;
  const std::string script = dir.file("check.py"), manifest = dir.file("files.txt");
  std::ofstream(script) << kCheckScript;
  std::ofstream list(manifest);
  const glm::u32vec3 dims{6, 4, 5};
  const glm::dvec3 spacing(0.5, 1.25, 2);
  glm::dmat4 shear = glm::scale(glm::dmat4(1.0), spacing);
  shear[1][0] = 0.2;
  const std::pair<glm::dmat4, int> affines[] = {
      {obliqueAffine(spacing, false), 2}, {obliqueAffine(spacing, true), 2}, {shear, 0}};
  const char* dtypes[] = {"u1", "u2", "i2", "f4"};
  uint64_t seed = 50;
  int n = 0;
  // Every combination written first, then one Python run checks them all.
  for (int t = 0; t < 4; ++t) {
    for (const auto& [affine, qformCode] : affines) {
      for (ByteOrder order : {ByteOrder::kLittle, ByteOrder::kBig}) {
        for (const char* ext : {".nii", ".nii.gz"}) {
          char stem[16];
          std::snprintf(stem, sizeof stem, "n%d", ++n);
          const std::string name = dir.file(stem + std::string(ext));
          const std::string raw = dir.file(stem + std::string(".raw"));
          const std::vector<uint8_t> voxels = voxelsFor(dims, kTypes[t], ++seed);
          test::writeFile(raw, voxels);
          NiftiWriteHeader h;
          h.dims = dims;
          h.type = kTypes[t];
          h.spacing = spacing;
          h.sclSlope = 0.5;
          h.sclInter = -3;
          h.spaceUnit = SpaceUnit::kMillimetre;
          h.affine = affine;
          NiftiWriteOptions options;
          options.byteOrder = order;
          writeFrom(name, h, voxels, options);
          list << name << " " << raw << " " << dtypes[t] << " " << dims.x << " " << dims.y << " "
               << dims.z;
          for (int r = 0; r < 4; ++r)
            for (int c = 0; c < 4; ++c) {
              char v[40];
              std::snprintf(v, sizeof v, " %.17g", affine[c][r]);
              list << v;
            }
          list << " " << qformCode << "\n";
        }
      }
    }
  }
  list.close();
  const test::RunResult r = test::run("/usr/bin/python3 " + script + " " + manifest);
  EXPECT_EQ(r.exitCode, 0) << r.out;
  EXPECT_TRUE(contains(r.out, "ok")) << r.out;
}

}  // namespace
}  // namespace octvol
