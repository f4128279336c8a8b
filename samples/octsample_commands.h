// octsample's subcommands beside writing a volume (octsample.cpp).
#pragma once

namespace octvol::samples {

// `octsample truth KIND -o IMAGE ...`: argv[0] is "truth". Returns the exit code.
int runTruth(int argc, char** argv);

}  // namespace octvol::samples
