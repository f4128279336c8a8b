#include "common/tool_main.h"

#include <csignal>
#include <cstdio>
#include <exception>
#include <new>

#include "format/atomic_output.h"
#include "format/error.h"

namespace octvol::tools {

namespace {
void onSignal(int sig) {
  format::removeAllPendingOutputs();
  std::signal(sig, SIG_DFL);
  std::raise(sig);
}
}  // namespace

void removeOutputsOnSignal() {
  std::signal(SIGINT, onSignal);
  std::signal(SIGTERM, onSignal);
  std::signal(SIGHUP, onSignal);
}

int runTool(const char* tool, const std::function<int()>& body) {
  removeOutputsOnSignal();
  auto fail = [tool](int code, const char* what) {
    std::fprintf(stderr, "%s: error: %s\n", tool, what);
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
    return fail(kExitIo, "out of memory");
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
