// Every flag of octbuild (build, info, export) and octrender (render, info) given a
// wrong value, a missing file, an output nowhere writable (under a regular file,
// since tests run as root; or in a folder that does not exist), or a conflicting
// option: each run exits with the documented code, names the flag or the file in
// its message, and leaves no output and no temporary. Each command's --help lists
// the exit codes. The table of cases and results is printed for the record.
#include <gtest/gtest.h>

#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <string>
#include <vector>

#include "lib/build/builder.h"
#include "tests/hardening/process.h"
#include "tests/memory_source.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

namespace fs = std::filesystem;

struct BadRun {
  const char* what;
  std::string flag;               // the flag (or file) the message must name
  std::vector<std::string> argv;  // after the tool's path
  std::string output;             // what must not exist afterwards ("" : nothing to check)
  int exitCode;
};

TEST(BadCommandLines, EveryFlagFailsWithItsCodeNamesItselfAndLeavesNothing) {
  test::TempDir dir;
  const std::string out = (dir.path() / "out").string();
  fs::create_directory(out);
  const std::vector<uint8_t> voxels = test::randomBytes(40 * 36 * 32, 5);
  test::writeFile(dir.file("in.raw"), voxels);
  {
    test::MemorySource src(voxels, glm::u32vec3(40, 36, 32), format::VoxelType::kUInt8);
    BuildOptions opt;
    opt.ranges = {parseRangeSpec("vis=40:255")};
    buildOctreeVolume(src, dir.file("v.octv"), opt);
  }
  const std::string badTf = dir.file("bad.tf");
  test::writeFile(
      badTf, std::vector<uint8_t>{'o', 'c', 't', 'v', 'o', 'l', '-', 't', 'f', ' ', '9', '\n'});
  const std::string in = dir.file("in.raw"), v = dir.file("v.octv");
  const std::string o = out + "/x.octv", png = out + "/x.png", raw = out + "/x.raw";
  const std::vector<std::string> dims = {"--dims", "40,36,32"};
  auto build = [&](std::vector<std::string> extra, const std::string& output = "") {
    std::vector<std::string> a = {in,  "--dims", "40,36,32", "-o", output.empty() ? o : output,
                                  "-q"};
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  auto render = [&](std::vector<std::string> extra, const std::string& output = "") {
    std::vector<std::string> a = {"render", v, "-o", output.empty() ? png : output, "-q"};
    if (std::find(extra.begin(), extra.end(), "--size") == extra.end())
      extra.insert(extra.end(), {"--size", "16x16"});
    a.insert(a.end(), extra.begin(), extra.end());
    return a;
  };
  // clang-format off
  const std::vector<BadRun> octbuild = {
      {"no input", "INPUT", {"-o", o}, o, 1},
      {"no output", "-o", {in, "--dims", "40,36,32"}, "", 1},
      {"unknown flag", "--bogus", build({"--bogus"}), o, 1},
      {"missing input", "nope.raw", {dir.file("nope.raw"), "--dims", "40,36,32", "-o", o}, o, 4},
      {"input not a volume", "in.raw", {in, "-o", o}, o, 2},
      {"missing HDF5 input", "nope.h5", {dir.file("nope.h5") + ":/v", "-o", o}, o, 4},
      {"--dims two numbers", "--dims", {in, "--dims", "40,36", "-o", o}, o, 1},
      {"--dims zero", "--dims", {in, "--dims", "0,36,32", "-o", o}, o, 1},
      {"--dims too large for the file", "--dims", {in, "--dims", "41,36,32", "-o", o}, o, 2},
      {"--type unknown", "--type", build({"--type", "int7"}), o, 1},
      {"--type too wide for the file", "--type", build({"--type", "float32"}), o, 2},
      {"--endian unknown", "--endian", build({"--endian", "middle"}), o, 1},
      {"--header negative", "--header", build({"--header", "-5"}), o, 1},
      {"--header past the file", "--header", build({"--header", "100"}), o, 2},
      {"--header not a number", "--header", build({"--header", "ten"}), o, 1},
      {"--spacing zero", "--spacing", build({"--spacing", "1,0,1"}), o, 1},
      {"--spacing text", "--spacing", build({"--spacing", "a,b,c"}), o, 1},
      {"--affine eleven numbers", "--affine", build({"--affine", "1,0,0,0,0,1,0,0,0,0,1"}), o, 1},
      {"--affine singular", "--affine", build({"--affine", "1,0,0,0,1,0,0,0,0,0,1,0"}), o, 1},
      {"--affine with --spacing", "--affine",
       build({"--affine", "1,0,0,0,0,1,0,0,0,0,1,0", "--spacing", "1,1,1"}), o, 1},
      {"--range no colon", "--range", build({"--range", "foo"}), o, 1},
      {"--range bad name", "--range", build({"--range", "a b=1:2"}), o, 1},
      {"--range LO > HI", "--range", build({"--range", "9:1"}), o, 1},
      {"--range name twice", "--range", build({"--range", "a=1:2", "--range", "a=3:4"}), o, 1},
      {"--ratios junk", "--ratios", build({"--ratios", "junk"}), o, 1},
      {"--ratios not monotone", "--ratios", build({"--ratios", "32:0.7,16:0.5,8:0.6,4:1"}), o, 1},
      {"--brick not a power of two", "--brick", build({"--brick", "12"}), o, 1},
      {"--brick too small", "--brick", build({"--brick", "4"}), o, 1},
      {"--level 0", "--level", build({"--level", "0"}), o, 1},
      {"--level 23", "--level", build({"--level", "23"}), o, 1},
      {"--level text", "--level", build({"--level", "x"}), o, 1},
      {"--background too large", "--background", build({"--background", "300"}), o, 1},
      {"--background NaN", "--background", build({"--background", "nan"}), o, 1},
      {"--nan unknown", "--nan", build({"--nan", "maybe"}), o, 1},
      {"--threads negative", "--threads", build({"--threads", "-1"}), o, 1},
      {"--stats-json under a file", "--stats-json", build({"--stats-json", "/etc/passwd/s.json"}), o, 4},
      {"--stats-json no folder", "--stats-json", build({"--stats-json", out + "/no/s.json"}), o, 4},
      {"-o under a file", "/etc/passwd/x.octv", build({}, "/etc/passwd/x.octv"), "", 4},
      {"-o no folder", "no/x.octv", build({}, out + "/no/x.octv"), "", 4},
      {"-o a folder", "output path", build({}, out), "", 4},
      {"-o exists, no --force", "--force", build({}, v), "", 4},
      {"info: no file", "file", {"info"}, "", 1},
      {"info: missing file", "nope.octv", {"info", dir.file("nope.octv")}, "", 4},
      {"info: not ours", "in.raw", {"info", "--json", in}, "", 3},
      {"export: no -o", "--output", {"export", v}, "", 1},
      {"export: missing file", "nope.octv", {"export", dir.file("nope.octv"), "-o", raw}, raw, 4},
      {"export: not ours", "in.raw", {"export", in, "-o", raw}, raw, 3},
      {"export: --endian unknown", "--endian", {"export", v, "-o", raw, "--endian", "sideways"}, raw, 1},
      {"export: -o under a file", "/etc/passwd/x.raw", {"export", v, "-o", "/etc/passwd/x.raw"}, "", 4},
      {"export: -o no folder", "no/x.raw", {"export", v, "-o", out + "/no/x.raw"}, "", 4},
      {"export: -o exists, no --force", "--force", {"export", v, "-o", in}, "", 4},
  };
  // --method, --selection, --tf with --preset, --subvolume outside the volume and a
  // wrong -o extension are in tests/tools/render_cli_test.cpp.
  const std::vector<BadRun> octrender = {
      {"no subcommand", "subcommand", {}, "", 1},
      {"render: no file", "file", {"render", "-o", png}, png, 1},
      {"render: no -o", "--output", {"render", v}, "", 1},
      {"render: missing file", "nope.octv", {"render", dir.file("nope.octv"), "-o", png}, png, 4},
      {"render: not ours", "in.raw", {"render", in, "-o", png}, png, 3},
      {"render: -o under a file", "/etc/passwd/x.png", render({}, "/etc/passwd/x.png"), "", 4},
      {"render: -o no folder", "no", render({}, out + "/no/x.png"), "", 4},
      {"--tf missing", "nope.tf", render({"--tf", dir.file("nope.tf")}), png, 4},
      {"--tf bad version", "bad.tf", render({"--tf", badTf}), png, 1},
      {"--preset unknown", "--preset", render({"--preset", "nope"}), png, 1},
      {"--size zero", "--size", render({"--size", "0x16"}), png, 1},
      {"--size too large", "--size", render({"--size", "16x99999"}), png, 1},
      {"--size fraction", "--size", render({"--size", "16.5x16"}), png, 1},
      {"--azimuth text", "--azimuth", render({"--azimuth", "abc"}), png, 1},
      {"--azimuth inf", "--azimuth", render({"--azimuth", "inf"}), png, 1},
      {"--elevation NaN", "--elevation", render({"--elevation", "nan"}), png, 1},
      {"--roll overflow", "--roll", render({"--roll", "1e400"}), png, 1},
      {"--direction zero", "--direction", render({"--direction", "0,0,0"}), png, 1},
      {"--direction two numbers", "--direction", render({"--direction", "1,2"}), png, 1},
      {"--up zero", "--up", render({"--up", "0,0,0"}), png, 1},
      {"--direction parallel to --up", "--up", render({"--direction", "0,0,1", "--up", "0,0,2"}), png, 1},
      {"--zoom zero", "--zoom", render({"--zoom", "0"}), png, 1},
      {"--pan one number", "--pan", render({"--pan", "1"}), png, 1},
      {"--step zero", "--step", render({"--step", "0"}), png, 1},
      {"--step tiny", "--step", render({"--step", "1e-9"}), png, 1},
      {"--subvolume five numbers", "--subvolume", render({"--subvolume", "1,2,3:4,5"}), png, 1},
      {"--window no width", "--window", render({"--window", "40"}), png, 1},
      {"--window zero width", "--window", render({"--window", "40,0"}), png, 1},
      {"--clip three numbers", "--clip", render({"--clip", "1,0,0"}), png, 1},
      {"--clip zero normal", "--clip", render({"--clip", "0,0,0,1"}), png, 1},
      {"--perspective 180", "--perspective", render({"--perspective", "180"}), png, 1},
      {"--perspective negative", "--perspective", render({"--perspective", "-10"}), png, 1},
      {"--perspective NaN", "--perspective", render({"--perspective", "nan"}), png, 1},
      {"--distance without --perspective", "--perspective", render({"--distance", "0.5"}), png,
       1},
      {"--distance negative", "--distance", render({"--perspective", "40", "--distance", "-1"}),
       png, 1},
      {"--perspective tm 200", "--perspective",
       render({"--perspective", "200", "--method", "tm"}), png, 1},
      {"--lut missing", "none.lut", render({"--lut", dir.file("none.lut")}), png, 4},
      {"--labels with --mip", "--mip", render({"--labels", "--mip"}), png, 1},
      {"--labels with value textures", "--texture-format",
       render({"--labels", "--method", "tm", "--texture-format", "value"}), png, 1},
      {"--gradient unknown", "--gradient", render({"--gradient", "sobel"}), png, 1},
      {"--depth-cue 2", "--depth-cue", render({"--depth-cue", "2"}), png, 1},
      {"--frames 0", "--frames", render({"--frames", "0"}), png, 1},
      {"--orbit inf", "--orbit", render({"--frames", "2", "--orbit", "inf"}), out + "/x_0000.png", 1},
      {"--threads negative", "--threads", render({"--threads", "-1"}), png, 1},
      {"--memory zero", "--memory", render({"--memory", "0"}), png, 1},
      {"--memory inf", "--memory", render({"--memory", "inf"}), png, 1},
      {"--stats-json under a file", "--stats-json", render({"--stats-json", "/etc/passwd/s.json"}), png, 4},
      {"--stats-json no folder", "--stats-json", render({"--stats-json", out + "/no/s.json"}), png, 4},
      {"info: no file", "file", {"info"}, "", 1},
      {"info: missing file", "nope.octv", {"info", "--json", dir.file("nope.octv")}, "", 4},
  };
  // clang-format on
  std::vector<test::ChildRun> runs;
  std::vector<const BadRun*> cases;
  for (const auto& [tool, list] :
       {std::pair{"octbuild", &octbuild}, std::pair{"octrender", &octrender}})
    for (const BadRun& c : *list) {
      test::ChildRun r;
      r.argv = {test::tool(tool)};
      r.argv.insert(r.argv.end(), c.argv.begin(), c.argv.end());
      r.timeoutSeconds = 60;
      runs.push_back(r);
      cases.push_back(&c);
    }
  test::runChildren(runs, 3);
  std::printf("| tool | case | flag or file | exit | message |\n| --- | --- | --- | --- | --- |\n");
  for (size_t i = 0; i < runs.size(); ++i) {
    const BadRun& c = *cases[i];
    const test::ChildRun& r = runs[i];
    const std::string tool = fs::path(r.argv[0]).filename();
    SCOPED_TRACE(tool + ": " + c.what);
    EXPECT_EQ(r.exitCode, c.exitCode) << r.out;
    EXPECT_NE(r.out.find(c.flag), std::string::npos)
        << "the message does not name " << c.flag << ": " << r.out;
    if (!c.output.empty()) {
      EXPECT_FALSE(fs::exists(c.output)) << c.output << " was written";
    }
    // The last line that says what went wrong, for the record.
    std::string line;
    for (size_t at = 0; at < r.out.size();) {
      const size_t end = std::min(r.out.find('\n', at), r.out.size());
      const std::string l = r.out.substr(at, end - at);
      if (!l.empty() && l.rfind("Run with", 0) != 0) line = l;
      at = end + 1;
    }
    for (char& ch : line)
      if (ch == '|') ch = '/';
    const std::string base = dir.path().string();
    for (size_t p; (p = line.find(base)) != std::string::npos;) line.replace(p, base.size(), "$T");
    std::printf("| %s | %s | `%s` | %d | %s |\n", tool.c_str(), c.what, c.flag.c_str(), r.exitCode,
                line.substr(0, 150).c_str());
  }
  // Nothing in out/ but what was there: no output, no temporary, no folder.
  for (const auto& e : fs::directory_iterator(out)) ADD_FAILURE() << "left in out/: " << e.path();
  EXPECT_EQ(test::readFile(v).size() > 0, true);
}

// One child per command line {tool, arguments...}, the tool by its built path.
std::vector<test::ChildRun> toolRuns(const std::vector<std::vector<std::string>>& lines) {
  std::vector<test::ChildRun> runs;
  for (const auto& l : lines) {
    test::ChildRun r;
    r.argv = {test::tool(l[0])};
    r.argv.insert(r.argv.end(), l.begin() + 1, l.end());
    runs.push_back(r);
  }
  return runs;
}

TEST(BadCommandLines, EveryCommandsHelpListsTheExitCodes) {
  const std::vector<std::vector<std::string>> helps = {
      {"octbuild", "--help"},  {"octbuild", "info", "--help"},    {"octbuild", "export", "--help"},
      {"octrender", "--help"}, {"octrender", "render", "--help"}, {"octrender", "info", "--help"}};
  std::vector<test::ChildRun> runs = toolRuns(helps);
  test::runChildren(runs, 3);
  for (size_t i = 0; i < runs.size(); ++i) {
    SCOPED_TRACE(helps[i][0] + " " + helps[i][1]);
    EXPECT_EQ(runs[i].exitCode, 0) << runs[i].out;
    for (const char* code : {"Exit codes", "0 success", "1 bad command line", "2 unusable input",
                             "3 damaged", "4 I/O error or out of memory", "5 internal error"})
      EXPECT_NE(runs[i].out.find(code), std::string::npos) << code << " in: " << runs[i].out;
  }
}

// CLI11's own refusals (an unknown flag, a missing argument, a value of the wrong
// kind) are worded as the tools' other errors: "<tool>: error: ..." on stderr, exit 1;
// --help still prints the usage and exits 0.
TEST(BadCommandLines, ParserErrorsCarryTheToolsErrorPrefix) {
  const std::vector<std::vector<std::string>> bad = {
      {"octbuild", "--bogus"},
      {"octbuild", "export"},
      {"octrender", "render", "--bogus"},
      {"octrender", "render", "x.octv", "-o", "x.png", "--frames", "many"},
      {"octsample", "knot"},
      {"octsample", "truth", "--bogus"}};
  std::vector<test::ChildRun> runs = toolRuns(bad);
  runs.push_back(toolRuns({{"octsample", "--help"}})[0]);
  test::runChildren(runs, 3);
  for (size_t i = 0; i < bad.size(); ++i) {
    SCOPED_TRACE(bad[i][0] + " " + bad[i][1]);
    EXPECT_EQ(runs[i].exitCode, 1) << runs[i].out;
    EXPECT_EQ(runs[i].out.rfind(bad[i][0] + ": error: ", 0), 0u) << runs[i].out;
    EXPECT_NE(runs[i].out.find("--help"), std::string::npos) << runs[i].out;
  }
  EXPECT_EQ(runs.back().exitCode, 0) << runs.back().out;
  EXPECT_EQ(runs.back().out.find("error"), std::string::npos) << runs.back().out;
}

}  // namespace
}  // namespace octvol
