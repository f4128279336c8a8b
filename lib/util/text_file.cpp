#include "lib/util/text_file.h"

#include <cerrno>
#include <cstring>
#include <fstream>

#include "format/atomic_output.h"
#include "format/error.h"

namespace octvol {

void writeTextAtomically(const std::string& path, const std::string& text, bool overwrite) {
  format::AtomicOutput out(path, overwrite);
  {
    errno = 0;
    std::ofstream f(out.tempPath(), std::ios::binary | std::ios::trunc);
    f << text;
    if (!f.flush())
      throw IoError("cannot write " + path + " (via " + out.tempPath() +
                    "): " + std::strerror(errno ? errno : EIO));
  }
  out.commit();
}

}  // namespace octvol
