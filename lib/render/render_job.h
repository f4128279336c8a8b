// A render run from start to end: open the .octv file, build one renderer (the
// raycaster or the texture mapper) and, when a frame is measured against it, the
// reference raycaster; then render each frame of the turntable (supersampled and
// box-filtered down when asked), measure it, hand its image to the writer thread
// (lib/render/frame_writer.h: frame n is written while frame n+1 renders), and report.
//
// Everything that can fail on a path or a file is tried before the first frame:
// the stats JSON's folder, the .octv file, the transfer function, the --compare
// image and the output's extension, so a bad one costs no rendering.
#pragma once

#include <string>

#include "format/reader.h"
#include "lib/image/metrics.h"
#include "lib/render/frame_report.h"
#include "lib/render/frame_writer.h"
#include "lib/render/level_of_detail.h"
#include "lib/render/render_console.h"
#include "lib/render/render_options.h"

namespace octvol {

// Runs `options`, reporting on `console`. Expects the ranges RenderOptions states
// (frames, supersample) to hold. Throws UsageError, IoError or FormatError (the
// message names the file or the flag), InputError, or std::runtime_error when
// OSMesa fails. A frame's write error is thrown as it was when frames were written
// in the loop (after the frames before it are complete, with no later frame written),
// though frame n's error may arrive once frame n+1 has rendered.
void renderFrames(const RenderOptions& options, const RenderConsole& console = {});

// Shared with the parallel run (lib/mpi/mpi_render_job.h):
// "out.png" -> "out_0003.png" for frame 3 of several (`output` itself for one frame).
std::string framePath(const std::string& output, int frame, int frames);
// Throws UsageError unless `output` ends in .png, .tif, .tiff or .exr.
void checkImageExtension(const std::string& output);
// The raycaster's setup of a run; for texture mapping, the choices TmSetup copies.
// Loads the transfer function in the file's real units (real_values.h; without --tf
// or --preset, defaultPreset() of the run's mode).
RenderSetup renderSetup(const RenderOptions& options, const format::OctvFile& file);

// What --compare measures a run's frames against: options.compare read, checked
// against the frame size (UsageError) and composited over options.background, as
// the frames are when written. compareAsWritten() measures a frame (premultiplied,
// as rendered) over `background` against it: with the same background, an EXR that
// octrender wrote of the same frame compares identical (a PNG, within its 8-bit
// rounding). Throws IoError when the image cannot be read.
Image compareImageOf(const RenderOptions& options);
ImageDifference compareAsWritten(const Image& frame, const Image& compareTo,
                                 const Background& background);

// When a run's frames are written, the summary's figures into `run`: what was drawn
// (file, level, method, sizes of `camera`'s frame), `openSeconds` and `framesSeconds`,
// the writer's times (also each frame's, into `report`), and for a progressive run the
// time the chosen level's first image was complete (`firstHandedOver` seconds after
// the run began, plus its wait and write). Texture bytes are the caller's.
void addRunFigures(const RenderOptions& options, const format::OctvFile& file, const LodChoice& lod,
                   int ruleLevel, const CameraSpec& camera, double openSeconds,
                   double framesSeconds, double firstHandedOver, const FrameWriter& writer,
                   FrameReport& report, RunFigures& run);

}  // namespace octvol
