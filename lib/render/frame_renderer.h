// The renderer of one run's frames, apart from where the frames go: the level they
// draw (level_of_detail.h), the raycaster or the texture mapper for it, and each
// frame of the turntable rendered (supersampled and box-filtered down when asked)
// into an image of the output size. renderFrames() (render_job.h) hands its images
// to the writer; the Python module (python/) returns them as arrays. Both see the
// same pixels for the same options.
//
// Holds a reference to `file`, which must outlive it. Not thread-safe: one frame at
// a time.
#pragma once

#include <memory>

#include "format/reader.h"
#include "lib/image/image.h"
#include "lib/rc/renderer.h"
#include "lib/render/frame_report.h"
#include "lib/render/level_of_detail.h"
#include "lib/render/render_console.h"
#include "lib/render/render_options.h"
#include "lib/tm/tm_renderer.h"

namespace octvol {

// The texture mapper's setup: the raycaster's choices plus the texture options.
TmSetup tmSetup(const RenderOptions& options, const RenderSetup& setup);

class FrameRenderer {
 public:
  // Chooses the level and builds its renderer with `fullSetup` (renderSetup() of
  // `options`, for level 0); with options.progressive, the raycaster draws the finest
  // level from the chosen one up whose bricks fit the memory budget, telling
  // `console` why (unless quiet). Throws as renderFrames() does for these steps.
  FrameRenderer(const RenderOptions& options, const format::OctvFile& file, RenderSetup fullSetup,
                const RenderConsole& console = {});
  ~FrameRenderer();

  // Frame f of options.frames at the output size into `image`; its statistics go to
  // `report` when given, and its progress to `progress` (the renderers' render()).
  // Throws FormatError when the file turned out cut short or damaged while the frame
  // read it (no image is then valid).
  void render(int f, Image& image, FrameReport* report = nullptr, WorkCounter* progress = nullptr);

  // Frame f's view as the renderer draws it: the supersampled camera, the azimuth
  // turned by orbitDeg * f / frames.
  FrameOptions frameAt(int f) const;
  const RenderSetup& fullSetup() const { return fullSetup_; }
  const LodChoice& lod() const { return lod_; }
  int ruleLevel() const { return ruleLevel_; }  // the level the rule chose, before the budget
  const SetupStats& setupStats() const;
  uint64_t textureBytes() const;  // texture mapping's resident texture; 0 for the raycaster

 private:
  const RenderOptions& options_;
  const format::OctvFile& file_;
  RenderSetup fullSetup_;
  FrameOptions frame_;  // frame 0, supersampled
  LodChoice lod_;
  int ruleLevel_ = 0;
  std::unique_ptr<Renderer> rc_;
  std::unique_ptr<TmRenderer> tm_;
  Image rendered_;  // the supersampled frame before downsampling
};

}  // namespace octvol
