// octsample's subcommands beside writing a volume (octsample.cpp).
#pragma once

#include <glm/vec3.hpp>
#include <string>

namespace octvol::samples {

// "X,Y,Z" (or "XxYxZ"), each a whole number in [1, 2^31]; UsageError naming --dims.
glm::u32vec3 parseDims(const std::string& text);

// `octsample truth KIND -o IMAGE ...`: argv[0] is "truth". Returns the exit code.
int runTruth(int argc, char** argv);

}  // namespace octvol::samples
