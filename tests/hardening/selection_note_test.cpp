// A --selection forced by name that leaves part of the transfer function's support
// out changes the image: voxels there are not rendered. That was said only under
// --stats (issue 17); now it is said on stderr whenever it happens, and the
// statistics record it (selection_covers_support).
#include <gtest/gtest.h>

#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "tests/test_util.h"

namespace octvol {
namespace {

TEST(SelectionNote, AForcedSelectionThatLeavesVoxelsOutSaysSo) {
  test::TempDir dir;
  // Values 0..249 in a ramp along x: the ramp preset's support starts well below 200.
  std::vector<uint8_t> v(50 * 20 * 20);
  for (size_t i = 0; i < v.size(); ++i) v[i] = uint8_t(5 * (i % 50));
  test::writeFile(dir.file("ramp.raw"), v);
  const std::string octv = dir.file("ramp.octv");
  test::RunResult r =
      test::run(test::tool("octbuild") + " " + dir.file("ramp.raw") +
                " --dims 50,20,20 --range top=200:255 --range all=1:255 -q -o " + octv);
  ASSERT_EQ(r.exitCode, 0) << r.out;
  const std::string render = test::tool("octrender") + " render " + octv +
                             " --size 24x16 --preset ramp --stats-json " + dir.file("s.json") +
                             " --force -o " + dir.file("a.png");
  r = test::run(render + " --selection top");
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_NE(r.out.find("selection top [200, 255] does not cover the transfer function's support"),
            std::string::npos)
      << r.out;
  nlohmann::json j = nlohmann::json::parse(test::readFile(dir.file("s.json")));
  EXPECT_EQ(j["selection_covers_support"], false);
  // The selection chosen by default covers the support: nothing is said.
  r = test::run(render);
  ASSERT_EQ(r.exitCode, 0) << r.out;
  EXPECT_EQ(r.out.find("does not cover"), std::string::npos) << r.out;
  j = nlohmann::json::parse(test::readFile(dir.file("s.json")));
  EXPECT_EQ(j["selection_covers_support"], true);
}

}  // namespace
}  // namespace octvol
