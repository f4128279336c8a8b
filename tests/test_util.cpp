#include "tests/test_util.h"

#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <array>
#include <csignal>
#include <cstdio>
#include <fstream>
#include <random>
#include <stdexcept>

namespace octvol::test {

TempDir::TempDir() {
  std::string templ = (std::filesystem::temp_directory_path() / "octvol-test-XXXXXX").string();
  if (!mkdtemp(templ.data())) throw std::runtime_error("mkdtemp failed");
  path_ = templ;
}

TempDir::~TempDir() {
  std::error_code ec;
  std::filesystem::remove_all(path_, ec);
}

void writeFile(const std::string& path, const void* data, size_t bytes) {
  std::ofstream f(path, std::ios::binary | std::ios::trunc);
  f.write(static_cast<const char*>(data), std::streamsize(bytes));
  if (!f) throw std::runtime_error("cannot write " + path);
}

void writeFile(const std::string& path, const std::vector<uint8_t>& bytes) {
  writeFile(path, bytes.data(), bytes.size());
}

std::vector<uint8_t> readFile(const std::string& path) {
  std::ifstream f(path, std::ios::binary);
  if (!f) throw std::runtime_error("cannot read " + path);
  return std::vector<uint8_t>(std::istreambuf_iterator<char>(f), {});
}

RunResult run(const std::string& cmd) {
  RunResult r;
  FILE* p = popen((cmd + " 2>&1").c_str(), "r");
  if (!p) return r;
  std::array<char, 4096> buf;
  size_t n;
  while ((n = fread(buf.data(), 1, buf.size(), p)) > 0) r.out.append(buf.data(), n);
  int status = pclose(p);
  if (WIFEXITED(status))
    r.exitCode = WEXITSTATUS(status);
  else if (WIFSIGNALED(status))
    r.exitCode = 128 + WTERMSIG(status);
  return r;
}

std::string tool(const std::string& name) { return std::string(OCTVOL_BIN_DIR) + "/" + name; }

std::vector<uint8_t> randomBytes(size_t n, uint64_t seed) {
  std::vector<uint8_t> out(n);
  uint64_t s = seed;
  for (size_t i = 0; i < n; ++i) {
    s += 0x9E3779B97F4A7C15ull;
    uint64_t z = s;
    z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
    z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
    out[i] = uint8_t(z ^ (z >> 31));
  }
  return out;
}

FileSizeLimit::FileSizeLimit(uint64_t bytes) {
  rlimit old{};
  if (getrlimit(RLIMIT_FSIZE, &old) != 0) return;
  oldSoft_ = old.rlim_cur;
  oldHard_ = old.rlim_max;
  oldHandler_ = std::signal(SIGXFSZ, SIG_IGN);
  saved_ = true;
  rlimit small = old;
  small.rlim_cur = bytes;
  active_ = setrlimit(RLIMIT_FSIZE, &small) == 0;
}

FileSizeLimit::~FileSizeLimit() {
  if (!saved_) return;  // getrlimit failed: nothing was changed
  const rlimit old{rlim_t(oldSoft_), rlim_t(oldHard_)};
  setrlimit(RLIMIT_FSIZE, &old);
  std::signal(SIGXFSZ, oldHandler_);
}

}  // namespace octvol::test
