#include "lib/util/peak_rss.h"

#include <sys/resource.h>

namespace octvol {

double peakRssMiB() {
  rusage ru{};
  getrusage(RUSAGE_SELF, &ru);
  return double(ru.ru_maxrss) / 1024.0;  // KiB on Linux
}

}  // namespace octvol
