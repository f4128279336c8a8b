// octbuild and octrender end to end, through the built binaries: help and exit codes,
// lossless round trips of every raw type, what each bad input says and that it leaves
// nothing behind, --force, info (text and JSON), NIfTI input, and files that are not
// ours, truncated, or of a future major version.
#include <gtest/gtest.h>

#include <csignal>
#define XXH_INLINE_ALL  // header-only: no link dependency for one checksum
#include <xxhash.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <filesystem>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tests/test_util.h"

namespace octvol {
namespace {

namespace fs = std::filesystem;

std::string quoted(const std::string& s) { return "'" + s + "'"; }

test::RunResult octbuild(const std::string& args) {
  return test::run(quoted(test::tool("octbuild")) + " " + args);
}

test::RunResult octrender(const std::string& args) {
  return test::run(quoted(test::tool("octrender")) + " " + args);
}

// Entries of `dir` whose names start with '.': temporaries left behind.
std::vector<std::string> hiddenEntries(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string().rfind('.', 0) == 0) out.push_back(e.path().filename());
  return out;
}

// A failed run must leave neither the target nor a temporary in its folder.
void expectNothingLeft(const fs::path& target) {
  EXPECT_FALSE(fs::exists(target)) << target << " was created";
  EXPECT_TRUE(hiddenEntries(target.parent_path()).empty())
      << "temporary left in " << target.parent_path() << ": "
      << hiddenEntries(target.parent_path()).front();
}

// Random bytes for `count` float32 voxels with no NaN or infinity (exponent never all
// ones), stored in either byte order: the top byte is first in big-endian.
std::vector<uint8_t> finiteFloatBytes(size_t count, uint64_t seed, bool bigEndian) {
  std::vector<uint8_t> b = test::randomBytes(count * 4, seed);
  for (size_t i = 0; i < count; ++i) {
    uint8_t& top = b[4 * i + (bigEndian ? 0 : 3)];
    uint8_t& next = b[4 * i + (bigEndian ? 1 : 2)];
    if ((top & 0x7F) == 0x7F && (next & 0x80)) top &= 0xBF;
  }
  return b;
}

// 37x19x23 with a 62-byte header: odd sizes, smaller than a brick on two axes.
constexpr const char* kDims = "37,19,23";
constexpr size_t kVoxels = 37 * 19 * 23;
constexpr size_t kHeader = 62;

// Writes a good uint8 volume and converts it; returns the .octv path.
std::string buildSmallFile(const test::TempDir& dir, const std::string& extra = "") {
  std::vector<uint8_t> voxels = test::randomBytes(kVoxels, 7);
  test::writeFile(dir.file("small.raw"), voxels);
  const std::string out = dir.file("small.octv");
  test::RunResult r = octbuild(quoted(dir.file("small.raw")) + " --dims " + kDims +
                               " --type uint8 -q -o " + quoted(out) + " " + extra);
  EXPECT_EQ(r.exitCode, 0) << r.out;
  return out;
}

// ---- Help and usage ----

TEST(OctbuildCli, HelpShowsExamplesAndExitCodes) {
  test::RunResult r = octbuild("--help");
  EXPECT_EQ(r.exitCode, 0) << r.out;
  EXPECT_NE(r.out.find("Examples"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("Exit codes"), std::string::npos) << r.out;
  for (const char* code : {"1 bad command line", "2 unusable input", "3 damaged", "4 I/O"})
    EXPECT_NE(r.out.find(code), std::string::npos) << code;
}

TEST(OctbuildCli, NoArgumentsIsAUsageError) {
  test::RunResult r = octbuild("");
  EXPECT_EQ(r.exitCode, 1) << r.out;
  EXPECT_NE(r.out.find("INPUT"), std::string::npos) << r.out;
}

// ---- Lossless round trips ----

TEST(OctbuildCli, RawUint8RoundTripsWithHeaderSkipped) {
  test::TempDir dir;
  std::vector<uint8_t> file = test::randomBytes(kHeader + kVoxels, 11);
  test::writeFile(dir.file("in.raw"), file);
  test::RunResult r = octbuild(quoted(dir.file("in.raw")) + " --dims " + kDims +
                               " --type uint8 --header 62 -o " + quoted(dir.file("out.octv")));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  r = octbuild("export " + quoted(dir.file("out.octv")) + " -o " + quoted(dir.file("back.raw")));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  const std::vector<uint8_t> want(file.begin() + kHeader, file.end());
  EXPECT_EQ(test::readFile(dir.file("back.raw")), want);
}

TEST(OctbuildCli, BigEndianTypesRoundTripByteForByte) {
  for (const char* type : {"uint16", "int16", "float32"}) {
    SCOPED_TRACE(type);
    test::TempDir dir;
    const size_t vb = std::string(type) == "float32" ? 4 : 2;
    std::vector<uint8_t> voxels =
        vb == 4 ? finiteFloatBytes(kVoxels, 21, true) : test::randomBytes(kVoxels * vb, 22);
    std::vector<uint8_t> file = test::randomBytes(kHeader, 23);
    file.insert(file.end(), voxels.begin(), voxels.end());
    test::writeFile(dir.file("in.raw"), file);
    test::RunResult r =
        octbuild(quoted(dir.file("in.raw")) + " --dims " + kDims + " --type " + type +
                 " --endian big --header 62 -q -o " + quoted(dir.file("out.octv")));
    ASSERT_EQ(r.exitCode, 0) << r.out;

    r = octbuild("export " + quoted(dir.file("out.octv")) + " --endian big -o " +
                 quoted(dir.file("big.raw")));
    ASSERT_EQ(r.exitCode, 0) << r.out;
    EXPECT_EQ(test::readFile(dir.file("big.raw")), voxels);

    // The default export is little-endian: every voxel's bytes reversed.
    r = octbuild("export " + quoted(dir.file("out.octv")) + " -o " + quoted(dir.file("le.raw")));
    ASSERT_EQ(r.exitCode, 0) << r.out;
    std::vector<uint8_t> swapped = voxels;
    for (size_t i = 0; i < swapped.size(); i += vb)
      std::reverse(swapped.begin() + std::ptrdiff_t(i), swapped.begin() + std::ptrdiff_t(i + vb));
    EXPECT_EQ(test::readFile(dir.file("le.raw")), swapped);
  }
}

// ---- Bad inputs: a code, a message that says what is wrong, nothing left behind ----

struct BadCase {
  const char* what;
  std::string args;  // after the input path
  int exitCode;
  std::vector<std::string> keywords;
};

TEST(OctbuildCli, BadInputsFailCleanlyWithAMessage) {
  test::TempDir dir;
  fs::create_directory(dir.path() / "out");
  const fs::path target = dir.path() / "out" / "v.octv";
  const std::string good = quoted(dir.file("good.raw"));
  test::writeFile(dir.file("good.raw"), test::randomBytes(kVoxels, 31));
  test::writeFile(dir.file("short.raw"), test::randomBytes(kVoxels - 5, 32));
  const std::string o = " -o " + quoted(target.string());

  const std::vector<BadCase> cases = {
      {"size does not match dims x type",
       quoted(dir.file("short.raw")) + " --dims 37,19,23" + o,
       2,
       {std::to_string(kVoxels), std::to_string(kVoxels - 5), "--dims"}},
      {"size does not match a wider type",
       good + " --dims 37,19,23 --type uint16" + o,
       2,
       {std::to_string(2 * kVoxels), std::to_string(kVoxels)}},
      {"unknown type", good + " --dims 37,19,23 --type int7" + o, 1, {"--type", "int7"}},
      {"zero dims", good + " --dims 0,4,4" + o, 1, {"--dims", "0,4,4"}},
      {"dims overflow",
       good + " --dims 2147483648,2147483648,2147483648" + o,
       2,
       {"2147483648", "dimensions"}},
      {"missing path",
       quoted(dir.file("nope.raw")) + " --dims 37,19,23" + o,
       4,
       {"nope.raw", "cannot open"}},
      // A folder is read as a DICOM series, whatever the raw flags say.
      {"a folder without DICOM slices as input",
       quoted(dir.path().string()) + " --dims 37,19,23" + o,
       2,
       {"holds no DICOM images"}},
      {"range LO > HI",
       good + " --dims 37,19,23 --range 200:100" + o,
       1,
       {"--range", "200:100", "greater"}},
      {"ratios not monotone",
       good + " --dims 37,19,23 --ratios 32:0.7,16:0.5,8:0.6,4:1" + o,
       1,
       {"--ratios", "lenient"}},
      {"ratios without 8", good + " --dims 37,19,23 --ratios 32:0.7,16:0.5" + o, 1, {"--ratios"}},
      {"smallest ratio not 1",
       good + " --dims 37,19,23 --ratios 32:0.4,16:0.5,8:0.6,4:0.9" + o,
       1,
       {"--ratios", "ratio 1"}},
      {"brick not a power of two", good + " --dims 37,19,23 --brick 12" + o, 1, {"--brick", "12"}},
      {"brick too large", good + " --dims 37,19,23 --brick 256" + o, 1, {"--brick"}},
      {"no levels", good + " --dims 37,19,23 --levels 0" + o, 1, {"--levels '0'", "auto"}},
      {"levels not a number", good + " --dims 37,19,23 --levels many" + o, 1, {"--levels"}},
      {"more levels than halvings",
       good + " --dims 37,19,23 --levels 9" + o,
       1,
       {"--levels 9", "37x19x23", "1..7"}},
      {"a reduction that mixes labels",
       good + " --dims 37,19,23 --reduce average" + o,
       1,
       {"--reduce average", "mode"}},
  };
  for (const BadCase& c : cases) {
    SCOPED_TRACE(c.what);
    test::RunResult r = octbuild(c.args);
    EXPECT_EQ(r.exitCode, c.exitCode) << r.out;
    EXPECT_NE(r.out.find("error"), std::string::npos) << r.out;
    for (const std::string& k : c.keywords)
      EXPECT_NE(r.out.find(k), std::string::npos) << k << " in: " << r.out;
    expectNothingLeft(target);
  }
}

TEST(OctbuildCli, NaNNeedsNanEmptyAndComesBackBitForBit) {
  test::TempDir dir;
  fs::create_directory(dir.path() / "out");
  const fs::path target = dir.path() / "out" / "nan.octv";
  std::vector<uint8_t> bytes = finiteFloatBytes(kVoxels, 41, false);
  // Quiet, signalling and negative NaN payloads, all of which must survive.
  const uint32_t nans[] = {0x7FC00000u, 0x7FA00001u, 0xFFC12345u, 0x7F800001u};
  for (size_t k = 0; k < 4; ++k) std::memcpy(&bytes[4 * (k * 997 + 13)], &nans[k], 4);
  test::writeFile(dir.file("nan.raw"), bytes);
  const std::string cmd = quoted(dir.file("nan.raw")) + " --dims 37,19,23 --type float32 -q -o " +
                          quoted(target.string());

  test::RunResult r = octbuild(cmd);
  EXPECT_EQ(r.exitCode, 2) << r.out;
  EXPECT_NE(r.out.find("NaN"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--nan"), std::string::npos) << r.out;
  expectNothingLeft(target);

  r = octbuild(cmd + " --nan empty");
  ASSERT_EQ(r.exitCode, 0) << r.out;
  r = octbuild("export " + quoted(target.string()) + " -o " + quoted(dir.file("back.raw")));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_EQ(test::readFile(dir.file("back.raw")), bytes);
  r = octbuild("info --json " + quoted(target.string()));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_EQ(nlohmann::json::parse(r.out)["nan_voxels"], 4);
}

// ---- Existing targets ----

TEST(OctbuildCli, ExistingTargetIsReplacedOnlyWithForce) {
  test::TempDir dir;
  test::writeFile(dir.file("in.raw"), test::randomBytes(kVoxels, 51));
  const std::vector<uint8_t> old = test::randomBytes(1234, 52);
  test::writeFile(dir.file("v.octv"), old);
  const std::string cmd =
      quoted(dir.file("in.raw")) + " --dims 37,19,23 -q -o " + quoted(dir.file("v.octv"));

  test::RunResult r = octbuild(cmd);
  EXPECT_EQ(r.exitCode, 4) << r.out;
  EXPECT_NE(r.out.find("exists"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("--force"), std::string::npos) << r.out;
  EXPECT_EQ(test::readFile(dir.file("v.octv")), old);
  EXPECT_TRUE(hiddenEntries(dir.path()).empty());

  r = octbuild(cmd + " --force");
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_NE(test::readFile(dir.file("v.octv")), old);
  EXPECT_TRUE(hiddenEntries(dir.path()).empty());
  r = octrender("info " + quoted(dir.file("v.octv")));
  EXPECT_EQ(r.exitCode, 0) << r.out;
  EXPECT_NE(r.out.find("37 x 19 x 23"), std::string::npos) << r.out;

  // export refuses the same way.
  test::writeFile(dir.file("back.raw"), old);
  r = octbuild("export " + quoted(dir.file("v.octv")) + " -o " + quoted(dir.file("back.raw")));
  EXPECT_EQ(r.exitCode, 4) << r.out;
  EXPECT_EQ(test::readFile(dir.file("back.raw")), old);
  r = octbuild("export -f " + quoted(dir.file("v.octv")) + " -o " + quoted(dir.file("back.raw")));
  EXPECT_EQ(r.exitCode, 0) << r.out;
  EXPECT_EQ(test::readFile(dir.file("back.raw")).size(), kVoxels);
}

// ---- info ----

TEST(OctbuildCli, InfoPrintsDimsTypeAndSelectionsInBothTools) {
  test::TempDir dir;
  const std::string file = buildSmallFile(dir);
  for (const std::string& t : {test::tool("octrender"), test::tool("octbuild")}) {
    SCOPED_TRACE(t);
    test::RunResult r = test::run(quoted(t) + " info " + quoted(file));
    ASSERT_EQ(r.exitCode, 0) << r.out;
    EXPECT_NE(r.out.find("dims"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("37 x 19 x 23"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("uint8"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("selections"), std::string::npos) << r.out;
    EXPECT_NE(r.out.find("all"), std::string::npos) << r.out;  // the default selection

    r = test::run(quoted(t) + " info --json " + quoted(file));
    ASSERT_EQ(r.exitCode, 0) << r.out;
    nlohmann::json j = nlohmann::json::parse(r.out, nullptr, false);
    ASSERT_FALSE(j.is_discarded()) << r.out;
    EXPECT_EQ(j["dims"], nlohmann::json::array({37, 19, 23}));
    EXPECT_EQ(j["voxel_type"], "uint8");
    ASSERT_EQ(j["selections"].size(), 1u);
    EXPECT_EQ(j["selections"][0]["name"], "all");
  }
}

TEST(OctbuildCli, SeveralRangesBecomeNamedSelections) {
  test::TempDir dir;
  const std::string file =
      buildSmallFile(dir, "--range bone=200:255 --range 10:50 --range soft=0:20");
  const std::vector<std::string> names = {"bone", "10-50", "soft"};
  test::RunResult r = octrender("info " + quoted(file));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_NE(r.out.find("selections   3"), std::string::npos) << r.out;
  for (const std::string& n : names) EXPECT_NE(r.out.find(n), std::string::npos) << n;

  r = octrender("info --json " + quoted(file));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  nlohmann::json j = nlohmann::json::parse(r.out);
  ASSERT_EQ(j["selections"].size(), names.size());
  for (size_t i = 0; i < names.size(); ++i) {
    EXPECT_EQ(j["selections"][i]["name"], names[i]);
    EXPECT_GT(j["selections"][i]["blocks"].get<uint64_t>(), 0u) << names[i];
  }
  EXPECT_EQ(j["selections"][0]["lo"], 200.0);
  EXPECT_EQ(j["selections"][0]["hi"], 255.0);
}

// ---- NIfTI input ----

// A minimal single-file NIfTI-1 uint8 volume: 348-byte header, 4-byte extension
// flag, voxels from byte 352.
std::vector<uint8_t> tinyNifti(int nx, int ny, int nz, const std::vector<uint8_t>& voxels) {
  std::vector<uint8_t> f(352, 0);
  auto put16 = [&](size_t at, int16_t v) { std::memcpy(&f[at], &v, 2); };
  auto put32 = [&](size_t at, int32_t v) { std::memcpy(&f[at], &v, 4); };
  auto putF = [&](size_t at, float v) { std::memcpy(&f[at], &v, 4); };
  put32(0, 348);  // sizeof_hdr
  const int16_t dim[8] = {3, int16_t(nx), int16_t(ny), int16_t(nz), 1, 1, 1, 1};
  for (int i = 0; i < 8; ++i) put16(40 + 2 * size_t(i), dim[i]);
  put16(70, 2);  // datatype: uint8
  put16(72, 8);  // bitpix
  const float pixdim[8] = {1, 0.5f, 0.75f, 1.25f, 1, 1, 1, 1};
  for (int i = 0; i < 8; ++i) putF(76 + 4 * size_t(i), pixdim[i]);
  putF(108, 352.0f);  // vox_offset
  putF(112, 1.0f);    // scl_slope
  std::memcpy(&f[344], "n+1\0", 4);
  f.resize(352 + voxels.size());
  std::copy(voxels.begin(), voxels.end(), f.begin() + 352);
  return f;
}

TEST(OctbuildCli, ConvertsAHandWrittenNifti) {
  test::TempDir dir;
  std::vector<uint8_t> voxels = test::randomBytes(20 * 21 * 22, 61);
  test::writeFile(dir.file("t.nii"), tinyNifti(20, 21, 22, voxels));
  test::RunResult r = octbuild(quoted(dir.file("t.nii")) + " -q -o " + quoted(dir.file("t.octv")));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  r = octrender("info " + quoted(dir.file("t.octv")));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_NE(r.out.find("20 x 21 x 22"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("0.5 x 0.75 x 1.25"), std::string::npos) << r.out;
  r = octbuild("export " + quoted(dir.file("t.octv")) + " -o " + quoted(dir.file("t.raw")));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_EQ(test::readFile(dir.file("t.raw")), voxels);
}

// ---- Files that are not ours, damaged, or from the future ----

TEST(OctbuildCli, OctrenderInfoRejectsAFileThatIsNotOurs) {
  test::TempDir dir;
  test::writeFile(dir.file("noise.octv"), test::randomBytes(20000, 71));
  test::RunResult r = octrender("info " + quoted(dir.file("noise.octv")));
  EXPECT_EQ(r.exitCode, 3) << r.out;
  EXPECT_NE(r.out.find("not an octvol file"), std::string::npos) << r.out;

  r = octrender("info " + quoted(dir.file("missing.octv")));
  EXPECT_EQ(r.exitCode, 4) << r.out;
  EXPECT_NE(r.out.find("missing.octv"), std::string::npos) << r.out;
}

TEST(OctbuildCli, OctrenderInfoRejectsTruncatedCopies) {
  test::TempDir dir;
  const std::vector<uint8_t> good = test::readFile(buildSmallFile(dir));
  ASSERT_GT(good.size(), 4096u);
  for (size_t n : {size_t(0), size_t(7), size_t(303), size_t(304), size_t(4096), size_t(4097),
                   good.size() / 2, good.size() - 1}) {
    SCOPED_TRACE(n);
    test::writeFile(dir.file("cut.octv"), good.data(), n);
    test::RunResult r = octrender("info " + quoted(dir.file("cut.octv")));
    EXPECT_EQ(r.exitCode, 3) << r.out;
    EXPECT_NE(r.out.find("cut.octv"), std::string::npos) << r.out;
    if (n >= 304) {
      EXPECT_NE(r.out.find("truncated"), std::string::npos) << r.out;
    }
  }
  // Trailing bytes are damage too.
  std::vector<uint8_t> longer = good;
  longer.push_back(0);
  test::writeFile(dir.file("long.octv"), longer);
  EXPECT_EQ(octrender("info " + quoted(dir.file("long.octv"))).exitCode, 3);
}

TEST(OctbuildCli, OctrenderInfoRefusesAFutureMajorVersionByName) {
  test::TempDir dir;
  std::vector<uint8_t> bytes = test::readFile(buildSmallFile(dir));
  ASSERT_GE(bytes.size(), 304u);
  const uint16_t major = 99;
  std::memcpy(&bytes[8], &major, 2);

  // Patched only: the checksum no longer matches either; refused all the same.
  test::writeFile(dir.file("v99.octv"), bytes);
  test::RunResult r = octrender("info " + quoted(dir.file("v99.octv")));
  EXPECT_EQ(r.exitCode, 3) << r.out;

  // Checksum recomputed: only the version is wrong, and the message names it.
  const uint64_t sum = XXH3_64bits(bytes.data(), 296);
  std::memcpy(&bytes[296], &sum, 8);
  test::writeFile(dir.file("v99.octv"), bytes);
  r = octrender("info " + quoted(dir.file("v99.octv")));
  EXPECT_EQ(r.exitCode, 3) << r.out;
  EXPECT_NE(r.out.find("99"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("version"), std::string::npos) << r.out;
}

// A build stopped by a signal (INT, TERM, HUP, USR1, ALRM, XCPU: any whose default is
// to end the process) leaves neither the target nor a temporary, says so on stderr,
// and ends by that signal. It is sent once the temporary exists, so it lands mid-build.
TEST(OctbuildCli, InterruptedBuildLeavesNothing) {
  test::TempDir dir;
  const std::string in = dir.file("in.raw");
  const uint32_t n = 192;
  std::vector<uint8_t> noise = test::randomBytes(size_t(n) * n * n, 77);
  std::vector<uint16_t> v(size_t(n) * n * n);
  for (size_t i = 0; i < v.size(); ++i)  // structured and noisy: slow at zstd level 19
    v[i] = uint16_t((i % n) * 3 + (i / n % n) * 5 + (i / (size_t(n) * n)) * 7 + noise[i] % 8);
  test::writeFile(in, v.data(), v.size() * 2);
  const struct {
    const char* name;
    int number;
  } signals[] = {{"INT", SIGINT},   {"TERM", SIGTERM}, {"HUP", SIGHUP},
                 {"USR1", SIGUSR1}, {"ALRM", SIGALRM}, {"XCPU", SIGXCPU}};
  for (const auto& [sig, number] : signals) {
    SCOPED_TRACE(sig);
    const fs::path out = dir.path() / "out";
    fs::create_directories(out);
    const std::string cmd =
        quoted(test::tool("octbuild")) + " " + quoted(in) + " --dims 192,192,192 --type uint16" +
        " --level 19 -q -o " + quoted((out / "slow.octv").string()) + " 2>&1 & pid=$!; " +
        "while [ -z \"$(ls -A " + quoted(out.string()) + ")\" ]; do sleep 0.005; done; " +
        "kill -" + sig + " $pid; wait $pid; echo \"exit=$?\"";
    test::RunResult r = test::run(cmd);
    EXPECT_NE(r.out.find("exit=" + std::to_string(128 + number)), std::string::npos)
        << "octbuild was not stopped by the signal: " << r.out;
    EXPECT_NE(
        r.out.find(std::string("octbuild: stopped by SIG") + sig + "; unfinished outputs removed"),
        std::string::npos)
        << r.out;
    expectNothingLeft(out / "slow.octv");
    fs::remove_all(out);
  }
}

// Past a file-size limit (ulimit -f) a write fails with EFBIG: exit 4 naming the
// cause, and neither the output nor a temporary is left (before, SIGXFSZ killed the
// tool silently, exit 153, with its temporary left behind).
TEST(OctbuildCli, AFileSizeLimitIsAnIoErrorNotASilentKill) {
  test::TempDir dir;
  const std::string file = buildSmallFile(dir);  // 37x19x23 uint8: 16 KiB of voxels
  fs::create_directory(dir.path() / "out");
  const fs::path target = dir.path() / "out" / "back.raw";
  test::RunResult r = test::run("ulimit -f 8; " + quoted(test::tool("octbuild")) + " export " +
                                quoted(file) + " -q -o " + quoted(target.string()));
  EXPECT_EQ(r.exitCode, 4) << r.out;
  EXPECT_NE(r.out.find("File too large"), std::string::npos) << r.out;
  expectNothingLeft(target);
}

// --levels and --reduce through the tool; info lists the levels; export --level gives
// a level's voxels (the size of its dims) and refuses one the file lacks.
TEST(OctbuildCli, LevelsAreWrittenListedAndExported) {
  test::TempDir dir;
  const std::string file = buildSmallFile(dir, "--levels 3 --reduce max");
  test::RunResult r = octrender("info " + quoted(file));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_NE(r.out.find("levels       3 (max of 2x2x2 per level)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("19x10x12"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("10x5x6"), std::string::npos) << r.out;
  r = octbuild("export " + quoted(file) + " --level 2 -q -o " + quoted(dir.file("l2.raw")));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  const std::vector<uint8_t> l2 = test::readFile(dir.file("l2.raw"));
  ASSERT_EQ(l2.size(), 10u * 5 * 6);
  // Max of max: level 2's first voxel is the largest of the 4x4x4 corner of the input.
  const std::vector<uint8_t> in = test::readFile(dir.file("small.raw"));
  uint8_t most = 0;
  for (int z = 0; z < 4; ++z)
    for (int y = 0; y < 4; ++y)
      for (int x = 0; x < 4; ++x) most = std::max(most, in[x + 37 * (y + 19 * z)]);
  EXPECT_EQ(l2[0], most);
  r = octbuild("export " + quoted(file) + " --level 3 -o " + quoted(dir.file("l3.raw")));
  EXPECT_EQ(r.exitCode, 1) << r.out;
  EXPECT_NE(r.out.find("levels 0..2"), std::string::npos) << r.out;
  EXPECT_FALSE(fs::exists(dir.file("l3.raw")));
  r = octrender("info --json " + quoted(file));
  const nlohmann::json j = nlohmann::json::parse(r.out, nullptr, false);
  ASSERT_TRUE(j.contains("levels")) << r.out;
  ASSERT_EQ(j["levels"].size(), 3u);
  EXPECT_EQ(j["levels"][1]["reduction"], "max");
  EXPECT_EQ(j["levels"][2]["dims"], nlohmann::json({10, 5, 6}));
}

// --labels through the tool: recorded, levels by mode, the selection "labels"; refused
// for float voxels and with another --reduce (exit 1, nothing written). info prints the
// content kind and the 1, 50 and 99 % percentiles in text and JSON.
TEST(OctbuildCli, LabelsAreRecordedAndInfoPrintsKindAndPercentiles) {
  test::TempDir dir;
  const std::string file = buildSmallFile(dir, "--labels --levels 2");
  test::RunResult r = octbuild("info " + quoted(file));
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_NE(r.out.find("content      labels"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("levels       2 (mode of 2x2x2 per level)"), std::string::npos) << r.out;
  EXPECT_NE(r.out.find("labels           1..255"), std::string::npos) << r.out;
  // Random bytes: one bin per value, percentiles exact.
  std::vector<uint8_t> in = test::readFile(dir.file("small.raw"));
  std::sort(in.begin(), in.end());
  const auto exact = [&](double p) { return int(in[size_t(std::ceil(p * kVoxels)) - 1]); };
  const std::string line = "percentiles  1%: " + std::to_string(exact(0.01)) +
                           ", 50%: " + std::to_string(exact(0.5)) +
                           ", 99%: " + std::to_string(exact(0.99)) + " (256 bins of 1)";
  EXPECT_NE(r.out.find(line), std::string::npos) << line << "\n" << r.out;
  r = octbuild("info --json " + quoted(file));
  const nlohmann::json j = nlohmann::json::parse(r.out, nullptr, false);
  ASSERT_FALSE(j.is_discarded()) << r.out;
  EXPECT_EQ(j["content"], "labels");
  EXPECT_EQ(j["percentiles"]["50"], exact(0.5));
  EXPECT_EQ(j["histogram"]["bins"], 256);
  EXPECT_EQ(j["provenance"]["content"], "labels");

  const std::string raw = quoted(dir.file("small.raw")) + " --dims " + kDims;
  r = octbuild(raw + " --type uint8 --labels --reduce mean -q -o " + quoted(dir.file("m.octv")));
  EXPECT_EQ(r.exitCode, 1) << r.out;
  EXPECT_NE(r.out.find("--reduce mean with --labels"), std::string::npos) << r.out;
  expectNothingLeft(dir.file("m.octv"));
  test::writeFile(dir.file("f.raw"), finiteFloatBytes(kVoxels, 5, false));
  r = octbuild(quoted(dir.file("f.raw")) + " --dims " + kDims + " --type float32 --labels -q -o " +
               quoted(dir.file("f.octv")));
  EXPECT_EQ(r.exitCode, 1) << r.out;
  EXPECT_NE(r.out.find("float32 voxels, and a label map needs integer labels"), std::string::npos)
      << r.out;
  expectNothingLeft(dir.file("f.octv"));

  // An intensity file says so; one from before 1.4 has no percentiles (the golden file).
  r = octbuild("info --json " + quoted(buildSmallFile(dir, "-f")));
  EXPECT_EQ(nlohmann::json::parse(r.out)["content"], "intensity");
  r = octbuild("info " + quoted(std::string(OCTVOL_SOURCE_DIR) + "/tests/golden/v1_3_uint8.octv"));
  EXPECT_NE(r.out.find("percentiles  none (no histogram: written before format 1.4)"),
            std::string::npos)
      << r.out;
}

}  // namespace
}  // namespace octvol
