// Combining partial images of one frame, drawn by different processes from parts of
// the scene that rays meet one after another (sort-last parallel rendering, lib/mpi/).
//
// Compositing is the raycaster's own front-to-back rule applied to whole partial
// pixels: a pixel of the parts in front (premultiplied, opacity a) takes (1 - a) of
// the pixel behind. Applied part by part in the view's order it gives the pixel a
// single process composites sample by sample, up to float rounding. For MIP the
// partial pixels hold the raw maximum (renderer.h's RenderSetup::share) and combine
// by maximum, which is exact.
#pragma once

#include <cstddef>

namespace octvol {

// pixels of `behind` composited under `front` (4 floats each), into `front`.
void compositeUnder(float* front, const float* behind, size_t pixels);

// MIP partial pixels (taken, 0, 0, maximum): `into` becomes the maximum of both,
// counting only pixels where a sample was taken.
void combineMaximum(float* into, const float* other, size_t pixels);

}  // namespace octvol
