#include "format/run_files.h"

#include <sys/stat.h>

#include <filesystem>

#include "format/atomic_output.h"
#include "format/error.h"

namespace octvol::format {

RunFiles::Entry RunFiles::entryOf(const std::string& path, const std::string& label) {
  namespace fs = std::filesystem;
  Entry e;
  e.path = path;
  e.label = label;
  std::error_code ec;
  const fs::path canonical = fs::weakly_canonical(fs::absolute(path, ec), ec);
  e.canonical = ec ? path : canonical.string();
  struct stat st {};
  if (::stat(path.c_str(), &st) == 0) {  // follows links: a link to the input is the input
    e.exists = true;
    e.device = st.st_dev;
    e.inode = st.st_ino;
  }
  return e;
}

bool RunFiles::sameFile(const Entry& a, const Entry& b) {
  if (a.exists && b.exists) return a.device == b.device && a.inode == b.inode;
  return a.canonical == b.canonical;
}

void RunFiles::addInput(const std::string& path, const std::string& what) {
  if (!path.empty()) inputs_.push_back(entryOf(path, what));
}

void RunFiles::addOutput(const std::string& path, const std::string& flag) {
  if (path == "-")
    throw UsageError(flag +
                     " -: writing to standard output is not supported; name a file (for "
                     "example out.png)");
  const Entry out = entryOf(path, flag);
  for (const Entry& in : inputs_)
    if (sameFile(out, in))
      throw UsageError(flag + " " + path + " is " + in.label + " (" + in.path +
                       "): writing it would destroy what the run reads; name another file");
  for (const Entry& earlier : outputs_)
    if (sameFile(out, earlier))
      throw UsageError(flag + " " + path + " is also the file of " + earlier.label + " (" +
                       earlier.path + "): each output needs a file of its own");
  try {
    AtomicOutput::checkTarget(path, force_);  // the target's own checks
  } catch (const IoError& e) {
    throw IoError(flag + ": " + e.what());
  }
  outputs_.push_back(out);
}

}  // namespace octvol::format
