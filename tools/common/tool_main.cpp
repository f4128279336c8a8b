#include "common/tool_main.h"

#include <unistd.h>

#include <csignal>
#include <cstdio>
#include <exception>
#include <new>
#include <string_view>

#include "format/atomic_output.h"
#include "format/error.h"

namespace octvol::tools {

namespace {

// The signals whose default action ends the process and that a handler can catch.
struct StopSignal {
  int number;
  const char* name;
};
constexpr StopSignal kStopSignals[] = {
    {SIGINT, "SIGINT"},   {SIGTERM, "SIGTERM"}, {SIGHUP, "SIGHUP"},   {SIGQUIT, "SIGQUIT"},
    {SIGUSR1, "SIGUSR1"}, {SIGUSR2, "SIGUSR2"}, {SIGALRM, "SIGALRM"}, {SIGVTALRM, "SIGVTALRM"},
    {SIGPROF, "SIGPROF"}, {SIGXCPU, "SIGXCPU"}};

char gToolName[64] = "octvol";  // set once by runTool(), read by the handler

// Async-signal-safe: write(2) of fixed strings, unlink(2), then the default action.
void writeString(const char* s) {
  size_t n = 0;
  while (s[n]) ++n;
  ssize_t ignored = ::write(STDERR_FILENO, s, n);
  (void)ignored;
}

void onSignal(int sig) {
  format::removeAllPendingOutputs();
  const char* name = "a signal";
  for (const StopSignal& s : kStopSignals)
    if (s.number == sig) name = s.name;
  writeString(gToolName);
  writeString(": stopped by ");
  writeString(name);
  writeString("; unfinished outputs removed\n");
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}

}  // namespace

void removeOutputsOnSignal() {
  for (const StopSignal& s : kStopSignals) std::signal(s.number, onSignal);
  // Past a file-size limit a write then fails with EFBIG, reported as an I/O error
  // (exit 4) with the outputs removed, instead of a silent kill.
  std::signal(SIGXFSZ, SIG_IGN);
}

int runTool(const char* tool, const std::function<int()>& body, bool report) {
  std::snprintf(gToolName, sizeof(gToolName), "%s", tool);
  removeOutputsOnSignal();
  auto fail = [tool, report](int code, const char* what) {
    if (report) std::fprintf(stderr, "%s: error: %s\n", tool, what);
    return code;
  };
  try {
    return body();
  } catch (const UsageError& e) {
    return fail(kExitUsage, e.what());
  } catch (const InputError& e) {
    return fail(kExitInput, e.what());
  } catch (const FormatError& e) {
    return fail(kExitFormat, e.what());
  } catch (const IoError& e) {
    return fail(kExitIo, e.what());
  } catch (const std::bad_alloc&) {
    // Like a full disk, the system refused a resource the run needs: exit 4.
    const bool renders = std::string_view(tool).substr(0, 9) == "octrender";
    return fail(kExitIo, renders ? "out of memory: the system refused an allocation the frame "
                                   "needed; free memory, or render less at once (a smaller "
                                   "--size or --subvolume, a lower --memory)"
                                 : "out of memory: the system refused an allocation the run "
                                   "needed; free memory, or run it with fewer --threads");
  } catch (const Error& e) {
    return fail(kExitInternal, e.what());
  } catch (const std::exception& e) {
    return fail(kExitInternal, e.what());
  }
}

int commandLineRefused(const char* tool, const CLI::App& app, const CLI::ParseError& e) {
  if (e.get_exit_code() == 0) return app.exit(e);
  std::fprintf(stderr, "%s: error: %s\nRun with --help for more information.\n", tool, e.what());
  return kExitUsage;
}

std::string joinArgs(int argc, char** argv) {
  std::string s;
  for (int i = 0; i < argc; ++i) {
    if (i) s += ' ';
    std::string a = argv[i];
    bool quote = a.empty() || a.find_first_of(" \t'\"$") != std::string::npos;
    s += quote ? "'" + a + "'" : a;
  }
  return s;
}

}  // namespace octvol::tools
