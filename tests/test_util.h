// Helpers shared by the tests: scratch folders, files, running the tools.
#pragma once

#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

namespace octvol::test {

// A fresh folder under the system temp dir, removed with everything in it at scope end.
class TempDir {
 public:
  TempDir();
  ~TempDir();
  TempDir(const TempDir&) = delete;
  TempDir& operator=(const TempDir&) = delete;
  const std::filesystem::path& path() const { return path_; }
  std::string file(const std::string& name) const { return (path_ / name).string(); }

 private:
  std::filesystem::path path_;
};

void writeFile(const std::string& path, const void* data, size_t bytes);
void writeFile(const std::string& path, const std::vector<uint8_t>& bytes);
std::vector<uint8_t> readFile(const std::string& path);

// Result of running a command through /bin/sh.
struct RunResult {
  int exitCode = -1;  // the exit status, or 128 + signal
  std::string out;    // stdout and stderr together
};
// Runs `cmd` with stderr merged into stdout; env assignments may prefix it.
RunResult run(const std::string& cmd);
// Path of one of the built tools (octbuild, octrender, octsample).
std::string tool(const std::string& name);

// The process's limit on file size (RLIMIT_FSIZE) lowered to `bytes`, with SIGXFSZ
// ignored so that a write past it fails with EFBIG, as on a full disk; both restored at
// scope end. active() is false when the limit could not be read or set.
class FileSizeLimit {
 public:
  explicit FileSizeLimit(uint64_t bytes);
  ~FileSizeLimit();
  FileSizeLimit(const FileSizeLimit&) = delete;
  FileSizeLimit& operator=(const FileSizeLimit&) = delete;
  bool active() const { return active_; }

 private:
  bool active_ = false, saved_ = false;
  uint64_t oldSoft_ = 0, oldHard_ = 0;
  void (*oldHandler_)(int) = nullptr;
};

// Deterministic pseudo-random bytes (splitmix64), for volumes and offsets.
std::vector<uint8_t> randomBytes(size_t n, uint64_t seed);

}  // namespace octvol::test
