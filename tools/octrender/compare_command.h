// octrender compare A B: the error metrics of lib/image/metrics.h between two image
// files, for the evaluation scripts and for checking a render by hand.
#pragma once

#include <CLI/CLI.hpp>
#include <string>

namespace octvol::tools {

struct CompareArgs {
  std::string a, b;
  bool json = false;
  bool rgb = false;  // ignore alpha
};

CLI::App* addCompareCommand(CLI::App& app, CompareArgs& args);
int runCompare(const CompareArgs& args);

}  // namespace octvol::tools
