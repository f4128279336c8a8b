#include "tests/hardening/process.h"

#include <fcntl.h>
#include <signal.h>
#include <sys/resource.h>
#include <sys/wait.h>
#include <unistd.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <thread>

namespace octvol::test {

namespace {

// The tools a sanitized test build runs are sanitized too, and a sanitizer reserves
// terabytes of shadow memory at start: under one, the address-space cap stays off
// (gcc says so by __SANITIZE_ADDRESS__, clang 14 by __has_feature).
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
constexpr bool kChildrenSanitized = true;
#elif defined(__has_feature)
#if __has_feature(address_sanitizer) || __has_feature(thread_sanitizer)
constexpr bool kChildrenSanitized = true;
#else
constexpr bool kChildrenSanitized = false;
#endif
#else
constexpr bool kChildrenSanitized = false;
#endif

}  // namespace

pid_t spawnChild(const std::vector<std::string>& argv, const std::string& outPath,
                 uint64_t addressSpaceBytes) {
  std::vector<char*> args;
  for (const std::string& a : argv) args.push_back(const_cast<char*>(a.c_str()));
  args.push_back(nullptr);
  const pid_t pid = fork();
  if (pid != 0) return pid;
  // In the child: only async-signal-safe calls until exec.
  const int fd = ::open(outPath.c_str(), O_WRONLY | O_CREAT | O_TRUNC, 0644);
  if (fd >= 0) {
    dup2(fd, STDOUT_FILENO);
    dup2(fd, STDERR_FILENO);
    ::close(fd);
  }
  if (addressSpaceBytes > 0 && !kChildrenSanitized) {
    rlimit lim{addressSpaceBytes, addressSpaceBytes};
    setrlimit(RLIMIT_AS, &lim);
  }
  execv(args[0], args.data());
  _exit(127);
}

void runChildren(std::vector<ChildRun>& runs, int atOnce) {
  using Clock = std::chrono::steady_clock;
  struct Running {
    size_t index;
    pid_t pid;
    Clock::time_point deadline;
    std::string outPath;
    Clock::time_point start;
  };
  const std::string base = (std::filesystem::temp_directory_path() /
                            ("octvol-child-" + std::to_string(::getpid()) + "-"))
                               .string();
  std::vector<Running> running;
  size_t next = 0;
  while (next < runs.size() || !running.empty()) {
    while (next < runs.size() && int(running.size()) < atOnce) {
      ChildRun& r = runs[next];
      const std::string out = base + std::to_string(next) + ".out";
      running.push_back({next, spawnChild(r.argv, out, r.addressSpaceBytes),
                         Clock::now() + std::chrono::duration_cast<Clock::duration>(
                                            std::chrono::duration<double>(r.timeoutSeconds)),
                         out, Clock::now()});
      ++next;
    }
    for (size_t k = 0; k < running.size();) {
      Running& c = running[k];
      ChildRun& r = runs[c.index];
      int status = 0;
      pid_t done = waitpid(c.pid, &status, WNOHANG);
      if (done == 0 && Clock::now() > c.deadline) {
        r.timedOut = true;
        kill(c.pid, SIGKILL);
        done = waitpid(c.pid, &status, 0);
      }
      if (done == 0) {
        ++k;
        continue;
      }
      r.seconds = std::chrono::duration<double>(Clock::now() - c.start).count();
      if (WIFEXITED(status))
        r.exitCode = WEXITSTATUS(status);
      else if (WIFSIGNALED(status))
        r.exitCode = 128 + WTERMSIG(status);
      std::ifstream f(c.outPath, std::ios::binary);
      r.out.assign(std::istreambuf_iterator<char>(f), {});
      std::remove(c.outPath.c_str());
      running.erase(running.begin() + long(k));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(2));
  }
}

}  // namespace octvol::test
