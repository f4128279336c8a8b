// The resolution pyramid octbuild writes beside the volume (format 1.2): how many
// levels, their sizes, and how two slices of one level make a slice of the next.
//
// Level k+1 halves each axis of level k, odd sizes rounded up: voxel (i, j, l) of
// level k+1 is made from the voxels 2i..2i+1, 2j..2j+1, 2l..2l+1 of level k that
// lie in the volume (at an odd far edge, fewer than eight). NaN voxels (float
// volumes stored with --nan empty) take no part; a group of NaN only gives NaN.
#pragma once

#include <cstdint>
#include <glm/vec3.hpp>
#include <string>
#include <vector>

#include "format/layout.h"

namespace octvol {

// Levels until the coarsest fits in one brick of edge 2^brickLog2 (at least 1).
int autoLevelCount(const glm::u32vec3& dims, int brickLog2);
// Levels until the coarsest is one voxel: more would repeat it.
int maxLevelCount(const glm::u32vec3& dims);
// Dims of levels 0 .. count-1.
std::vector<glm::u32vec3> pyramidDims(const glm::u32vec3& dims, int count);

const char* reductionName(format::Reduction r);
// "mean", "max" or "mode"; throws UsageError for anything else.
format::Reduction parseReduction(const std::string& name);

// Writes slice z of level k+1 (dims (finer + 1) / 2 in x and y) from slices 2z and
// 2z+1 of level k, `upper` null when 2z is the last slice of level k. Parallel over rows.
template <class T>
void reduceSlices(const T* lower, const T* upper, const glm::u32vec3& finerDims,
                  format::Reduction reduction, T* out);

}  // namespace octvol
