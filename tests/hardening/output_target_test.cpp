// Files the tools must never destroy (issue 17): an output path that names a device,
// FIFO, socket or folder is refused, --force or not, and left as it was; a symbolic
// link is written through (it keeps pointing at the new file); a dangling one is
// refused; a replaced file keeps its permission bits; and of two runs writing the
// same new target without --force, the second to finish fails and replaces nothing.
#include <gtest/gtest.h>
#include <sys/socket.h>
#include <sys/stat.h>
#include <sys/un.h>
#include <unistd.h>

#include <cstring>
#include <filesystem>
#include <fstream>
#include <string>
#include <vector>

#include "format/atomic_output.h"
#include "format/error.h"
#include "tests/hardening/process.h"
#include "tests/test_util.h"

namespace octvol {
namespace {

namespace fs = std::filesystem;

// Writes `text` through an AtomicOutput for `target` and commits it.
void writeThrough(const std::string& target, bool overwrite, const std::string& text) {
  format::AtomicOutput out(target, overwrite);
  std::ofstream(out.tempPath(), std::ios::binary) << text;
  out.commit();
}

std::string contents(const std::string& path) {
  const std::vector<uint8_t> b = test::readFile(path);
  return std::string(b.begin(), b.end());
}

// A UNIX socket bound at `path` (the file stays after the descriptor closes).
void makeSocket(const std::string& path) {
  const int fd = ::socket(AF_UNIX, SOCK_STREAM, 0);
  ASSERT_GE(fd, 0);
  sockaddr_un a{};
  a.sun_family = AF_UNIX;
  ASSERT_LT(path.size(), sizeof(a.sun_path));
  std::memcpy(a.sun_path, path.c_str(), path.size() + 1);
  ASSERT_EQ(::bind(fd, reinterpret_cast<const sockaddr*>(&a), sizeof(a)), 0) << path;
  ::close(fd);
}

std::vector<std::string> hidden(const fs::path& dir) {
  std::vector<std::string> out;
  for (const auto& e : fs::directory_iterator(dir))
    if (e.path().filename().string()[0] == '.') out.push_back(e.path().filename().string());
  return out;
}

TEST(OutputTargets, SpecialFilesAreNeverReplacedForceOrNot) {
  test::TempDir dir;
  const std::string fifo = dir.file("fifo"), sock = dir.file("s.sock"), folder = dir.file("d");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  makeSocket(sock);
  fs::create_directory(folder);
  const struct {
    std::string path;
    const char* kind;
    fs::file_type type;
  } cases[] = {{fifo, "a FIFO", fs::file_type::fifo},
               {sock, "a socket", fs::file_type::socket},
               {folder, "a folder", fs::file_type::directory}};
  for (const auto& c : cases)
    for (bool force : {false, true}) {
      SCOPED_TRACE(c.path + (force ? " with --force" : ""));
      try {
        writeThrough(c.path, force, "x");
        ADD_FAILURE() << "replaced";
      } catch (const IoError& e) {
        EXPECT_NE(std::string(e.what()).find(c.kind), std::string::npos) << e.what();
      }
      EXPECT_EQ(fs::symlink_status(c.path).type(), c.type) << "the target was changed";
    }
  EXPECT_TRUE(hidden(dir.path()).empty()) << "temporary left: " << hidden(dir.path()).front();
}

// Through the tools: octbuild and export to a FIFO with --force exit 4 and leave it a
// FIFO (the first campaign's /dev/null case, on a FIFO so that a broken build cannot
// destroy the machine's /dev/null).
TEST(OutputTargets, ToolsRefuseAFifoAsOutputWithForce) {
  test::TempDir dir;
  const std::vector<uint8_t> voxels = test::randomBytes(20 * 18 * 16, 3);
  test::writeFile(dir.file("in.raw"), voxels);
  const std::string fifo = dir.file("out.octv");
  ASSERT_EQ(::mkfifo(fifo.c_str(), 0644), 0);
  std::vector<test::ChildRun> runs(2);
  runs[0].argv = {test::tool("octbuild"),
                  dir.file("in.raw"),
                  "--dims",
                  "20,18,16",
                  "-o",
                  fifo,
                  "--force",
                  "-q"};
  // A real .octv to export from, then the export to the FIFO.
  runs[1].argv = {test::tool("octbuild"),
                  dir.file("in.raw"),
                  "--dims",
                  "20,18,16",
                  "-o",
                  dir.file("v.octv"),
                  "-q"};
  test::runChildren(runs);
  EXPECT_EQ(runs[0].exitCode, 4) << runs[0].out;
  EXPECT_NE(runs[0].out.find("is a FIFO, not a regular file"), std::string::npos) << runs[0].out;
  ASSERT_EQ(runs[1].exitCode, 0) << runs[1].out;
  std::vector<test::ChildRun> exp(1);
  exp[0].argv = {test::tool("octbuild"), "export", dir.file("v.octv"), "-o", fifo, "--force"};
  test::runChildren(exp);
  EXPECT_EQ(exp[0].exitCode, 4) << exp[0].out;
  EXPECT_NE(exp[0].out.find("FIFO"), std::string::npos) << exp[0].out;
  EXPECT_TRUE(fs::is_fifo(fs::symlink_status(fifo)));
  EXPECT_TRUE(hidden(dir.path()).empty()) << "temporary left: " << hidden(dir.path()).front();
}

TEST(OutputTargets, ALinkIsWrittenThroughAndADanglingOneRefused) {
  test::TempDir dir;
  const std::string file = dir.file("real.txt"), link = dir.file("link.txt");
  writeThrough(file, false, "old");
  fs::create_symlink(file, link);
  writeThrough(link, true, "new");
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(link))) << "the link was replaced by a file";
  EXPECT_EQ(fs::read_symlink(link), fs::path(file));
  EXPECT_EQ(contents(file), "new");
  // Without --force the link's existing target is not replaced.
  EXPECT_THROW(writeThrough(link, false, "newer"), IoError);
  EXPECT_EQ(contents(file), "new");
  // A link to nothing: refused, and the link stays.
  const std::string dangling = dir.file("dangling.txt");
  fs::create_symlink(dir.file("missing.txt"), dangling);
  try {
    writeThrough(dangling, true, "x");
    ADD_FAILURE() << "wrote through a dangling link";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("does not exist"), std::string::npos) << e.what();
  }
  EXPECT_TRUE(fs::is_symlink(fs::symlink_status(dangling)));
  EXPECT_FALSE(fs::exists(dir.file("missing.txt")));
}

TEST(OutputTargets, AReplacedFileKeepsItsPermissionBits) {
  test::TempDir dir;
  const std::string file = dir.file("private.octv");
  for (mode_t mode : {mode_t(0600), mode_t(0640), mode_t(0755)}) {
    writeThrough(file, true, "a");
    ASSERT_EQ(::chmod(file.c_str(), mode), 0);
    writeThrough(file, true, "b");
    struct stat st {};
    ASSERT_EQ(::stat(file.c_str(), &st), 0);
    EXPECT_EQ(st.st_mode & 07777, mode);
    EXPECT_EQ(contents(file), "b");
  }
}

TEST(OutputTargets, OfTwoRunsToOneNewTargetTheSecondFailsAndReplacesNothing) {
  test::TempDir dir;
  const std::string target = dir.file("new.octv");
  format::AtomicOutput first(target, false), second(target, false);
  std::ofstream(first.tempPath(), std::ios::binary) << "first";
  std::ofstream(second.tempPath(), std::ios::binary) << "second";
  first.commit();
  try {
    second.commit();
    ADD_FAILURE() << "the second run replaced the first's file";
  } catch (const IoError& e) {
    EXPECT_NE(std::string(e.what()).find("appeared while this run was writing it"),
              std::string::npos)
        << e.what();
  }
  EXPECT_EQ(contents(target), "first");
  // With --force the second would have replaced it.
  format::AtomicOutput third(target, true);
  std::ofstream(third.tempPath(), std::ios::binary) << "third";
  third.commit();
  EXPECT_EQ(contents(target), "third");
}

}  // namespace
}  // namespace octvol
