#include "format/hdf5_util.h"

#include <cerrno>
#include <cstdlib>
#include <cstring>
#include <mutex>

namespace octvol::h5 {

namespace {

// HDF5 1.10 closes every file still open when the process exits, and crashes doing
// so for a file whose H5Fclose failed (a full disk: its metadata cannot be flushed).
// Every id octvol opens is closed by its owner, so the library's exit-time cleanup
// has nothing to do: it is turned off before the first HDF5 call.
const bool kNoCleanupAtExit = [] { return H5dont_atexit() >= 0; }();

}  // namespace

void quietErrors() {
  static std::once_flag once;
  std::call_once(once, [] { H5Eset_auto2(H5E_DEFAULT, nullptr, nullptr); });
}

namespace {
herr_t collect(unsigned n, const H5E_error2_t* err, void* data) {
  auto* out = static_cast<std::string*>(data);
  if (err->desc && *err->desc) {
    if (!out->empty()) out->append("; ");
    out->append(err->desc);
  }
  (void)n;
  return 0;
}
}  // namespace

std::string errorStack() {
  std::string out;
  H5Ewalk2(H5E_DEFAULT, H5E_WALK_DOWNWARD, collect, &out);
  H5Eclear2(H5E_DEFAULT);
  return out;
}

int systemErrorIn(const std::string& stack) {
  // HDF5's POSIX driver words a refused read or write as "..., errno = 28, ...".
  const char* key = "errno = ";
  const size_t at = stack.find(key);
  if (at == std::string::npos) return 0;
  return std::atoi(stack.c_str() + at + std::strlen(key));
}

std::string systemErrorMessage(const std::string& what, int err) {
  std::string m = what + ": " + std::strerror(err);
  if (err == ENOSPC || err == EDQUOT)
    m += " (free space there, or write to another folder)";
  else if (err == EFBIG)
    m += " (the file-size limit, ulimit -f, is too small for this output)";
  return m;
}

}  // namespace octvol::h5
