// The figure every tool's statistics end with: how much memory the run took at most.
#pragma once

namespace octvol {

// The largest resident set size of this process so far, in MiB.
double peakRssMiB();

}  // namespace octvol
