#include "lib/util/text_file.h"

#include <fstream>

#include "format/atomic_output.h"
#include "format/error.h"

namespace octvol {

void checkWritable(const std::string& path, const std::string& flag) {
  try {
    format::AtomicOutput probe(path, true);  // checks the folder; creates nothing
  } catch (const IoError& e) {
    throw IoError(flag + ": " + e.what());
  }
}

void writeTextAtomically(const std::string& path, const std::string& text) {
  format::AtomicOutput out(path, true);
  {
    std::ofstream f(out.tempPath(), std::ios::binary | std::ios::trunc);
    f << text;
    if (!f.flush()) throw IoError("cannot write " + out.tempPath());
  }
  out.commit();
}

}  // namespace octvol
