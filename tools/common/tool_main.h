// The one place a tool catches errors: message on stderr, documented exit code.
#pragma once

#include <CLI/CLI.hpp>
#include <functional>
#include <string>

namespace octvol::tools {

// Exit codes shared by octbuild and octrender (listed in their --help).
enum ExitCode : int {
  kExitOk = 0,
  kExitUsage = 1,     // bad flags or values
  kExitInput = 2,     // the input volume is unusable
  kExitFormat = 3,    // an .octv file is not ours, damaged or of an unknown version
  kExitIo = 4,        // the system refused a read, write, rename or memory
  kExitInternal = 5,  // a bug: please report it
};

inline constexpr const char* kExitCodeHelp =
    "Exit codes: 0 success, 1 bad command line, 2 unusable input volume,\n"
    "3 damaged or unknown .octv file, 4 I/O error or out of memory, 5 internal error.";

// Runs body; turns octvol's exceptions into "<tool>: error: <message>" (printed
// only when `report`: the ranks of a parallel run other than rank 0 stay silent) and
// the exit code above. Installs the handlers of removeOutputsOnSignal().
int runTool(const char* tool, const std::function<int()>& body, bool report = true);

// What a tool returns when CLI11 refuses its command line: --help (and the like,
// CLI11's exit code 0) prints as CLI11 prints it and returns 0; any other error prints
// "<tool>: error: <CLI11's message>" and the --help hint on stderr, as runTool() words
// octvol's own errors, and returns kExitUsage.
int commandLineRefused(const char* tool, const CLI::App& app, const CLI::ParseError& e);

// Installs handlers for the signals that would end the process (INT, TERM, HUP, QUIT,
// USR1, USR2, ALRM, VTALRM, PROF, XCPU) that remove every pending temporary
// (format::AtomicOutput), say so on stderr, and then end the process by the same
// signal, so that a stopped run leaves no partial output behind; and ignores SIGXFSZ,
// so that a write past a file-size limit fails (EFBIG) and is reported as an I/O
// error. SIGKILL cannot be caught: the next run's AtomicOutput reclaims what it leaves.
void removeOutputsOnSignal();

// The command line as one string, for provenance.
std::string joinArgs(int argc, char** argv);

}  // namespace octvol::tools
