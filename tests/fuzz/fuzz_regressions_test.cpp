// Replays every input a fuzz target once crashed on (tests/fuzz_regressions/<target>/)
// and the committed seeds (fuzz/seeds/<target>/) through the same entry functions the
// libFuzzer targets call, in the ordinary build: each must end in success or one of
// our error types, never another exception or a crash.
#include <gtest/gtest.h>

#include <algorithm>
#include <filesystem>
#include <string>
#include <vector>

#include "fuzz/fuzz_entries.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

namespace fs = std::filesystem;

// Inputs under root/<target>/, as (target, file) pairs, in a stable order.
std::vector<std::pair<std::string, fs::path>> inputsUnder(const fs::path& root) {
  std::vector<std::pair<std::string, fs::path>> out;
  if (!fs::is_directory(root)) return out;
  for (const fs::directory_entry& dir : fs::directory_iterator(root)) {
    if (!dir.is_directory()) continue;
    for (const fs::directory_entry& f : fs::directory_iterator(dir.path()))
      if (f.is_regular_file()) out.emplace_back(dir.path().filename().string(), f.path());
  }
  std::sort(out.begin(), out.end());
  return out;
}

void replayAll(const fs::path& root) {
  for (const auto& [target, file] : inputsUnder(root)) {
    SCOPED_TRACE(file.string());
    const fuzz::Entry* entry = fuzz::findEntry(target);
    // A folder must name a target, or its inputs would silently never run.
    ASSERT_NE(entry, nullptr) << "no fuzz target named " << target;
    const std::vector<uint8_t> bytes = test::readFile(file.string());
    EXPECT_NO_THROW(entry->run(bytes));
  }
}

TEST(FuzzRegressions, CrashInputsEndCleanly) {
  const fs::path root = fs::path(OCTVOL_SOURCE_DIR) / "tests" / "fuzz_regressions";
  ASSERT_TRUE(fs::is_directory(root)) << root;
  replayAll(root);
}

TEST(FuzzRegressions, CommittedSeedsEndCleanly) {
  const fs::path root = fs::path(OCTVOL_SOURCE_DIR) / "fuzz" / "seeds";
  ASSERT_FALSE(inputsUnder(root).empty()) << "no seeds under " << root;
  replayAll(root);
}

TEST(FuzzRegressions, EveryTargetHasAnEntry) {
  for (const char* name : {"fuzz_octv_open", "fuzz_block_extract", "fuzz_render", "fuzz_raw_import",
                           "fuzz_nifti_import", "fuzz_nrrd_import", "fuzz_tiff_import",
                           "fuzz_dicom_import", "fuzz_transfer_function"})
    EXPECT_NE(fuzz::findEntry(name), nullptr) << name;
  EXPECT_EQ(fuzz::findEntry("fuzz_no_such_target"), nullptr);
}

}  // namespace
}  // namespace octvol
