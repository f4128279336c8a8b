// octrender render: flags to RenderOptions, one call to renderFrames().
#include "octrender/render_command.h"

#include <algorithm>
#include <atomic>
#include <chrono>
#include <cstdio>

#include "common/progress_bar.h"
#include "format/error.h"
#include "lib/render/render_job.h"

namespace octvol::tools {

namespace {

// On a terminal, once a run has taken a second: how far it is, frames and the
// tiles (or blocks) of the frame rendering, polled ten times a second from the
// bar's own thread; while the first frame loads its data, that it does.
class FrameProgressBar final : public RenderProgress {
 public:
  FrameProgressBar(const std::string& output, bool enabled)
      : bar_("octrender " + output, enabled, std::chrono::seconds(1)) {
    bar_.follow([this] { return status(); });
  }
  void framesDone(int done, int total) override {
    written_ = done;
    total_ = total;
    const ProgressBar::Status s = status();
    bar_.update(s.fraction, s.note);
  }
  void frameStarted(int frame, int total) override {
    total_ = total;
    frame_ = frame;
    const ProgressBar::Status s = status();
    bar_.update(s.fraction, s.note);  // shown again after a line printed before the frame
  }
  void stepAside() override { bar_.clear(); }

 private:
  // Frames written, or frames rendered and the share of the frame rendering, whichever
  // is further; short of 1 until the last frame is written.
  ProgressBar::Status status() const {
    const int total = std::max(1, total_.load()), written = written_.load(), frame = frame_.load();
    const std::string of = " of " + std::to_string(total);
    if (written >= total) return {1.0, std::to_string(total) + of + " frames"};
    const double work = frame < 0 ? 0.0 : frameWork.fraction();
    const double fraction = std::min(0.999, std::max(double(written), frame + work) / total);
    if (frame <= 0 && work == 0) return {fraction, "loading data"};
    return {fraction,
            total == 1 ? std::string("rendering") : "frame " + std::to_string(frame + 1) + of};
  }

  std::atomic<int> total_{1}, written_{0}, frame_{-1};  // frame_: the one rendering
  ProgressBar bar_;  // last: its thread calls status() until it is destroyed
};

}  // namespace

CLI::App* addRenderCommand(CLI::App& app, RenderArgs& a) {
  CLI::App* cmd = app.add_subcommand(
      "render",
      "Render a .octv file (parallel projection) by raycasting or 3D texture mapping to PNG,\n"
      "TIFF or EXR.");
  cmd->add_option("file", a.file, "the .octv file")->required();
  cmd->add_option("-o,--output", a.output, "image to write: .png, .tif or .exr (float RGBA)")
      ->required();
  cmd->add_flag("-f,--force", a.force,
                "replace output files that exist (the image or frames, --stats-json)");
  cmd->add_option("--method", a.method,
                  "rc (raycasting with templates), rc-brute (ray/block intersection per\n"
                  "block), reference (whole-volume raycaster, no octree), tm (3D texture\n"
                  "mapping with Z-plane templates, through OSMesa) or tm-brute (plane/block\n"
                  "intersection per plane)")
      ->capture_default_str();
  cmd->add_option("--tf", a.tf,
                  "transfer function file, its values in the file's real units (stored values\n"
                  "times scl_slope plus scl_inter; see lib/shade/TRANSFER_FUNCTIONS.md)");
  cmd->add_option("--preset", a.preset,
                  "built-in transfer function over the file's real value range (or --window):\n"
                  "surface, bone, translucent, ramp, mip (default: surface; with --mip, mip: a\n"
                  "grey ramp, black at the file's minimum to white at its maximum, opaque)");
  cmd->add_option("--window", a.window,
                  "C,W: place the preset over centre C -+ width W / 2, in the file's real units\n"
                  "(Hounsfield units for CT: 40,400 soft tissue, 400,1800 bone)");
  cmd->add_flag("--labels", a.labels,
                "draw the file as a label map (an atlas, a segmentation): each sample takes\n"
                "its nearest voxel's id and that id's colour, opaque, 0 transparent; without\n"
                "--lut, colours from a generated palette");
  cmd->add_option("--lut", a.lut,
                  "a label map's colour table (implies --labels): 'index name r g b [a]' text\n"
                  "(FreeSurfer, ITK-SNAP, Slicer, FSLeyes) or MRIcron's 768-byte .lut with its\n"
                  ".txt of names beside it");
  cmd->add_option("--selection", a.selection,
                  "stored selection to render (default: one covering the transfer function)");
  cmd->add_option("--size", a.size, "image size WxH")->capture_default_str();
  cmd->add_option("--azimuth", a.azimuth, "degrees about the up axis")->capture_default_str();
  cmd->add_option("--elevation", a.elevation, "degrees above the horizon")->capture_default_str();
  cmd->add_option("--roll", a.roll, "degrees about the view axis")->capture_default_str();
  cmd->add_option("--direction", a.direction,
                  "viewing direction x,y,z (instead of azimuth/elevation)");
  cmd->add_option("--up", a.up, "up vector x,y,z (default 0,0,1)");
  cmd->add_flag("--index-space", a.indexSpace,
                "give the camera in the stored axes (x, y, z of the voxel array, scaled by the\n"
                "spacing) instead of the file's world (RAS+: x right, y anterior, z superior,\n"
                "so azimuth 0, elevation 0 faces the subject with superior up)");
  cmd->add_option("--zoom", a.zoom, "1: the volume's bounding sphere fits the image")
      ->capture_default_str();
  cmd->add_option("--perspective", a.perspective,
                  "FOV: a perspective view whose smaller image side spans FOV degrees (0 < FOV <\n"
                  "180), the eye where the bounding sphere just fills it; --zoom narrows the\n"
                  "field. Every method draws it; rc then intersects each block with each ray,\n"
                  "as rc-brute does (templates need parallel rays). Default: parallel");
  cmd->add_option("--distance", a.distance,
                  "with --perspective: the eye's distance from the volume centre in radii of\n"
                  "its bounding sphere; below 1 the eye is inside (a fly-through). Default:\n"
                  "where the sphere just fills the field");
  cmd->add_option("--pan", a.pan, "shift the image by x,y pixels");
  cmd->add_option("--step", a.step, "sample spacing along rays, in voxels")->capture_default_str();
  cmd->add_option("--clip", a.clip,
                  "nx,ny,nz,d: draw only the side n . p + d >= 0 of a plane, p in the camera's\n"
                  "space (world millimetres for a file with an affine; with --index-space, voxel\n"
                  "index times spacing); repeatable, up to 6 planes. --clip -1,0,0,0 keeps x <= 0");
  cmd->add_option("--subvolume", a.subvolume,
                  "render only voxels x0,y0,z0:x1,y1,z1 (lo inclusive, hi exclusive)");
  cmd->add_option("--gradient", a.gradient, "zh (Zucker-Hummel) or central")->capture_default_str();
  cmd->add_option("--depth-cue", a.depthCue, "darken with depth, 0..1")->capture_default_str();
  cmd->add_option("--ray-spacing", a.raySpacing,
                  "pixels between cast rays: 1 (one per pixel, exact), auto (the data's projected "
                  "voxel size), or a number; pixels between rays are blended from the four around "
                  "them, or cast their own ray where those differ by more than --refine")
      ->capture_default_str();
  cmd->add_option("--refine", a.refine,
                  "with --ray-spacing: a pixel casts its own ray where its four rays differ by "
                  "more than this, in 1/255 (0: wherever they differ at all)")
      ->capture_default_str();
  cmd->add_option("--lod", a.lod,
                  "level of detail: auto (the coarsest level of the file's pyramid whose voxel is "
                  "no larger than a pixel), 0 (full resolution) or a level K")
      ->capture_default_str();
  cmd->add_option("--lod-bias", a.lodBias,
                  "with --lod auto: the largest voxel, in pixels, a level may have (2: one level "
                  "coarser, 0.5: one finer)")
      ->capture_default_str();
  cmd->add_flag("--progressive", a.progressive,
                "write the first frame from coarser levels first (two levels up, then each finer "
                "one), each image replacing the last, before the chosen level's; and draw a "
                "coarser level than --lod's where its bricks exceed the --memory budget");
  cmd->add_flag("--no-shading", a.noShading, "classify only, no lighting");
  cmd->add_flag("--exact-shading", a.exactShading,
                "rc, rc-brute, reference: light each sample by the Phong formula itself,\n"
                "as earlier versions did, instead of reading its highlights from the\n"
                "frame's table over normals (the default: 9-13% faster, colours within\n"
                "3e-4)");
  cmd->add_flag("--mip", a.mip,
                "maximum intensity projection: each pixel the transfer function at the largest\n"
                "value its ray meets (without --tf or --preset, the grey ramp of --preset mip)");
  cmd->add_flag("--no-early-termination", a.noEarlyTermination, "march every ray to its end");
  cmd->add_option("--frames", a.frames, "render a turntable of N frames (OUT_0000.png, ...)")
      ->capture_default_str();
  cmd->add_option("--orbit", a.orbit, "degrees of azimuth the turntable covers")
      ->capture_default_str();
  cmd->add_option("--texture-memory", a.textureMemoryMB,
                  "tm: texture memory budget in MB, least recently used blocks evicted\n"
                  "(default 0: unlimited)")
      ->capture_default_str();
  cmd->add_option("--memory", a.memoryMB,
                  "brick cache budget in MiB: decompressed bricks and their gradients are kept\n"
                  "up to this, least recently used evicted; default: a share of physical\n"
                  "memory (printed by --stats)");
  cmd->add_option("--texture-format", a.textureFormat,
                  "tm: rgba8 or rgba16, classified colours interpolated (the paper's\n"
                  "pre-classification; rgba16 has finer opacities), or value: voxel values\n"
                  "interpolated and classified per sample in the shader, as rc does\n"
                  "(post-classification: rc's image on thin structures and steep ramps)")
      ->capture_default_str();
  cmd->add_flag("--stats", a.stats,
                "print the time split (paper Table 1 for rc, Table 2 for tm) and counts;\n"
                "for tm also the error against the reference raycaster");
  cmd->add_flag("--compare-reference", a.compareReference,
                "print each frame's RMSE, PSNR and SSIM against the reference raycaster");
  cmd->add_option("--supersample", a.supersample,
                  "render N*W x N*H pixels with the same camera and average each N x N block\n"
                  "(1..8; frame statistics are those of the large render)")
      ->capture_default_str();
  cmd->add_option("--compare", a.compare,
                  "after each frame print its RMSE, PSNR, SSIM and largest difference against\n"
                  "this image (same size, any format; e.g. a ground truth EXR)");
  cmd->add_option("--stats-json", a.statsJson,
                  "write the same as JSON here, with memory figures (octree, image and template\n"
                  "bytes) and, with --compare, compare_* per frame");
  cmd->add_option("-j,--threads", a.threads, "worker threads (default: every core)");
  cmd->add_flag("-q,--quiet", a.quiet, "print nothing but errors");
  cmd->add_option("--background", a.background,
                  "what frames are composited over before they are written, opaque (alpha 1 in\n"
                  "every format): black, white, grey (or gray), #rrggbb, or r,g,b with each\n"
                  "component in 0..1; or transparent: the image's own alpha (straight in PNG and\n"
                  "TIFF, premultiplied in EXR). --compare composites its image over it too;\n"
                  "--compare-reference compares the premultiplied images, whatever it is")
      ->capture_default_str();
  return cmd;
}

int runWithConsole(const RenderArgs& a, bool speak,
                   const std::function<void(const RenderOptions&, const RenderConsole&)>& run) {
  const RenderOptions options = optionsFromArgs(a);
  FrameProgressBar progress(a.output, speak && !a.quiet);
  RenderConsole console;
  if (speak) {
    console.out = stdout;
    console.note = [](const std::string& s) { std::fprintf(stderr, "octrender: %s\n", s.c_str()); };
    console.progress = &progress;
  }
  run(options, console);
  return 0;
}

int runRender(const RenderArgs& a) {
  return runWithConsole(a, true,
                        [](const RenderOptions& o, const RenderConsole& c) { renderFrames(o, c); });
}

}  // namespace octvol::tools
