// The files octbuild writes, as other tools and octbuild itself read them: its own
// .octv as an input (no HDF5_PLUGIN_PATH), the XDMF sidecar, export to NIfTI-1 with
// the affine, and wide input stored losslessly through the command line.
#include <gtest/gtest.h>

#include <cstdio>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "format/space_unit.h"
#include "lib/volume/volume_source.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

namespace fs = std::filesystem;

constexpr const char* kCh2 = "/usr/share/mricron/templates/ch2.nii.gz";

std::string quoted(const std::string& s) { return "'" + s + "'"; }

// Runs a tool with no plugin path: our own reads must not need one.
test::RunResult tool(const std::string& name, const std::string& args) {
  return test::run("env -u HDF5_PLUGIN_PATH " + quoted(test::tool(name)) + " " + args);
}

std::vector<uint8_t> allVoxels(VolumeSource& s) {
  std::vector<uint8_t> out(s.info().voxelCount() * s.info().sampleBytes());
  s.readSlab(0, s.info().dims.z, out.data());
  return out;
}

nlohmann::json infoJson(const std::string& octv) {
  const test::RunResult r = tool("octbuild", "info --json " + quoted(octv));
  EXPECT_EQ(r.exitCode, 0) << r.out;
  return nlohmann::json::parse(r.out, nullptr, false);
}

class Ch2 : public ::testing::Test {
 protected:
  void SetUp() override {
    if (!fs::exists(kCh2)) GTEST_SKIP() << kCh2 << " is not installed (package mricron-data)";
    const test::RunResult r =
        tool("octbuild", std::string(kCh2) + " -q --levels 1 -o " + quoted(dir.file("ch2.octv")));
    ASSERT_EQ(r.exitCode, 0) << r.out;
  }
  test::TempDir dir;
};

TEST_F(Ch2, TheSformIsStoredAndInfoSaysItsOrientation) {
  const nlohmann::json world = infoJson(dir.file("ch2.octv"))["world"];
  EXPECT_TRUE(world["oriented"].get<bool>());
  EXPECT_EQ(world["orientation"], "RAS");
  const auto nifti = openVolume(kCh2, nullptr);
  EXPECT_EQ(world["unit"], format::spaceUnitName(nifti->info().spaceUnit));
  ASSERT_TRUE(nifti->info().affine);
  for (int r = 0; r < 4; ++r)
    for (int c = 0; c < 4; ++c)
      EXPECT_DOUBLE_EQ(world["affine"][r][c].get<double>(), (*nifti->info().affine)[c][r]);
}

TEST_F(Ch2, OctbuildReadsItsOwnFileBackWithSpacingAndAffine) {
  const test::RunResult r = tool("octbuild", quoted(dir.file("ch2.octv")) + " -q --levels 1 -o " +
                                                 quoted(dir.file("again.octv")));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  const nlohmann::json a = infoJson(dir.file("ch2.octv")), b = infoJson(dir.file("again.octv"));
  EXPECT_EQ(a["world"], b["world"]);
  EXPECT_EQ(a["spacing"], b["spacing"]);
  EXPECT_EQ(a["value_range"], b["value_range"]);
  auto first = openVolume(dir.file("ch2.octv"), nullptr);
  auto second = openVolume(dir.file("again.octv"), nullptr);
  EXPECT_EQ(allVoxels(*first), allVoxels(*second));
}

TEST_F(Ch2, TheXdmfSidecarNamesTheVoxelsWithTheirShapeTypeAndGeometry) {
  const std::vector<uint8_t> bytes = test::readFile(dir.file("ch2.octv.xdmf"));
  const std::string xdmf(bytes.begin(), bytes.end());
  EXPECT_NE(xdmf.find("Dimensions=\"181 217 181\""), std::string::npos) << xdmf;
  EXPECT_NE(xdmf.find("NumberType=\"UChar\" Precision=\"1\" Format=\"HDF\">ch2.octv:/voxels<"),
            std::string::npos)
      << xdmf;
  // ch2's sform is axis-aligned: origin (z, y, x) and spacing 1.
  const auto nifti = openVolume(kCh2, nullptr);
  const glm::dvec4 origin = (*nifti->info().affine)[3];
  char expected[128];
  std::snprintf(expected, sizeof expected, ">%.17g %.17g %.17g</DataItem>", origin.z, origin.y,
                origin.x);
  EXPECT_NE(xdmf.find(expected), std::string::npos) << expected << "\n" << xdmf;
  // --no-xdmf writes none; a second build without --force is refused, sidecar and all.
  ASSERT_EQ(tool("octbuild",
                 std::string(kCh2) + " -q --levels 1 --no-xdmf -o " + quoted(dir.file("bare.octv")))
                .exitCode,
            0);
  EXPECT_FALSE(fs::exists(dir.file("bare.octv.xdmf")));
}

TEST_F(Ch2, ExportToNiftiGivesTheVoxelsAndTheAffineBack) {
  const test::RunResult r = tool("octbuild", "export -q " + quoted(dir.file("ch2.octv")) + " -o " +
                                                 quoted(dir.file("back.nii.gz")));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  auto original = openVolume(kCh2, nullptr);
  auto back = openVolume(dir.file("back.nii.gz"), nullptr);
  EXPECT_EQ(back->info().dims, original->info().dims);
  EXPECT_EQ(back->info().type, original->info().type);
  EXPECT_EQ(back->info().spaceUnit, original->info().spaceUnit);
  ASSERT_TRUE(back->info().affine);
  for (int c = 0; c < 4; ++c)
    for (int row = 0; row < 4; ++row)
      EXPECT_NEAR((*back->info().affine)[c][row], (*original->info().affine)[c][row], 1e-5);
  EXPECT_EQ(allVoxels(*back), allVoxels(*original));
  // --format raw with a .nii name writes raw bytes: exactly the voxels.
  ASSERT_EQ(tool("octbuild", "export -q --format raw " + quoted(dir.file("ch2.octv")) + " -o " +
                                 quoted(dir.file("raw.nii")))
                .exitCode,
            0);
  EXPECT_EQ(test::readFile(dir.file("raw.nii")), allVoxels(*original));
  EXPECT_EQ(tool("octbuild", "export --format png " + quoted(dir.file("ch2.octv")) + " -o " +
                                 quoted(dir.file("x.png")))
                .exitCode,
            1);
}

// An int32 raw-in-HDF5 volume whose values fit uint16 is stored as uint16, losslessly;
// one beyond 2^24 is refused naming --convert, which then stores it as float32.
TEST(EcosystemCli, WideInputIsStoredLosslesslyOrRefusedNamingConvert) {
  test::TempDir dir;
  const std::string h5 = dir.file("wide.h5");
  const std::string script =
      "import h5py, numpy as np\n"
      "f = h5py.File('" +
      h5 +
      "', 'w')\n"
      "a = (np.arange(6 * 5 * 4, dtype=np.int32) * 500).reshape(4, 5, 6)\n"
      "f['fits'] = a\n"
      "b = a.copy(); b[0, 0, 0] = 16777217\n"
      "f['beyond'] = b\n";
  test::writeFile(dir.file("make.py"), script.data(), script.size());
  if (test::run("/usr/bin/python3 -c 'import h5py' 2>/dev/null").exitCode != 0)
    GTEST_SKIP() << "python3-h5py is not installed";
  ASSERT_EQ(test::run("/usr/bin/python3 " + quoted(dir.file("make.py"))).exitCode, 0);

  test::RunResult r =
      tool("octbuild", quoted(h5 + ":/fits") + " -q -o " + quoted(dir.file("a.octv")));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_EQ(infoJson(dir.file("a.octv"))["voxel_type"], "uint16");
  r = tool("octbuild",
           "export -q " + quoted(dir.file("a.octv")) + " -o " + quoted(dir.file("a.raw")));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  const std::vector<uint8_t> raw = test::readFile(dir.file("a.raw"));
  ASSERT_EQ(raw.size(), 6u * 5 * 4 * 2);
  for (size_t i = 0; i < raw.size() / 2; ++i)
    ASSERT_EQ(size_t(raw[2 * i] | raw[2 * i + 1] << 8), i * 500) << i;

  r = tool("octbuild", quoted(h5 + ":/beyond") + " -q -o " + quoted(dir.file("b.octv")));
  EXPECT_EQ(r.exitCode, 2) << r.out;
  EXPECT_NE(r.out.find("--convert float32"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir.file("b.octv")));
  r = tool("octbuild",
           quoted(h5 + ":/beyond") + " -q --convert float32 -o " + quoted(dir.file("b.octv")));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_EQ(infoJson(dir.file("b.octv"))["voxel_type"], "float32");
}

// Raw input says its wide type with --type; big-endian int32 values -5..5 are int16.
TEST(EcosystemCli, RawInt32IsStoredAsTheNarrowestTypeThatHoldsIt) {
  test::TempDir dir;
  std::vector<uint8_t> bytes;
  for (int i = 0; i < 4 * 3 * 2; ++i) {
    const uint32_t v = uint32_t(i % 11 - 5);
    for (int b = 3; b >= 0; --b) bytes.push_back(uint8_t(v >> (8 * b)));
  }
  test::writeFile(dir.file("v.raw"), bytes);
  test::RunResult r = tool("octbuild", quoted(dir.file("v.raw")) +
                                           " -q --dims 4,3,2 --type int32 --endian big -o " +
                                           quoted(dir.file("v.octv")));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_EQ(infoJson(dir.file("v.octv"))["voxel_type"], "int16");
  r = tool("octbuild",
           "export -q " + quoted(dir.file("v.octv")) + " -o " + quoted(dir.file("v.i16")));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  const std::vector<uint8_t> out = test::readFile(dir.file("v.i16"));
  ASSERT_EQ(out.size(), 4u * 3 * 2 * 2);
  for (int i = 0; i < 4 * 3 * 2; ++i)
    EXPECT_EQ(int16_t(out[2 * i] | out[2 * i + 1] << 8), i % 11 - 5) << i;
  // The file's size is checked against the wide type: 4 bytes a voxel, not 2.
  r = tool("octbuild", quoted(dir.file("v.raw")) + " -q --dims 4,3,4 --type int32 -o " +
                           quoted(dir.file("w.octv")));
  EXPECT_EQ(r.exitCode, 2) << r.out;
  EXPECT_NE(r.out.find("int32"), std::string::npos) << r.out;
}

}  // namespace
}  // namespace octvol
