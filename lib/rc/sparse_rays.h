// Pixels from rays cast sparser than pixels (RayDensity, renderer.h): each pixel is
// the bilinear blend of the four rays of the sparse grid around it, unless those
// four disagree, in which case it is marked to cast its own ray.
#pragma once

#include <cstdint>
#include <vector>

#include "lib/image/image.h"

namespace octvol {

// Fills `image` (width x height) from `sparse`, the image of sparserGrid(grid, pixels)
// (camera.h): pixel (i, j) lies at (i / pixels, j / pixels) among its rays. Where
// any channel of the four rays around a pixel spans more than `refine`, the pixel is
// left to its own ray: mask[j * width + i] = 1 (else 0). Returns how many are marked.
uint64_t blendSparseRays(const Image& sparse, double pixels, float refine, uint32_t width,
                         uint32_t height, Image& image, std::vector<uint8_t>& mask);

}  // namespace octvol
