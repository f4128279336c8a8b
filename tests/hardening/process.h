// Child processes for the hardening tests: the tools run without a shell, under an
// address-space limit and a time limit, several at once, so that a crash, a hang or
// a runaway allocation shows as such instead of taking the test binary down.
#pragma once

#include <sys/types.h>

#include <cstdint>
#include <string>
#include <vector>

namespace octvol::test {

struct ChildRun {
  std::vector<std::string> argv;   // argv[0] is the program's path
  uint64_t addressSpaceBytes = 0;  // RLIMIT_AS of the child; 0: inherited (and under a
                                   // sanitizer, whose shadow memory needs terabytes)
  double timeoutSeconds = 60;      // then SIGKILL
  // Results.
  int exitCode = -1;  // exit status, or 128 + signal
  bool timedOut = false;
  double seconds = 0;  // wall time
  std::string out;     // stdout and stderr together
};

// Starts argv with stdout and stderr to `outPath`; the child gets `addressSpaceBytes`.
pid_t spawnChild(const std::vector<std::string>& argv, const std::string& outPath,
                 uint64_t addressSpaceBytes = 0);

// Runs every entry of `runs`, at most `atOnce` at a time, filling in the results.
void runChildren(std::vector<ChildRun>& runs, int atOnce = 2);

}  // namespace octvol::test
