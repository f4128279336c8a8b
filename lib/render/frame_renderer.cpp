#include "lib/render/frame_renderer.h"

#include <utility>

#include "format/error.h"
#include "lib/image/downsample.h"
#include "lib/render/supersample.h"

namespace octvol {

TmSetup tmSetup(const RenderOptions& o, const RenderSetup& setup) {
  TmSetup ts;
  ts.method = o.method == RenderMethod::kTm ? TmMethod::kTemplate : TmMethod::kBrute;
  ts.transferFunction = setup.transferFunction;
  ts.selection = setup.selection;
  ts.gradient = setup.gradient;
  ts.subvolumeLo = setup.subvolumeLo;
  ts.subvolumeHi = setup.subvolumeHi;
  ts.memoryBudget = setup.memoryBudget;
  ts.space = setup.space;
  ts.labels = setup.labels;
  ts.textureMemory = uint64_t(o.textureMemoryMB * 1048576.0);
  ts.textureFormat = o.textureFormat;
  ts.threads = o.threads;
  return ts;
}

FrameRenderer::FrameRenderer(const RenderOptions& o, const format::OctvFile& file,
                             RenderSetup fullSetup, const RenderConsole& console)
    : options_(o), file_(file), fullSetup_(std::move(fullSetup)), frame_(o.frame) {
  frame_.camera = supersampledCamera(o.frame.camera, o.supersample);
  // Every frame draws one level of the pyramid (the same one: see level_of_detail.h).
  lod_ = chooseLevel(file, frame_.camera, o.lod);
  ruleLevel_ = lod_.level;
  const auto rcOfLevel = [&](int k) {
    return std::make_unique<Renderer>(file.levelOf(k), setupForLevel(file, fullSetup_, k));
  };
  if (isTextureMapping(o.method)) {
    tm_ = std::make_unique<TmRenderer>(file.levelOf(lod_.level),
                                       tmSetup(o, setupForLevel(file, fullSetup_, lod_.level)));
    return;
  }
  rc_ = rcOfLevel(lod_.level);
  // Progressive frames draw the level the brick budget holds whole (exact frames
  // stream any level through any budget, the same image whatever the budget).
  const uint64_t budget = fullSetup_.memoryBudget ? fullSetup_.memoryBudget : defaultMemoryBudget();
  while (o.progressive && lod_.level + 1 < file.levelCount()) {
    const uint64_t bytes = rc_->sceneBytes();
    if (bytes <= budget) break;
    if (!o.quiet)
      console.tell("level " + std::to_string(lod_.level) + "'s bricks (" +
                   std::to_string(bytes >> 20) + " MiB) exceed the memory budget (" +
                   std::to_string(budget >> 20) + " MiB): frames draw level " +
                   std::to_string(lod_.level + 1));
    ++lod_.level;
    lod_.voxelPixels *= 2;
    rc_ = rcOfLevel(lod_.level);
  }
}

FrameRenderer::~FrameRenderer() = default;

FrameOptions FrameRenderer::frameAt(int f) const {
  FrameOptions fr = frame_;
  fr.camera.azimuthDeg = options_.frame.camera.azimuthDeg + options_.orbitDeg * f / options_.frames;
  return fr;
}

void FrameRenderer::render(int f, Image& image, FrameReport* report, WorkCounter* progress) {
  const int n = options_.supersample;
  const FrameOptions fr = frameAt(f);
  try {
    if (tm_) {
      TmFrameStats st;
      tm_->render(fr, n > 1 ? rendered_ : image, &st, progress);
      if (report) report->addFrame(f, st);
    } else {
      FrameStats st;
      rc_->render(fr, n > 1 ? rendered_ : image, &st, progress);
      if (report) report->addFrame(f, st);
    }
  } catch (const Error&) {
    file_.checkIntact();  // zeros read from a file cut short are not damage of its own
    throw;
  }
  // A file cut short while this frame read it gave zeros, not data: no image.
  file_.checkIntact();
  if (n > 1) image = downsample(rendered_, n);
}

const SetupStats& FrameRenderer::setupStats() const {
  return tm_ ? tm_->setupStats() : rc_->setupStats();
}

uint64_t FrameRenderer::textureBytes() const { return tm_ ? tm_->textureBytes() : 0; }

}  // namespace octvol
