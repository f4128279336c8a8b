// The error types users can cause, and check macros for our own invariants.
//
// User-caused failures throw one of the Error subclasses with a message that names
// the file, dataset or flag involved and says what to do. Invariant violations are
// bugs: OCTVOL_CHECK aborts with file and line in every build; OCTVOL_DCHECK only in
// debug builds. format/ is the bottom layer, so lib/ and tools/ use these too.
#pragma once

#include <cstdio>
#include <cstdlib>
#include <stdexcept>
#include <string>

namespace octvol {

class Error : public std::runtime_error {
 public:
  using std::runtime_error::runtime_error;
};

// The input volume is unusable: wrong size, unknown type, NaN, bad header.
class InputError : public Error {
 public:
  using Error::Error;
};

// An .octv file is not ours, is damaged, truncated, or of an unknown version.
class FormatError : public Error {
 public:
  using Error::Error;
};

// The operating system refused: open, read, write, rename, mmap.
class IoError : public Error {
 public:
  using Error::Error;
};

// Options that do not make sense together or have values out of range.
class UsageError : public Error {
 public:
  using Error::Error;
};

[[noreturn]] inline void checkFailed(const char* expr, const char* file, int line) {
  std::fprintf(stderr, "octvol: internal check failed: %s at %s:%d\n", expr, file, line);
  std::abort();
}

}  // namespace octvol

#define OCTVOL_CHECK(expr) ((expr) ? (void)0 : ::octvol::checkFailed(#expr, __FILE__, __LINE__))
#ifdef NDEBUG
#define OCTVOL_DCHECK(expr) ((void)0)
#else
#define OCTVOL_DCHECK(expr) OCTVOL_CHECK(expr)
#endif
