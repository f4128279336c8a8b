// Which level of a file's resolution pyramid (format 1.2) a run draws.
//
// A level's voxel covers 2^level voxels of level 0 per axis. Under the parallel
// projection every voxel of a level projects to the same size, so the per-block
// rule ("the coarsest level whose voxel, projected, is no larger than a pixel")
// picks one level for every block of a frame, and, since that size does not depend
// on the view's direction, for every frame of a turntable.
#pragma once

#include <optional>

#include "format/reader.h"
#include "lib/rc/renderer.h"
#include "lib/view/camera.h"

namespace octvol {

struct LodRequest {
  std::optional<int> level;  // a fixed level; none: auto
  // Auto: the coarsest level whose voxel's longest side, projected, is at most `bias`
  // pixels (1: no larger than a pixel; 2 goes one level coarser, 0.5 one finer).
  double bias = 1.0;
};

struct LodChoice {
  int level = 0;
  double voxelPixels = 0;  // the chosen level's voxel (longest side) in pixels
};

// Throws UsageError for a fixed level the file lacks or a bias that is not positive.
// `camera` is the one frames render with (supersampled, if they are).
LodChoice chooseLevel(const format::OctvFile& file, const CameraSpec& camera,
                      const LodRequest& request);

// `setup` for a renderer of `file`'s level `level`: a subvolume (level-0 voxels,
// checked against level 0 as a level-0 renderer checks it) widened to the level's
// voxels that meet it.
RenderSetup setupForLevel(const format::OctvFile& file, const RenderSetup& setup, int level);

}  // namespace octvol
