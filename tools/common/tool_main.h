// The one place a tool catches errors: message on stderr, documented exit code.
#pragma once

#include <functional>
#include <string>

namespace octvol::tools {

// Exit codes shared by octbuild and octrender (listed in their --help).
enum ExitCode : int {
  kExitOk = 0,
  kExitUsage = 1,     // bad flags or values
  kExitInput = 2,     // the input volume is unusable
  kExitFormat = 3,    // an .octv file is not ours, damaged or of an unknown version
  kExitIo = 4,        // the system refused a read, write or rename
  kExitInternal = 5,  // a bug: please report it
};

inline constexpr const char* kExitCodeHelp =
    "Exit codes: 0 success, 1 bad command line, 2 unusable input volume,\n"
    "3 damaged or unknown .octv file, 4 I/O error, 5 internal error.";

// Runs body; turns octvol's exceptions into "<tool>: error: <message>" and the exit
// code above. Installs the handlers of removeOutputsOnSignal().
int runTool(const char* tool, const std::function<int()>& body);

// Installs SIGINT, SIGTERM and SIGHUP handlers that remove every pending temporary
// (format::AtomicOutput) and then end the process by the same signal, so that an
// interrupted run leaves no partial output behind.
void removeOutputsOnSignal();

// The command line as one string, for provenance.
std::string joinArgs(int argc, char** argv);

}  // namespace octvol::tools
