// A render run over the ranks of an MPI job (sort-last parallel raycasting): every
// rank opens the same .octv file, takes one part of the scene (the blocks of one
// box of a k-d tree over the bricks, balanced by the blocks' cost:
// lib/blocks/block_partition.h), loads only the bricks of its part through its own
// brick cache, and renders them into a partial image; the ranks composite the
// partial images in the view's front-to-back order of their parts
// (lib/mpi/image_compositor.h), and rank 0 writes, measures and reports each frame
// as renderFrames() does (lib/render/render_job.h).
//
// The image is that of one process within 1/255 per channel (early termination on
// or off: see renderer.cpp's kOpaque), whatever the number of ranks, because parts
// do not overlap, each part's samples along a ray are consecutive, and compositing
// is the raycaster's own rule. Ranks do not tell each other where rays became
// opaque, so the image does not depend on the timing of any rank.
//
// What it draws: the raycaster's paths (rc, rc-brute, reference) with every option of
// one process (turntables, zoom, subvolume, levels of detail and --progressive,
// supersampling, comparisons, statistics) except --ray-spacing other than 1: which
// pixels cast their own rays is decided on the whole image, and a decision that
// flips on a rounding difference would change a pixel by up to the refinement
// threshold, far beyond 1/255. Texture mapping renders on one process (tm slices the
// whole volume through one GL context).
#pragma once

#include <mpi.h>

#include "lib/mpi/image_compositor.h"
#include "lib/render/render_console.h"
#include "lib/render/render_options.h"

namespace octvol::mpi {

// Runs `options` on every rank of `comm` (each calls it with the same options);
// rank 0 reports on `console`, the others print nothing. Throws on every rank what
// renderFrames() throws, when any rank fails (lib/mpi/rank_failure.h), and
// UsageError for what the parallel run does not draw (above).
void renderFramesMpi(const RenderOptions& options, CompositeSchedule schedule, MPI_Comm comm,
                     const RenderConsole& console = {});

}  // namespace octvol::mpi
