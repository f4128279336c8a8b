// One libFuzzer target: OCTVOL_FUZZ_TARGET (set per executable in fuzz/CMakeLists.txt)
// names the entry in fuzz_entries.h that every input goes to.
#include <cstdio>
#include <cstdlib>

#include "fuzz/fuzz_entries.h"

namespace {

const octvol::fuzz::Entry& targetEntry() {
  static const octvol::fuzz::Entry* entry = [] {
    const octvol::fuzz::Entry* e = octvol::fuzz::findEntry(OCTVOL_FUZZ_TARGET);
    if (!e) {
      std::fprintf(stderr, "octvol fuzz: no entry named %s\n", OCTVOL_FUZZ_TARGET);
      std::abort();
    }
    return e;
  }();
  return *entry;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  targetEntry().run({data, size});
  return 0;
}
