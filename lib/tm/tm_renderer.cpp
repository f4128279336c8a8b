#include "lib/tm/tm_renderer.h"

#include <tbb/parallel_for.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <glm/common.hpp>
#include <glm/gtc/packing.hpp>
#include <glm/vector_relational.hpp>

#include "format/error.h"
#include "format/voxel_type.h"
#include "lib/blocks/block_scene.h"
#include "lib/rc/rc_template.h"
#include "lib/shade/classifier.h"
#include "lib/shade/label_classifier.h"
#include "lib/tm/eye_cover.h"
#include "lib/tm/gl_backend.h"
#include "lib/tm/zplane_template.h"

namespace octvol {

namespace {

using Clock = std::chrono::steady_clock;
double since(Clock::time_point t) {
  return std::chrono::duration<double>(Clock::now() - t).count();
}

// One block as this frame draws it.
struct DrawJob {
  uint32_t block;
  uint32_t firstIndex = 0, indexCount = 0;
  ClipBox box;
};

// GL takes vertices as floats: a polygon reaching farther than this many pixels
// from the image (a zoom of thousands) would place its edges, hence its pixels, to
// within a float's step at that distance (1000 pixels at 1e10). Such polygons are
// clipped, in double, to the image grown by kClipMargin pixels.
constexpr double kFarPixels = double(1 << 20), kClipMargin = 64;

// Clips the convex polygon `in` (in the plane of constant grid z) to the rectangle
// [lo, hi] in grid x and y. Position inside the box is affine in grid position, so
// interpolating both along an edge is exact.
void clipPolygon(std::vector<TmVertex>& in, const glm::dvec2& lo, const glm::dvec2& hi,
                 std::vector<TmVertex>& scratch) {
  for (int side = 0; side < 4 && !in.empty(); ++side) {
    const int axis = side / 2;
    const double bound = side % 2 ? hi[axis] : lo[axis];
    auto inside = [&](const TmVertex& v) {
      return side % 2 ? v.grid[axis] <= bound : v.grid[axis] >= bound;
    };
    scratch.clear();
    for (size_t i = 0; i < in.size(); ++i) {
      const TmVertex& a = in[i];
      const TmVertex& b = in[(i + 1) % in.size()];
      if (inside(a)) scratch.push_back(a);
      if (inside(a) != inside(b)) {
        const double t = (bound - a.grid[axis]) / (b.grid[axis] - a.grid[axis]);
        TmVertex v{a.grid + t * (b.grid - a.grid), a.local + t * (b.local - a.local)};
        v.grid[axis] = bound;
        scratch.push_back(v);
      }
    }
    in.swap(scratch);
  }
}

}  // namespace

const char* tmMethodName(TmMethod m) { return m == TmMethod::kTemplate ? "tm" : "tm-brute"; }

struct TmRenderer::Impl {
  const LevelFrame levelFrame;  // level 0's dims and world map, and the level drawn
  TmSetup setup;
  std::unique_ptr<BlockScene> scene;
  // Host copies of the textures, one per block, made when a frame first draws it.
  std::vector<std::vector<uint8_t>> colour;     // RGBA, 8 or 16 bits per channel
  std::vector<uint32_t> colourGeneration;       // generation each colour[i] was made for
  std::vector<std::vector<uint16_t>> gradient;  // RGBA half floats
  std::unique_ptr<Classifier> classifier;
  std::unique_ptr<LabelClassifier> labels;  // a label map's, else null
  double classifiedStep = -1;
  uint32_t generation = 0;
  float gradientScale = 1;
  std::unique_ptr<GlBackend> gl;
  // Scratch reused by every frame.
  TmPolygons polygons;
  std::vector<float> vertices;
  std::vector<uint32_t> indices;
  std::vector<DrawJob> jobs;
  std::vector<TmVertex> clipped, clipScratch;
  std::vector<float> rays;  // a perspective frame's, for the shader (SliceUniforms::rays)

  Impl(const format::OctvFile& f, TmSetup s) : levelFrame(f, s.space), setup(std::move(s)) {}

  // A block's texture: its voxels inside the volume, and the one-voxel apron with
  // borders. A block past the volume's far face (a thin volume's, or the last in a
  // row) holds only what lies inside, so a 4096x4096x2 volume's textures are 4 texels
  // deep, not 34: samples there are discarded by the box test, and the apron still
  // holds the clamped voxel beyond the face as the padded brick does.
  glm::ivec3 textureDims(size_t i) const {
    const format::BlockRecord& r = scene->blocks()[i];
    const glm::ivec3 inside = glm::min(
        glm::ivec3(1 << r.log2Size), glm::ivec3(scene->file().dims()) - glm::ivec3(r.x, r.y, r.z));
    return glm::max(inside, glm::ivec3(1)) + (setup.borders ? 2 : 0);
  }

  // The voxels a texture holds, read from the block's padded brick: the block and
  // its one-voxel apron (clamped voxels at the volume's edge), or the block alone.
  // f(n, value, gradient); the gradient only when `gradients` (value per voxel).
  template <class F>
  void forEachTexel(size_t i, bool gradients, F f) const {
    BrickCache& cache = scene->cache();
    const BrickCache::Pin pin = cache.acquire(scene->brickOf(i));
    const PaddedBrick& b = pin.brick();
    const format::BlockRecord& r = scene->blocks()[i];
    const glm::ivec3 d = textureDims(i);
    const glm::ivec3 first = glm::ivec3(r.x, r.y, r.z) - (setup.borders ? 1 : 0);
    const size_t vs = size_t(b.valueStride());
    format::withVoxelType(cache.voxelType(), [&](auto tag) {
      using T = decltype(tag);
      const T* values = static_cast<const T*>(b.values);
      size_t n = 0;
      for (int z = 0; z < d.z; ++z)
        for (int y = 0; y < d.y; ++y)
          for (int x = 0; x < d.x; ++x, ++n) {
            const glm::ivec3 v = first + glm::ivec3(x, y, z);
            const glm::ivec3 pv = v - (b.origin - 2), pg = v - (b.origin - 1);
            const float value =
                float(values[(size_t(pv.z) * vs + size_t(pv.y)) * vs + size_t(pv.x)]);
            const glm::vec3 g = gradients ? pin.gradientAt(pg.x, pg.y, pg.z) : glm::vec3(0.0f);
            f(n, value, g);
          }
    });
  }

  // Premultiplied RGBA per voxel, alpha corrected for the slice spacing as the
  // raycaster corrects it for its step; or, for kValue, the voxel values.
  void classify(size_t i) {
    if (setup.textureFormat == TextureFormat::kValue) {
      const glm::ivec3 d = textureDims(i);
      std::vector<uint8_t>& out = colour[i];
      out.resize(size_t(d.x) * size_t(d.y) * size_t(d.z) * sizeof(float));
      float* values = reinterpret_cast<float*>(out.data());
      forEachTexel(i, false, [&](size_t n, float value, const glm::vec3&) { values[n] = value; });
      colourGeneration[i] = generation;
      return;
    }
    const bool wide = setup.textureFormat == TextureFormat::kRgba16;
    const float full = wide ? 65535.0f : 255.0f;
    const glm::ivec3 d = textureDims(i);
    std::vector<uint8_t>& out = colour[i];
    out.assign(size_t(d.x) * size_t(d.y) * size_t(d.z) * colourTexelBytes(setup.textureFormat), 0);
    forEachTexel(i, false, [&](size_t n, float value, const glm::vec3&) {
      float alpha;
      glm::vec3 rgb;
      if (labels) {
        const glm::vec4& c = labels->at(value);
        alpha = c.a;
        if (alpha <= 0.0f) return;
        rgb = glm::vec3(c) * alpha;
      } else {
        Classifier::Lookup at;
        if (!classifier->locate(value, at)) return;
        alpha = classifier->alpha(at);
        if (alpha <= 0.0f) return;
        rgb = classifier->colour(at) * alpha;
      }
      const float c[4] = {rgb.r, rgb.g, rgb.b, alpha};
      for (int ch = 0; ch < 4; ++ch) {
        const float q = std::round(std::clamp(c[ch], 0.0f, 1.0f) * full);
        if (wide)
          reinterpret_cast<uint16_t*>(out.data())[n * 4 + size_t(ch)] = uint16_t(q);
        else
          out[n * 4 + size_t(ch)] = uint8_t(q);
      }
    });
    colourGeneration[i] = generation;
  }

  // Gradients as half floats, scaled by one factor per file (from its value range)
  // so that they neither overflow nor sink into subnormals.
  void makeGradient(size_t i) {
    const glm::ivec3 d = textureDims(i);
    std::vector<uint16_t>& out = gradient[i];
    out.assign(size_t(d.x) * size_t(d.y) * size_t(d.z) * 4, 0);
    forEachTexel(i, true, [&](size_t n, float, const glm::vec3& g) {
      for (int ch = 0; ch < 3; ++ch)
        out[n * 4 + size_t(ch)] = glm::packHalf1x16(g[ch] * gradientScale);
    });
  }
};

TmRenderer::TmRenderer(const format::OctvFile& file, TmSetup setup)
    : impl_(std::make_unique<Impl>(file, std::move(setup))) {
  Impl& m = *impl_;
  const auto start = Clock::now();
  const BlockSceneSetup bs = sceneSetupFor(m.setup);
  m.scene = std::make_unique<BlockScene>(file, bs);
  setupStats_.selectionNote = m.scene->note();
  setupStats_.selectionCoversSupport = m.scene->coversSupport();
  setupStats_.blocks = m.scene->selectedBlocks();
  setupStats_.projectedBlocks = m.scene->blocks().size();
  setupStats_.cache = m.scene->cache().stats();
  setupStats_.openSeconds = since(start);
  const size_t count = m.scene->blocks().size();
  m.colour.resize(count);
  m.colourGeneration.assign(count, 0);
  m.gradient.resize(count);
  const double range =
      std::max({std::abs(file.header().valueMin), std::abs(file.header().valueMax)});
  m.gradientScale = range > 0 && std::isfinite(range) ? float(1.0 / range) : 1.0f;
  if (m.setup.labels && m.setup.textureFormat == TextureFormat::kValue)
    throw UsageError(
        "a label map's textures hold colours: drop --texture-format value (rgba8 or rgba16)");
  m.gl = std::make_unique<GlBackend>(m.setup.textureFormat, m.setup.textureMemory, m.setup.threads,
                                     m.setup.labels.has_value());
}

TmRenderer::~TmRenderer() = default;

uint64_t TmRenderer::textureBytes() const {
  uint64_t n = 0;
  for (const auto& c : impl_->colour) n += c.size();
  for (const auto& g : impl_->gradient) n += g.size() * sizeof(uint16_t);
  return n;
}

Image TmRenderer::render(const FrameOptions& frame, TmFrameStats* stats) {
  Image image;
  render(frame, image, stats);
  return image;
}

void TmRenderer::render(const FrameOptions& frame, Image& image, TmFrameStats* stats,
                        WorkCounter* progress) {
  Impl& m = *impl_;
  if (progress) progress->start(0);  // until the blocks are known
  const auto start = Clock::now();
  TmFrameStats local;
  TmFrameStats& st = stats ? *stats : local;
  st = TmFrameStats{};
  if (frame.mip) throw UsageError("--mip is drawn by the raycaster only; use --method rc");
  if (frame.shading) frame.lighting.validate();
  const ViewGrid grid = m.levelFrame.viewGrid(frame.camera);

  // Classification is per transfer function and slice spacing, not per view. Value
  // textures do not depend on either: only the shader's table changes.
  if (m.classifiedStep != frame.camera.step) {
    m.classifier = std::make_unique<Classifier>(m.setup.transferFunction,
                                                m.levelFrame.step(frame.camera.step));
    if (m.setup.labels)
      m.labels =
          std::make_unique<LabelClassifier>(*m.setup.labels, m.levelFrame.step(frame.camera.step));
    m.classifiedStep = frame.camera.step;
    const bool post = m.setup.textureFormat == TextureFormat::kValue;
    if (!post || m.generation == 0) ++m.generation;
    if (post) {
      const Classifier& c = *m.classifier;
      std::vector<float> rgba;
      rgba.reserve(c.alphaTable().size() * 4);
      for (size_t i = 0; i < c.alphaTable().size(); ++i)
        rgba.insert(rgba.end(), {c.colourTable()[i].r, c.colourTable()[i].g, c.colourTable()[i].b,
                                 c.alphaTable()[i]});
      m.gl->setClassification(rgba, c.lo(), c.scale(), c.last());
    }
  }
  auto t = Clock::now();

  // Back to front: the raycaster's order reversed.
  const std::vector<format::BlockRecord>& records = m.scene->blocks();
  std::vector<uint32_t> order = m.scene->frontToBack(raysOf(grid));
  std::reverse(order.begin(), order.end());

  const double margin = tmMargin(grid);
  std::vector<std::unique_ptr<TmBlockShape>> shapes(8);
  std::vector<std::unique_ptr<TmTemplate>> templates(8);
  t = Clock::now();
  // Perspective: the frame's rays for the shader, and no plane templates (their
  // samples are not on planes).
  std::optional<EyeCover> eyeCover;
  if (grid.perspective) {
    eyeCover.emplace(grid);
    const size_t plane = size_t(grid.width) * grid.height * 3;
    m.rays.resize(2 * plane);
    tbb::parallel_for(uint32_t(0), grid.height, [&](uint32_t j) {
      float* origins = m.rays.data() + size_t(j) * grid.width * 3;
      float* dirs = origins + plane;
      for (uint32_t i = 0; i < grid.width; ++i) {
        const GridRay r = grid.ray(int32_t(i), int32_t(j));
        for (int c = 0; c < 3; ++c) origins[i * 3 + c] = r.origin[c], dirs[i * 3 + c] = r.dir[c];
      }
    });
  }
  for (const auto& r : records)
    if (!grid.perspective && !shapes[r.log2Size]) {
      shapes[r.log2Size] = std::make_unique<TmBlockShape>(grid, r.log2Size, margin);
      if (m.setup.method == TmMethod::kTemplate)
        templates[r.log2Size] = std::make_unique<TmTemplate>(*shapes[r.log2Size]);
    }
  st.templateSeconds = since(t);
  for (const auto& tmpl : templates)
    if (tmpl) st.templateBytes += tmpl->bytes();

  // Each block's polygons, then GL's vertices and triangle fans. Blocks whose
  // polygons miss the image are not drawn, so their textures are never bound.
  t = Clock::now();
  m.vertices.clear();
  m.indices.clear();
  m.jobs.clear();
  const std::optional<RayClip> clip = frameClip(frame.clip, m.levelFrame.levelWorld);
  for (uint32_t b : order) {
    const format::BlockRecord& r = records[b];
    if (clip) {
      const ClipBox box = blockBox(r, m.scene->clip());
      if (clip->removes(box.lo, box.hi)) continue;  // wholly on a removed side
    }
    m.polygons.clear();
    if (eyeCover)
      eyeCover->cover(
          blockBox(r, m.scene->clip()),
          m.setup.method == TmMethod::kTemplate ? EyeCoverKind::kSlabs : EyeCoverKind::kFootprint,
          m.polygons);
    else if (m.setup.method == TmMethod::kTemplate)
      templates[r.log2Size]->paste(r, m.polygons);
    else
      intersectPlanes(*shapes[r.log2Size], r, m.polygons);
    if (m.polygons.polygons.empty()) continue;
    glm::dvec2 lo(1e300), hi(-1e300);
    for (const TmVertex& v : m.polygons.vertices) {
      lo = glm::min(lo, glm::dvec2(v.grid));
      hi = glm::max(hi, glm::dvec2(v.grid));
    }
    if (hi.x < -1 || hi.y < -1 || lo.x > double(grid.width) || lo.y > double(grid.height)) continue;
    const double border = m.setup.borders ? 1.0 : 0.0;
    const glm::dvec3 texSize(m.textureDims(b));
    DrawJob job;
    job.block = b;
    job.firstIndex = uint32_t(m.indices.size());
    job.box = blockBox(r, m.scene->clip());
    auto emit = [&](const TmVertex& v) {
      const glm::dvec3 tc = (v.local - margin + border) / texSize;
      m.vertices.insert(m.vertices.end(), {float(v.grid.x), float(v.grid.y), float(v.grid.z),
                                           float(tc.x), float(tc.y), float(tc.z)});
    };
    const bool far = lo.x < -kFarPixels || lo.y < -kFarPixels ||
                     hi.x > double(grid.width) + kFarPixels ||
                     hi.y > double(grid.height) + kFarPixels;
    if (!far) {
      const uint32_t base = uint32_t(m.vertices.size() / 6);
      for (const TmVertex& v : m.polygons.vertices) emit(v);
      for (const TmPolygon& p : m.polygons.polygons) {
        for (uint32_t i = 0; i < p.count; ++i) m.indices.push_back(base + p.first + i);
        m.indices.push_back(0xffffffffu);
      }
    } else {
      const glm::dvec2 clipLo(-kClipMargin),
          clipHi(double(grid.width) + kClipMargin, double(grid.height) + kClipMargin);
      for (const TmPolygon& p : m.polygons.polygons) {
        m.clipped.assign(m.polygons.vertices.begin() + p.first,
                         m.polygons.vertices.begin() + p.first + p.count);
        clipPolygon(m.clipped, clipLo, clipHi, m.clipScratch);
        if (m.clipped.size() < 3) continue;
        const uint32_t base = uint32_t(m.vertices.size() / 6);
        for (uint32_t i = 0; i < m.clipped.size(); ++i) {
          emit(m.clipped[i]);
          m.indices.push_back(base + i);
        }
        m.indices.push_back(0xffffffffu);
      }
    }
    job.indexCount = uint32_t(m.indices.size()) - job.firstIndex;
    st.polygons += m.polygons.polygons.size();
    st.vertices += m.polygons.vertices.size();
    m.jobs.push_back(job);
  }
  st.pastingSeconds = since(t);

  // The blocks drawn whose textures are missing or stale: their bricks are
  // prefetched (as many as the budget holds), then they are classified.
  BrickCache& cache = m.scene->cache();
  const CacheStats before = cache.stats();
  std::vector<uint32_t> stale;
  for (const DrawJob& job : m.jobs)
    if (m.colourGeneration[job.block] != m.generation ||
        (frame.shading && m.gradient[job.block].empty()))
      stale.push_back(job.block);
  if (progress) progress->start(stale.size() + m.jobs.size());
  t = Clock::now();
  cache.prefetch(m.scene->bricksOf(stale));
  st.prefetchSeconds = since(t);
  t = Clock::now();
  tbb::parallel_for(size_t(0), stale.size(), [&](size_t n) {
    const uint32_t b = stale[n];
    if (m.colourGeneration[b] != m.generation) m.classify(b);
    if (frame.shading && m.gradient[b].empty()) m.makeGradient(b);
    if (progress) progress->add();
  });
  st.blocksClassified = stale.size();
  st.classifySeconds = since(t);
  const CacheStats after = cache.stats();
  st.cache = after.since(before);
  setupStats_.cache = after;

  t = Clock::now();
  SliceUniforms u;
  u.width = grid.width;
  u.height = grid.height;
  u.base = grid.base;
  u.ex = grid.ex;
  u.ey = grid.ey;
  u.ez = grid.ez;
  u.ownership = m.setup.ownership;
  u.shading = frame.shading;
  u.lighting = frame.lighting;
  u.towardsViewer = grid.towardsViewer;
  u.viewFromGradient = grid.viewFromVolumeGradient;
  u.flatLimit = 1e-12f * m.gradientScale * m.gradientScale;
  u.kNear = float(grid.kNear);
  u.kFar = float(grid.kFar);
  if (clip) u.clip = clip->volumePlanes();
  if (grid.perspective) u.rays = &m.rays;
  m.gl->resetCounters();
  m.gl->beginFrame(u);
  m.gl->setGeometry(m.vertices, m.indices);
  for (const DrawJob& job : m.jobs) {
    TextureSource src;
    src.dims = m.textureDims(job.block);
    src.colour = m.colour[job.block].data();
    src.gradient = frame.shading ? m.gradient[job.block].data() : nullptr;
    src.generation = m.generation;
    const format::BlockRecord& r = records[job.block];
    src.volumeLo = glm::vec3(r.x, r.y, r.z) - 0.5f - (m.setup.borders ? 1.0f : 0.0f);
    m.gl->drawBlock(job.block, src, job.box.lo, job.box.hi, job.firstIndex, job.indexCount);
    if (progress) progress->add();
  }
  m.gl->finish();
  const GlCounters& c = m.gl->counters();
  st.uploadSeconds = c.uploadSeconds;
  st.bindBlendSeconds = since(t) - c.uploadSeconds;
  st.binds = c.binds;
  st.uploads = c.uploads;
  st.evictions = c.evictions;
  st.residentBytes = m.gl->residentBytes();
  st.blocksDrawn = m.jobs.size();

  t = Clock::now();
  m.gl->read(image);
  st.readbackSeconds = since(t);
  st.wallSeconds = since(start);
}

}  // namespace octvol
