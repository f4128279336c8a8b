// Helpers shared by the volume-source tests.
#pragma once

#include <gtest/gtest.h>

#include <algorithm>
#include <exception>
#include <string>
#include <vector>

#include "lib/volume/volume_source.h"

namespace octvol::test {

// Reads the whole volume in slabs of `slab` slices (the last one may be shorter).
inline std::vector<uint8_t> readAll(VolumeSource& src, uint32_t slab) {
  const VolumeInfo& info = src.info();
  std::vector<uint8_t> out(info.voxelCount() * info.sampleBytes());
  for (uint32_t z = 0; z < info.dims.z; z += slab) {
    const uint32_t nz = std::min(slab, info.dims.z - z);
    src.readSlab(z, nz, out.data() + z * info.sliceBytes());
  }
  return out;
}

// The message of the E that f throws; fails the test if it throws nothing or another type.
template <class E, class F>
std::string messageOf(F&& f) {
  try {
    f();
  } catch (const E& e) {
    return e.what();
  } catch (const std::exception& e) {
    ADD_FAILURE() << "threw the wrong type: " << e.what();
    return {};
  }
  ADD_FAILURE() << "threw nothing";
  return {};
}

inline bool contains(const std::string& s, const std::string& part) {
  return s.find(part) != std::string::npos;
}

}  // namespace octvol::test
