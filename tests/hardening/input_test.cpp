// octbuild's input side, run as the tool: every input flag is honoured or refused
// (never dropped); +-Inf follows NaN under --nan; an HDF5 virtual dataset with a
// missing source is refused; and NIfTI files are read by content (gzip or not,
// single file or .hdr/.img pair, Analyze 7.5), with messages that name the real cause
// (bad pixdim, vox_offset past the end, truncation, dims that do not fit the data).
// Every input is written here.
#include <gtest/gtest.h>
#include <hdf5.h>
#include <zlib.h>

#include <cmath>
#include <cstring>
#include <filesystem>
#include <limits>
#include <string>
#include <vector>

#include "format/hdf5_util.h"
#include "format/reader.h"
#include "tests/hardening/process.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

namespace fs = std::filesystem;

bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

std::string quoted(const std::string& s) { return "'" + s + "'"; }

// octbuild with these arguments (each quoted), from the folder `cwd` when given.
test::RunResult octbuild(const std::vector<std::string>& args, const std::string& cwd = "") {
  std::string cmd = cwd.empty() ? "" : "cd " + quoted(cwd) + " && ";
  cmd += quoted(test::tool("octbuild"));
  for (const std::string& a : args) cmd += " " + quoted(a);
  return test::run(cmd);
}

// The voxels of level `level` of an .octv, through octbuild export.
std::vector<uint8_t> exported(const std::string& octv, const std::string& raw, int level = 0) {
  const test::RunResult r =
      octbuild({"export", octv, "-o", raw, "--level", std::to_string(level), "-f", "-q"});
  EXPECT_EQ(r.exitCode, 0) << r.out;
  return test::readFile(raw);
}

// ---- NIfTI headers ----

struct Nifti {
  int16_t dim[3] = {4, 4, 4};
  int16_t datatype = 2;  // uint8
  float pixdim[3] = {1, 1, 1};
  float voxOffset = 352;
  const char* magic = "n+1";  // "ni1", or "" for Analyze 7.5 (no magic)
};

// The 348-byte header, padded with zeros to vox_offset for a single file.
std::vector<uint8_t> headerBytes(const Nifti& n) {
  const bool single = std::strcmp(n.magic, "n+1") == 0;
  const bool sane = std::isfinite(n.voxOffset) && n.voxOffset >= 352 && n.voxOffset < 1e6;
  std::vector<uint8_t> h(single ? (sane ? size_t(n.voxOffset) : 352) : 348, 0);
  auto put = [&](size_t at, const void* v, size_t bytes) { std::memcpy(h.data() + at, v, bytes); };
  const int32_t size = 348;
  put(0, &size, 4);
  const int16_t dims[8] = {3, n.dim[0], n.dim[1], n.dim[2], 1, 1, 1, 1};
  put(40, dims, 16);
  put(70, &n.datatype, 2);
  const float pixdim[8] = {1, n.pixdim[0], n.pixdim[1], n.pixdim[2], 1, 1, 1, 1};
  put(76, pixdim, 32);
  put(108, &n.voxOffset, 4);
  const float slope = 1;
  put(112, &slope, 4);
  std::memcpy(h.data() + 344, n.magic, std::strlen(n.magic));
  return h;
}

std::vector<uint8_t> gzipped(const std::vector<uint8_t>& bytes) {
  const std::string tmp =
      (fs::temp_directory_path() / ("octvol-gz-" + std::to_string(getpid()))).string();
  gzFile gz = gzopen(tmp.c_str(), "wb6");
  EXPECT_NE(gz, nullptr);
  EXPECT_EQ(gzwrite(gz, bytes.data(), unsigned(bytes.size())), int(bytes.size()));
  EXPECT_EQ(gzclose(gz), Z_OK);
  std::vector<uint8_t> out = test::readFile(tmp);
  fs::remove(tmp);
  return out;
}

std::vector<uint8_t> concat(std::vector<uint8_t> a, const std::vector<uint8_t>& b) {
  a.insert(a.end(), b.begin(), b.end());
  return a;
}

float headerSpacing(const std::string& octv, int axis) {
  return float(format::OctvFile::open(octv)->header().spacing[axis]);
}

// ---- 1. Flags: honoured or refused ----

TEST(InputHardening, SpacingOverridesNiftiAndHdf5EvenAtTheDefaultValue) {
  test::TempDir dir;
  const std::vector<uint8_t> voxels = test::randomBytes(64, 1);
  Nifti n;
  n.pixdim[0] = n.pixdim[1] = n.pixdim[2] = 2;
  test::writeFile(dir.file("a.nii"), concat(headerBytes(n), voxels));
  test::writeFile(dir.file("a.nii.gz"), gzipped(concat(headerBytes(n), voxels)));
  {
    h5::quietErrors();
    h5::Handle f = h5::ownFile(
        H5Fcreate(dir.file("a.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), "a.h5");
    const hsize_t shape[3] = {4, 4, 4}, three = 3;
    h5::Handle space = h5::ownSpace(H5Screate_simple(3, shape, nullptr), "space");
    h5::Handle ds = h5::ownDataset(
        H5Dcreate2(f, "/v", H5T_STD_U8LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "v");
    h5::check(H5Dwrite(ds, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, voxels.data()), "w");
    h5::Handle aspace = h5::ownSpace(H5Screate_simple(1, &three, nullptr), "aspace");
    h5::Handle attr = h5::ownAttr(
        H5Acreate2(ds, "spacing", H5T_IEEE_F64LE, aspace, H5P_DEFAULT, H5P_DEFAULT), "spacing");
    const double two[3] = {2, 2, 2};
    h5::check(H5Awrite(attr, H5T_NATIVE_DOUBLE, two), "spacing");
  }
  for (const std::string& in :
       {dir.file("a.nii"), dir.file("a.nii.gz"), dir.file("a.h5") + ":/v"}) {
    SCOPED_TRACE(in);
    const std::string out = dir.file("o.octv");
    test::RunResult r = octbuild({in, "-o", out, "-f", "-q"});
    ASSERT_EQ(r.exitCode, 0) << r.out;
    EXPECT_EQ(headerSpacing(out, 0), 2.0f);  // the file's, without the flag
    for (const char* given : {"1,1,1", "0.5,1,3"}) {
      r = octbuild({in, "-o", out, "-f", "-q", "--spacing", given});
      ASSERT_EQ(r.exitCode, 0) << r.out;
      EXPECT_EQ(headerSpacing(out, 0), given[0] == '1' ? 1.0f : 0.5f) << given;
      EXPECT_EQ(headerSpacing(out, 2), given[0] == '1' ? 1.0f : 3.0f) << given;
    }
  }
}

TEST(InputHardening, RawOnlyFlagsAreRefusedForNiftiAndHdf5EvenAtTheDefaultValue) {
  test::TempDir dir;
  const std::vector<uint8_t> voxels = test::randomBytes(4 * 5 * 6, 2);
  Nifti n;
  n.dim[0] = 4, n.dim[1] = 5, n.dim[2] = 6;
  test::writeFile(dir.file("x.nii.gz"), gzipped(concat(headerBytes(n), voxels)));
  {
    h5::quietErrors();
    h5::Handle f = h5::ownFile(
        H5Fcreate(dir.file("x.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), "x.h5");
    const hsize_t shape[3] = {6, 5, 4};
    h5::Handle space = h5::ownSpace(H5Screate_simple(3, shape, nullptr), "space");
    h5::Handle ds = h5::ownDataset(
        H5Dcreate2(f, "/v", H5T_STD_U8LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "v");
    h5::check(H5Dwrite(ds, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, voxels.data()), "w");
  }
  const std::string out = dir.file("o.octv");
  const std::vector<std::vector<std::string>> flags = {
      {"--dims", "4,5,6"}, {"--type", "uint8"}, {"--endian", "little"}, {"--header", "0"}};
  for (const std::string& in : {dir.file("x.nii.gz"), dir.file("x.h5") + ":/v"})
    for (const std::vector<std::string>& flag : flags) {
      SCOPED_TRACE(in + " " + flag[0]);
      const test::RunResult r = octbuild({in, flag[0], flag[1], "-o", out, "-q"});
      EXPECT_EQ(r.exitCode, 1) << r.out;
      EXPECT_TRUE(contains(r.out, flag[0] + " applies to raw input only")) << r.out;
      EXPECT_TRUE(contains(r.out, in)) << r.out;
      if (flag[0] == "--dims") {
        EXPECT_TRUE(contains(r.out, "(4x5x6)")) << r.out;
      }
      EXPECT_FALSE(fs::exists(out));
    }
  // An integer volume holds no NaN or Inf: --nan is accepted there and changes nothing.
  const test::RunResult r = octbuild({dir.file("x.nii.gz"), "--nan", "empty", "-o", out, "-q"});
  EXPECT_EQ(r.exitCode, 0) << r.out;
}

// ---- 2. Inf follows NaN ----

// A float volume of 16^3 in [0, 10) with a few voxels replaced by `odd` (Inf, -Inf or
// NaN), some of them next to voxels below the range 5:10 tested below.
std::vector<float> floatVolume(float odd, std::vector<size_t>& where) {
  std::vector<float> v(16 * 16 * 16);
  const std::vector<uint8_t> r = test::randomBytes(v.size(), 3);
  for (size_t i = 0; i < v.size(); ++i) v[i] = float(r[i] % 100) / 10.0f;
  where = {3 + 16 * (1 + 16 * 2), 100, 1234, 2048, 4000};
  for (size_t i : where) v[i] = (i == 2048 && !std::isnan(odd)) ? -odd : odd;
  return v;
}

TEST(InputHardening, InfIsRejectedLikeNaNNamingTheFirstOne) {
  test::TempDir dir;
  const float inf = std::numeric_limits<float>::infinity();
  for (float odd : {inf, -inf}) {
    std::vector<size_t> where;
    const std::vector<float> v = floatVolume(odd, where);
    test::writeFile(dir.file("f.raw"), v.data(), v.size() * 4);
    const std::string out = dir.file("o.octv");
    const test::RunResult r =
        octbuild({dir.file("f.raw"), "--dims", "16,16,16", "--type", "float32", "-o", out, "-q"});
    EXPECT_EQ(r.exitCode, 2) << r.out;
    EXPECT_TRUE(contains(r.out, "holds Inf voxels")) << r.out;
    EXPECT_TRUE(contains(r.out, "5 infinite")) << r.out;
    EXPECT_TRUE(contains(r.out, "the first at x 4, y 6, z 0")) << r.out;
    EXPECT_TRUE(contains(r.out, "--nan empty")) << r.out;
    EXPECT_FALSE(fs::exists(out));
  }
}

TEST(InputHardening, InfUnderNanEmptyIsStoredLosslesslyAndTreatedExactlyAsNaN) {
  test::TempDir dir;
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<size_t> where;
  const std::vector<float> withInf = floatVolume(inf, where);
  const std::vector<float> withNan = floatVolume(std::numeric_limits<float>::quiet_NaN(), where);
  test::writeFile(dir.file("inf.raw"), withInf.data(), withInf.size() * 4);
  test::writeFile(dir.file("nan.raw"), withNan.data(), withNan.size() * 4);
  for (const char* name : {"inf", "nan"}) {
    const test::RunResult r =
        octbuild({dir.file(std::string(name) + ".raw"), "--dims", "16,16,16", "--type", "float32",
                  "--nan", "empty", "--brick", "8", "--levels", "3", "--range", "all=0:10",
                  "--range", "high=5:10", "-o", dir.file(std::string(name) + ".octv"), "-q"});
    ASSERT_EQ(r.exitCode, 0) << r.out;
  }
  const auto a = format::OctvFile::open(dir.file("inf.octv"));
  const auto b = format::OctvFile::open(dir.file("nan.octv"));
  EXPECT_EQ(a->header().nanVoxels, 5u);
  EXPECT_TRUE(std::isfinite(a->header().valueMin) && std::isfinite(a->header().valueMax));
  EXPECT_GE(a->header().valueMin, 0.0);
  EXPECT_LT(a->header().valueMax, 10.0);
  // Level 0 keeps the Inf voxels bit for bit.
  const std::vector<uint8_t> level0 = exported(dir.file("inf.octv"), dir.file("inf0.raw"));
  ASSERT_EQ(level0.size(), withInf.size() * 4);
  EXPECT_EQ(std::memcmp(level0.data(), withInf.data(), level0.size()), 0);
  // Every level: nodes, selections and coarser voxels as for NaN in the same places.
  ASSERT_EQ(a->levelCount(), b->levelCount());
  for (int k = 0; k < a->levelCount(); ++k) {
    SCOPED_TRACE("level " + std::to_string(k));
    const format::OctvFile& la = a->levelOf(k);
    const format::OctvFile& lb = b->levelOf(k);
    EXPECT_EQ(la.header().valueMin, lb.header().valueMin);
    EXPECT_EQ(la.header().valueMax, lb.header().valueMax);
    ASSERT_EQ(la.nodes().size(), lb.nodes().size());
    for (size_t i = 0; i < la.nodes().size(); ++i) {
      const format::Node &na = la.nodes()[i], &nb = lb.nodes()[i];
      EXPECT_TRUE(na.flags == nb.flags &&
                  (na.min == nb.min || (na.min != na.min && nb.min != nb.min)) &&
                  (na.max == nb.max || (na.max != na.max && nb.max != nb.max)))
          << "node " << i;
    }
    ASSERT_EQ(la.selections().size(), lb.selections().size());
    for (size_t s = 0; s < la.selections().size(); ++s) {
      const auto ba = la.blocks(la.selections()[s]), bb = lb.blocks(lb.selections()[s]);
      ASSERT_EQ(ba.size(), bb.size()) << "selection " << s;
      EXPECT_EQ(std::memcmp(ba.data(), bb.data(), ba.size_bytes()), 0) << "selection " << s;
      EXPECT_EQ(la.selections()[s].nonEmptyVoxels, lb.selections()[s].nonEmptyVoxels);
    }
    if (k == 0) continue;
    const std::vector<uint8_t> ea = exported(dir.file("inf.octv"), dir.file("ia.raw"), k);
    const std::vector<uint8_t> eb = exported(dir.file("nan.octv"), dir.file("ib.raw"), k);
    ASSERT_EQ(ea.size(), eb.size());
    for (size_t i = 0; i < ea.size() / 4; ++i) {
      float fa, fb;
      std::memcpy(&fa, ea.data() + 4 * i, 4);
      std::memcpy(&fb, eb.data() + 4 * i, 4);
      EXPECT_TRUE(std::isfinite(fa) ? fa == fb : !std::isfinite(fb)) << "voxel " << i;
    }
  }
}

// ---- 3. HDF5 virtual datasets ----

TEST(InputHardening, VirtualDatasetWithAMissingSourceFileIsRefused) {
  test::TempDir dir;
  const std::vector<uint8_t> voxels = test::randomBytes(8 * 8 * 8, 4);
  h5::quietErrors();
  const hsize_t shape[3] = {8, 8, 8};
  {
    h5::Handle f = h5::ownFile(
        H5Fcreate(dir.file("source.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), "src");
    h5::Handle space = h5::ownSpace(H5Screate_simple(3, shape, nullptr), "space");
    h5::Handle ds = h5::ownDataset(
        H5Dcreate2(f, "/data", H5T_STD_U8LE, space, H5P_DEFAULT, H5P_DEFAULT, H5P_DEFAULT), "data");
    h5::check(H5Dwrite(ds, H5T_NATIVE_UINT8, H5S_ALL, H5S_ALL, H5P_DEFAULT, voxels.data()), "w");
  }
  {
    h5::Handle f = h5::ownFile(
        H5Fcreate(dir.file("vds.h5").c_str(), H5F_ACC_TRUNC, H5P_DEFAULT, H5P_DEFAULT), "vds");
    h5::Handle vspace = h5::ownSpace(H5Screate_simple(3, shape, nullptr), "vspace");
    h5::Handle sspace = h5::ownSpace(H5Screate_simple(3, shape, nullptr), "sspace");
    h5::Handle dcpl = h5::ownPlist(H5Pcreate(H5P_DATASET_CREATE), "dcpl");
    // Relative, as HDF5 resolves it: beside the virtual file.
    h5::check(H5Pset_virtual(dcpl, vspace, "source.h5", "/data", sspace), "mapping");
    h5::Handle ds = h5::ownDataset(
        H5Dcreate2(f, "/v", H5T_STD_U8LE, vspace, H5P_DEFAULT, dcpl, H5P_DEFAULT), "v");
  }
  const std::string out = dir.file("o.octv");
  // With its source present (and the tool run from elsewhere) it builds the source's voxels.
  test::RunResult r = octbuild({dir.file("vds.h5") + ":/v", "-o", out, "-q"}, "/");
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_EQ(exported(out, dir.file("o.raw")), voxels);
  fs::remove(out);
  fs::remove(out + ".xdmf");  // its sidecar, an output too

  fs::remove(dir.file("source.h5"));
  r = octbuild({dir.file("vds.h5") + ":/v", "-o", out, "-q"}, "/");
  EXPECT_EQ(r.exitCode, 2) << r.out;
  EXPECT_TRUE(contains(r.out, "virtual dataset")) << r.out;
  EXPECT_TRUE(contains(r.out, "source.h5")) << r.out;
  EXPECT_FALSE(fs::exists(out));
}

// ---- 4. Messages that name the cause ----

TEST(InputHardening, BadPixdimIsRefusedAtBuildTimeUnlessSpacingIsGiven) {
  test::TempDir dir;
  const std::vector<uint8_t> voxels = test::randomBytes(64, 5);
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  const std::string out = dir.file("o.octv");
  // Zero, NaN, Inf, absurdly small, and one axis so much finer than the volume is long
  // that the renderer's default step could not cross it (4 * 1 / 1e-7 samples).
  for (float bad : {0.0f, nan, inf, 1e-30f, 1e-7f}) {
    SCOPED_TRACE(bad);
    Nifti n;
    n.pixdim[2] = bad;
    test::writeFile(dir.file("p.nii"), concat(headerBytes(n), voxels));
    test::RunResult r = octbuild({dir.file("p.nii"), "-o", out, "-q", "-f"});
    EXPECT_EQ(r.exitCode, 2) << r.out;
    EXPECT_TRUE(contains(r.out, "pixdim")) << r.out;
    EXPECT_TRUE(contains(r.out, "--spacing")) << r.out;
    EXPECT_FALSE(contains(r.out, "--step")) << r.out;
    r = octbuild({dir.file("p.nii"), "-o", out, "-q", "-f", "--spacing", "1,1,1"});
    EXPECT_EQ(r.exitCode, 0) << r.out;
  }
  // A fine axis within the bound is a spacing like any other.
  Nifti n;
  n.pixdim[2] = 1e-5f;
  test::writeFile(dir.file("p.nii"), concat(headerBytes(n), voxels));
  const test::RunResult r = octbuild({dir.file("p.nii"), "-o", out, "-q", "-f"});
  EXPECT_EQ(r.exitCode, 0) << r.out;
  // And --spacing itself is held to the same bounds.
  const test::RunResult s =
      octbuild({dir.file("p.nii"), "-o", out, "-q", "-f", "--spacing", "1,1,1e-30"});
  EXPECT_EQ(s.exitCode, 1) << s.out;
  EXPECT_TRUE(contains(s.out, "--spacing")) << s.out;
}

TEST(InputHardening, NiftiIsReadByContentWhateverTheName) {
  test::TempDir dir;
  const std::vector<uint8_t> voxels = test::randomBytes(64, 6);
  const std::vector<uint8_t> plain = concat(headerBytes(Nifti{}), voxels);
  test::writeFile(dir.file("gz-named.nii"), gzipped(plain));  // compressed, named .nii
  test::writeFile(dir.file("plain-named.nii.gz"), plain);     // plain, named .nii.gz
  test::writeFile(dir.file("no-extension"), gzipped(plain));  // any other name
  for (const char* name : {"gz-named.nii", "plain-named.nii.gz", "no-extension"}) {
    SCOPED_TRACE(name);
    const std::string out = dir.file(std::string(name) + ".octv");
    const test::RunResult r = octbuild({dir.file(name), "-o", out, "-q"});
    ASSERT_EQ(r.exitCode, 0) << r.out;
    EXPECT_EQ(exported(out, dir.file("o.raw")), voxels);
  }
}

TEST(InputHardening, HdrImgPairsAndAnalyzeAreReadFromEitherHalf) {
  test::TempDir dir;
  const std::vector<uint8_t> voxels = test::randomBytes(64, 7);
  struct Case {
    const char* magic;
    float voxOffset;
    bool gzImage;
  };
  for (const Case& c :
       {Case{"ni1", 0, false}, Case{"ni1", 16, false}, Case{"", 0, false}, Case{"ni1", 0, true}}) {
    SCOPED_TRACE(std::string("magic '") + c.magic + "' offset " + std::to_string(c.voxOffset));
    Nifti n;
    n.magic = c.magic;
    n.voxOffset = c.voxOffset;
    test::writeFile(dir.file("p.hdr"), headerBytes(n));
    std::vector<uint8_t> image(size_t(c.voxOffset), 0);
    image = concat(image, voxels);
    fs::remove(dir.file("p.img"));
    fs::remove(dir.file("p.img.gz"));
    test::writeFile(dir.file(c.gzImage ? "p.img.gz" : "p.img"), c.gzImage ? gzipped(image) : image);
    for (const char* given : {"p.hdr", c.gzImage ? "p.img.gz" : "p.img"}) {
      const std::string out = dir.file("o.octv");
      const test::RunResult r = octbuild({dir.file(given), "-o", out, "-q", "-f"});
      ASSERT_EQ(r.exitCode, 0) << given << ": " << r.out;
      EXPECT_EQ(exported(out, dir.file("o.raw")), voxels) << given;
    }
  }
  // A missing partner is named.
  fs::remove(dir.file("p.img.gz"));
  test::RunResult r = octbuild({dir.file("p.hdr"), "-o", dir.file("o2.octv"), "-q"});
  EXPECT_EQ(r.exitCode, 2) << r.out;
  EXPECT_TRUE(contains(r.out, "p.img") && contains(r.out, "missing")) << r.out;
  fs::remove(dir.file("p.hdr"));
  test::writeFile(dir.file("p.img"), voxels);
  r = octbuild({dir.file("p.img"), "-o", dir.file("o2.octv"), "-q"});
  EXPECT_EQ(r.exitCode, 2) << r.out;
  EXPECT_TRUE(contains(r.out, "p.hdr") && contains(r.out, "missing")) << r.out;
  // Without a header beside it, an .img with --dims is a raw volume.
  r = octbuild({dir.file("p.img"), "--dims", "4,4,4", "-o", dir.file("o2.octv"), "-q"});
  EXPECT_EQ(r.exitCode, 0) << r.out;
}

TEST(InputHardening, VoxOffsetPastTheEndSaysSoWithTheFileSize) {
  test::TempDir dir;
  const std::vector<uint8_t> voxels = test::randomBytes(64, 8);
  for (float offset : {1e20f, 4096.0f})
    for (bool gz : {false, true}) {
      SCOPED_TRACE(std::to_string(offset) + (gz ? " gz" : ""));
      Nifti n;
      n.voxOffset = offset;
      std::vector<uint8_t> file = concat(headerBytes(n), voxels);
      if (offset > 1e6f)
        file = concat(headerBytes(Nifti{}), voxels), std::memcpy(file.data() + 108, &offset, 4);
      if (offset == 4096.0f) file.resize(352 + 64);  // the header's padding cut off
      if (gz) file = gzipped(file);
      const std::string path = dir.file(gz ? "v.nii.gz" : "v.nii");
      test::writeFile(path, file);
      const test::RunResult r = octbuild({path, "-o", dir.file("o.octv"), "-q"});
      EXPECT_EQ(r.exitCode, 2) << r.out;
      EXPECT_TRUE(contains(r.out, "points past the end of the file")) << r.out;
      // The size the message can know: the file's, or where the gzip stream ended.
      const std::string size =
          !gz             ? std::to_string(file.size()) + " bytes"
          : offset > 1e6f ? std::to_string(file.size()) + " gzip-compressed bytes"
                          : std::string("the gzip stream ends after 416 uncompressed bytes");
      EXPECT_TRUE(contains(r.out, size)) << r.out;
    }
}

TEST(InputHardening, TruncatedGzClaimingHugeDimsReportsTruncationNotMemory) {
  test::TempDir dir;
  Nifti n;
  n.dim[0] = n.dim[1] = 32767;
  n.dim[2] = 64;
  n.datatype = 4;  // int16: 128 GiB of voxels promised
  const std::vector<uint8_t> some = test::randomBytes(100000, 9);
  test::writeFile(dir.file("big.nii.gz"), gzipped(concat(headerBytes(n), some)));
  std::vector<test::ChildRun> runs(1);
  runs[0].argv = {test::tool("octbuild"), dir.file("big.nii.gz"), "-o", dir.file("o.octv"), "-q"};
  runs[0].addressSpaceBytes = uint64_t(4) << 30;
  test::runChildren(runs, 1);
  EXPECT_EQ(runs[0].exitCode, 2) << runs[0].out;
  EXPECT_TRUE(contains(runs[0].out, "big.nii.gz is truncated")) << runs[0].out;
  EXPECT_TRUE(contains(runs[0].out, "the header promises 137430564992 bytes of voxels"))
      << runs[0].out;
  EXPECT_FALSE(contains(runs[0].out, "memory")) << runs[0].out;
}

TEST(InputHardening, HeaderDimsThatDoNotCoverTheDataAreRefused) {
  test::TempDir dir;
  const std::vector<uint8_t> voxels = test::randomBytes(4 * 4 * 8, 10);  // 8 slices
  Nifti n;                                                               // says 4 slices
  for (bool gz : {false, true}) {
    SCOPED_TRACE(gz ? "gz" : "plain");
    const std::vector<uint8_t> plain = concat(headerBytes(n), voxels);
    const std::string path = dir.file(gz ? "w.nii.gz" : "w.nii");
    test::writeFile(path, gz ? gzipped(plain) : plain);
    const test::RunResult r = octbuild({path, "-o", dir.file("o.octv"), "-q"});
    EXPECT_EQ(r.exitCode, 2) << r.out;
    EXPECT_TRUE(contains(r.out, "do not match the data")) << r.out;
    EXPECT_FALSE(fs::exists(dir.file("o.octv")));
  }
  // Claiming more than the file holds names both sizes (as before).
  n.dim[2] = 9;
  test::writeFile(dir.file("s.nii"), concat(headerBytes(n), voxels));
  const test::RunResult r = octbuild({dir.file("s.nii"), "-o", dir.file("o.octv"), "-q"});
  EXPECT_EQ(r.exitCode, 2) << r.out;
  EXPECT_TRUE(contains(r.out, "expected at least 496 bytes, found 480")) << r.out;
}

}  // namespace
}  // namespace octvol
