#include "lib/view/camera.h"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <glm/geometric.hpp>
#include <glm/mat3x3.hpp>
#include <glm/matrix.hpp>
#include <glm/trigonometric.hpp>
#include <string>

#include "format/error.h"

namespace octvol {

namespace {
constexpr int kMaxHalfSamples = 1 << 22;  // 8 Mi samples along one ray
// Grid vectors and positions are floats: a pixel or step beyond these (in voxels)
// would underflow or overflow them, and every ray would be NaN (a blank image).
constexpr double kMinPixelVoxels = 1e-30, kMaxStepVoxels = 1e30, kMaxPanVoxels = 1e30;

// The unit vector along `v` (finite components, not all zero), scaled before it is
// normalised so that neither a tiny nor a huge vector underflows or overflows; a
// zero vector stays zero. Throws UsageError naming `flag` for a non-finite one.
glm::dvec3 unitAlong(const glm::dvec3& v, const char* flag) {
  if (!std::isfinite(v.x) || !std::isfinite(v.y) || !std::isfinite(v.z))
    throw UsageError(std::string(flag) + " must have finite components");
  const double m = std::max({std::abs(v.x), std::abs(v.y), std::abs(v.z)});
  if (m == 0) return glm::dvec3(0);
  return glm::normalize(v / m);
}

// An index-to-world map's linear part and what the grid needs of it: its inverse
// (exact division for a diagonal map, so index space keeps the bits it always had)
// and the world length of one voxel step along each index axis.
struct IndexMap {
  glm::dmat3 worldFromIndex{1.0}, indexFromWorld{1.0};
  glm::dvec3 spacing{1.0};
  bool diagonal = true;

  glm::dvec3 world(const glm::dvec3& index) const {
    return diagonal ? index * spacing : worldFromIndex * index;
  }
  glm::dvec3 index(const glm::dvec3& world) const {
    return diagonal ? world / spacing : indexFromWorld * world;
  }
};

IndexMap indexMap(const glm::dmat3& m) {
  IndexMap map;
  map.worldFromIndex = m;
  for (int c = 0; c < 3; ++c)
    for (int r = 0; r < 3; ++r)
      if (!std::isfinite(m[c][r]))
        throw UsageError(
            "the index-to-world map has a non-finite entry; rebuild the file, or "
            "render with --index-space");
  map.diagonal = m[0][1] == 0 && m[0][2] == 0 && m[1][0] == 0 && m[1][2] == 0 && m[2][0] == 0 &&
                 m[2][1] == 0 && m[0][0] > 0 && m[1][1] > 0 && m[2][2] > 0;
  map.spacing = glm::dvec3(glm::length(m[0]), glm::length(m[1]), glm::length(m[2]));
  if (map.diagonal) map.spacing = glm::dvec3(m[0][0], m[1][1], m[2][2]);
  // A map that folds the volume flat (or nearly: a voxel thinner than 1e-9 of its
  // longest side) has no inverse to place samples with.
  const double longest = std::max({map.spacing.x, map.spacing.y, map.spacing.z});
  const double det = glm::determinant(m);
  if (!(longest > 0) || !(std::abs(det) > 1e-9 * longest * longest * longest))
    throw UsageError(
        "the index-to-world map is singular (its voxels have no volume); "
        "render with --index-space");
  map.indexFromWorld = glm::inverse(m);
  return map;
}

// A gradient in value per index step into value per world unit: the inverse
// transpose of the map (diag(1 / spacing) for a diagonal one).
glm::dmat3 worldFromGradient(const IndexMap& map) {
  if (map.diagonal)
    return glm::dmat3(glm::dvec3(1 / map.spacing.x, 0, 0), glm::dvec3(0, 1 / map.spacing.y, 0),
                      glm::dvec3(0, 0, 1 / map.spacing.z));
  return glm::transpose(map.indexFromWorld);
}

// The diameter of the sphere about the volume's centre through the farthest corner
// of its voxel boxes, in world units.
double boxDiameter(const IndexMap& map, const glm::u32vec3& dims) {
  if (map.diagonal) return glm::length(glm::dvec3(dims) * map.spacing);
  double far = 0;
  for (int c = 0; c < 8; ++c) {
    const glm::dvec3 half(c & 1 ? 0.5 : -0.5, c & 2 ? 0.5 : -0.5, c & 4 ? 0.5 : -0.5);
    far = std::max(far, glm::length(map.world(half * glm::dvec3(dims))));
  }
  return 2 * far;
}
// A perspective grid's depths: sample 0 a whole number of steps (two short of the
// bounding sphere's near side, or at the eye) plus `phase` steps from the eye, and
// kFar past the sphere's far side. From eyeDistance, radius and stepWorld.
void setPerspectiveDepths(ViewGrid& g, double phase) {
  const double step = double(g.stepWorld);
  const double whole = std::max(0.0, std::floor((g.eyeDistance - g.radius) / step) - 2);
  g.firstStep = whole + phase;
  g.kNear = 0;
  g.kFar = int(std::ceil((g.eyeDistance + g.radius) / step) - whole) + 2;
}

// pixelFromVolume from w0, wx, wy and volumeFromWorld: a volume offset q from the eye
// is the world vector W q (W = volumeFromWorld^-1) = a wx + b wy + c w0, on pixel
// (a / c, b / c) at depth c (wx and wy have no forward component, w0's is 1).
void setPerspectiveProjection(ViewGrid& g) {
  g.pixelFromVolume = glm::inverse(glm::dmat3(g.wx, g.wy, g.w0)) * glm::inverse(g.volumeFromWorld);
}
}  // namespace

ViewGrid makeViewGrid(const CameraSpec& cam, const glm::u32vec3& dims, const glm::dvec3& spacing) {
  return makeViewGrid(cam, dims,
                      glm::dmat3(glm::dvec3(spacing.x, 0, 0), glm::dvec3(0, spacing.y, 0),
                                 glm::dvec3(0, 0, spacing.z)));
}

ViewGrid makeViewGrid(const CameraSpec& cam, const glm::u32vec3& dims,
                      const glm::dmat3& worldFromIndex) {
  constexpr uint32_t kMaxSide = 16384;
  if (cam.width == 0 || cam.height == 0 || cam.width > kMaxSide || cam.height > kMaxSide)
    throw UsageError("image size " + std::to_string(cam.width) + "x" + std::to_string(cam.height) +
                     " is out of range: each side must lie in 1.." + std::to_string(kMaxSide));
  if (!(cam.zoom > 0) || !std::isfinite(cam.zoom)) throw UsageError("--zoom must be positive");
  if (!(cam.step > 0) || !std::isfinite(cam.step)) throw UsageError("--step must be positive");
  // An infinite or NaN angle would make every ray NaN: an empty image, no error.
  if (!std::isfinite(cam.azimuthDeg))
    throw UsageError("--azimuth must be a finite number of degrees (for a turntable, --orbit too)");
  if (!std::isfinite(cam.elevationDeg))
    throw UsageError("--elevation must be a finite number of degrees");
  if (!std::isfinite(cam.rollDeg)) throw UsageError("--roll must be a finite number of degrees");
  if (!std::isfinite(cam.pan.x) || !std::isfinite(cam.pan.y))
    throw UsageError("--pan must be two finite numbers of pixels");

  // Camera frame in world axes: forward (eye to scene), right, up.
  glm::dvec3 forward;
  if (cam.direction) {
    forward = unitAlong(*cam.direction, "--direction");
    if (forward == glm::dvec3(0)) throw UsageError("--direction must not be zero");
  } else {
    const double az = glm::radians(cam.azimuthDeg), el = glm::radians(cam.elevationDeg);
    forward = -glm::dvec3(std::sin(az) * std::cos(el), std::cos(az) * std::cos(el), std::sin(el));
  }
  // Up counts by its direction only: parallel means parallel whatever its length.
  glm::dvec3 up = unitAlong(cam.up, "--up");
  if (up == glm::dvec3(0)) throw UsageError("--up must not be the zero vector");
  glm::dvec3 right = glm::cross(forward, up);
  if (glm::length(right) < 1e-9) {
    if (cam.direction) throw UsageError("--direction is parallel to --up; give another --up");
    up = glm::dvec3(0, 1, 0);  // looking straight down or up: any horizontal up will do
    right = glm::cross(forward, up);
  }
  right = glm::normalize(right);
  up = glm::cross(right, forward);
  const double roll = glm::radians(cam.rollDeg);
  const glm::dvec3 r2 = std::cos(roll) * right + std::sin(roll) * up;
  const glm::dvec3 u2 = -std::sin(roll) * right + std::cos(roll) * up;

  const IndexMap map = indexMap(worldFromIndex);
  const glm::dvec3 spacing = map.spacing;
  const glm::dvec3 centre = map.world(0.5 * (glm::dvec3(dims) - 1.0));  // voxel centre to centre
  const double diameter = boxDiameter(map, dims);
  const bool perspective = cam.fieldOfViewDeg != 0;
  if (perspective && !(cam.fieldOfViewDeg > 0 && cam.fieldOfViewDeg < 180))
    throw UsageError(
        "--perspective must be a field of view in degrees between 0 and 180 (exclusive), "
        "e.g. --perspective 30");
  // Perspective: the eye sees the bounding sphere under the half angle `half`, from
  // `distance`; a pixel at unit distance spans `pixelAngle` (zoom narrows it), and at
  // the centre's depth `pixel`, which places the centre plane's grid as a parallel
  // view of that pixel would.
  if (cam.eyeDistance && !perspective)
    throw UsageError("--distance places a perspective eye; give --perspective FOV too");
  constexpr double kMaxEyeRadii = 1e6;
  if (cam.eyeDistance && !(*cam.eyeDistance >= 0 && *cam.eyeDistance <= kMaxEyeRadii))
    throw UsageError(
        "--distance must be a number of bounding-sphere radii from 0 to 1e6 (below 1 the eye "
        "is inside the volume's sphere), e.g. --distance 0.5");
  const double half = perspective ? glm::radians(cam.fieldOfViewDeg) / 2 : 0;
  const double radius = 0.5 * diameter;
  const double distance =
      perspective ? radius * (cam.eyeDistance ? *cam.eyeDistance : 1 / std::sin(half)) : 0;
  const double pixelAngle =
      perspective ? 2 * std::tan(half) / double(std::min(cam.width, cam.height)) / cam.zoom : 0;
  // An eye inside the sphere measures pixels at one radius (the centre would give 0).
  const double pixel = perspective ? pixelAngle * std::max(distance, radius)
                                   : diameter / double(std::min(cam.width, cam.height)) / cam.zoom;
  const double minSpacing = std::min({spacing.x, spacing.y, spacing.z});
  const double stepWorld = cam.step * minSpacing;
  const double maxSpacing = std::max({spacing.x, spacing.y, spacing.z});
  if (!(pixel / maxSpacing >= kMinPixelVoxels)) {
    char text[200];
    std::snprintf(text, sizeof(text),
                  "--zoom %g makes a pixel %.3g voxels wide, below the %g that sample positions "
                  "can hold; give a smaller --zoom",
                  cam.zoom, pixel / maxSpacing, kMinPixelVoxels);
    throw UsageError(text);
  }
  if (!(stepWorld / minSpacing <= kMaxStepVoxels)) {
    char text[160];
    std::snprintf(text, sizeof(text),
                  "--step %g is beyond %g voxels (a step longer than the volume takes at most "
                  "one sample per ray); give a smaller --step",
                  cam.step, kMaxStepVoxels);
    throw UsageError(text);
  }
  if (!(std::max(std::abs(cam.pan.x), std::abs(cam.pan.y)) * pixel / minSpacing <= kMaxPanVoxels))
    throw UsageError(
        "--pan moves the view more than 1e30 voxels off the volume; give a smaller --pan");

  // World point of pixel (i, j) at depth k: centre + x r2 + y u2 + z forward.
  const double x0 = (0.5 - 0.5 * cam.width) * pixel + cam.pan.x * pixel;
  const double y0 = (0.5 * cam.height - 0.5) * pixel + cam.pan.y * pixel;
  auto toVolume = [&](const glm::dvec3& world) { return map.index(world); };
  ViewGrid g;
  g.width = cam.width;
  g.height = cam.height;
  // CameraSpec::depthPhase: by default samples lie a third of a step (of a voxel, for
  // steps longer than one) past whole steps from the view plane through the volume's
  // centre. On an axis-aligned view with a power-of-two step, whole steps from the
  // centre land exactly on the volume's faces (for even sides, or odd, depending on
  // the phase), and a face's sample is in the half-open volume at its low face and out
  // at its high one: the image would then change when the data is stored flipped. A
  // third is no dyadic fraction, so no such view puts a sample on a face (faces lie at
  // half voxels from the centre).
  if (!(cam.depthPhase >= 0 && cam.depthPhase < 1))
    throw UsageError("the depth phase must lie in [0, 1) steps");
  const double phase = cam.depthPhase * std::min(stepWorld, minSpacing);
  const glm::dvec3 baseD = toVolume(centre + x0 * r2 + y0 * u2 + phase * forward);
  const glm::dvec3 exD = toVolume(pixel * r2), eyD = toVolume(-pixel * u2);
  const glm::dvec3 ezD = toVolume(stepWorld * forward);
  g.base = glm::vec3(baseD);
  g.baseD = baseD;
  g.ex = glm::vec3(exD);
  g.ey = glm::vec3(eyD);
  g.ez = glm::vec3(ezD);
  // Placement works from the float vectors the samples use, so it agrees with them.
  g.gridFromVolume = glm::inverse(glm::dmat3(glm::dvec3(g.ex), glm::dvec3(g.ey), glm::dvec3(g.ez)));
  g.stepWorld = float(stepWorld);
  g.pixelsPerVoxel = minSpacing / pixel;
  // View space for shading: x right, y up, z forward. A gradient in value per voxel
  // becomes value per world unit through the inverse transpose of the map (dividing
  // by the spacing, for a diagonal one).
  const glm::dmat3 viewFromWorld = glm::transpose(glm::dmat3(r2, u2, forward));
  g.worldFromVolumeGradient = glm::mat3(worldFromGradient(map));
  g.viewFromVolumeGradient = glm::mat3(viewFromWorld * worldFromGradient(map));
  g.towardsViewer = glm::vec3(0, 0, -1);
  // Samples per ray must fit an int (and a frame in reasonable time): a tiny --step
  // would overflow the conversion below and silently render nothing.
  const double halfSamples = std::ceil(0.5 * diameter / stepWorld);
  if (!(halfSamples <= double(kMaxHalfSamples))) {
    char text[160];
    std::snprintf(text, sizeof(text),
                  "--step %g is too small for this volume (%.3g samples per ray, at most %d); "
                  "give a larger --step",
                  cam.step, 2 * halfSamples, 2 * kMaxHalfSamples);
    throw UsageError(text);
  }
  const int reach = int(halfSamples) + 2;
  g.kNear = -reach;
  g.kFar = reach;
  if (perspective) {
    g.perspective = true;
    g.eyeD = toVolume(centre - distance * forward);
    const double cx = 0.5 - 0.5 * cam.width + cam.pan.x, cy = 0.5 * cam.height - 0.5 + cam.pan.y;
    g.w0 = forward + (cx * pixelAngle) * r2 + (cy * pixelAngle) * u2;
    g.wx = pixelAngle * r2;
    g.wy = -pixelAngle * u2;
    g.volumeFromWorld =
        map.diagonal ? glm::dmat3(glm::dvec3(1 / spacing.x, 0, 0), glm::dvec3(0, 1 / spacing.y, 0),
                                  glm::dvec3(0, 0, 1 / spacing.z))
                     : map.indexFromWorld;
    g.eyeDistance = distance;
    g.radius = 0.5 * diameter;
    setPerspectiveDepths(g, cam.depthPhase * std::min(stepWorld, minSpacing) / stepWorld);
    setPerspectiveProjection(g);
  }
  return g;
}

GridRay ViewGrid::perspectiveRay(int32_t i, int32_t j) const {
  const glm::dvec3 w = w0 + double(i) * wx + double(j) * wy;
  const glm::dvec3 d = volumeFromWorld * (w * (double(stepWorld) / glm::length(w)));
  return {glm::vec3(eyeD + firstStep * d), glm::vec3(d)};
}

ViewGrid sparserGrid(const ViewGrid& grid, double pixels) {
  OCTVOL_CHECK(pixels > 1 && std::isfinite(pixels));
  ViewGrid g = grid;
  auto rays = [&](uint32_t side) { return uint32_t(std::floor(double(side - 1) / pixels)) + 2; };
  g.width = rays(grid.width);
  g.height = rays(grid.height);
  g.ex = glm::vec3(glm::dvec3(grid.ex) * pixels);
  g.ey = glm::vec3(glm::dvec3(grid.ey) * pixels);
  g.gridFromVolume = glm::inverse(glm::dmat3(glm::dvec3(g.ex), glm::dvec3(g.ey), glm::dvec3(g.ez)));
  g.pixelsPerVoxel = grid.pixelsPerVoxel / pixels;
  if (g.perspective) {
    g.wx = grid.wx * pixels;
    g.wy = grid.wy * pixels;
    setPerspectiveProjection(g);
  }
  return g;
}

ViewGrid levelGrid(const ViewGrid& grid, int level) {
  OCTVOL_CHECK(level >= 0 && level < 32);
  if (level == 0) return grid;
  const double scale = double(uint64_t(1) << level);
  // Level-0 voxel centre c lies at (c - (scale - 1) / 2) / scale in level coordinates.
  const glm::dvec3 shift(0.5 * (scale - 1));
  ViewGrid g = grid;
  g.baseD = (grid.baseD - shift) / scale;
  g.base = glm::vec3(g.baseD);
  g.ex = glm::vec3(glm::dvec3(grid.ex) / scale);
  g.ey = glm::vec3(glm::dvec3(grid.ey) / scale);
  g.ez = grid.ez;  // one step: as many of the level's voxels as level 0's step of its own
  g.gridFromVolume = glm::inverse(glm::dmat3(glm::dvec3(g.ex), glm::dvec3(g.ey), glm::dvec3(g.ez)));
  g.stepWorld = float(double(grid.stepWorld) * scale);
  g.viewFromVolumeGradient = grid.viewFromVolumeGradient / float(scale);
  g.worldFromVolumeGradient = grid.worldFromVolumeGradient / float(scale);
  g.pixelsPerVoxel = grid.pixelsPerVoxel * scale;
  // The same depth range in steps scale times as long.
  const int half = int(std::ceil(double(grid.kFar - 2) / scale)) + 2;
  g.kNear = -half;
  g.kFar = half;
  if (g.perspective) {
    // The same eye and rays; a world vector is 1/scale as many of the level's voxels.
    g.eyeD = (grid.eyeD - shift) / scale;
    g.volumeFromWorld = grid.volumeFromWorld / scale;
    const double phase = grid.firstStep - std::floor(grid.firstStep);
    setPerspectiveDepths(g, phase / scale);
    setPerspectiveProjection(g);
  }
  return g;
}

glm::dmat4 levelWorldMap(const format::OctvFile& level, CameraSpace space) {
  if (space == CameraSpace::kWorld) return level.world().affine;
  const double* s = level.header().spacing;  // 2^level times level 0's
  const double scale = double(uint64_t(1) << level.level());
  glm::dmat4 m(1.0);
  for (int a = 0; a < 3; ++a) {
    m[a][a] = s[a];
    m[3][a] = s[a] / scale * (scale - 1) / 2;  // level-0 centre 2^k v + (2^k - 1) / 2
  }
  return m;
}

glm::dmat3 worldFromIndexOf(const format::OctvFile& level, CameraSpace space) {
  return glm::dmat3(levelWorldMap(level, space));
}

LevelFrame::LevelFrame(const format::OctvFile& f, CameraSpace space)
    : dims(f.levelZeroDims()),
      levelWorldFromIndex(worldFromIndexOf(f, space)),
      levelWorld(levelWorldMap(f, space)),
      level(f.level()),
      scale(double(uint64_t(1) << f.level())) {
  worldFromIndex = levelWorldFromIndex / scale;  // exact: a power of two
}

ViewGrid LevelFrame::viewGrid(const CameraSpec& camera) const {
  return levelGrid(makeViewGrid(camera, dims, worldFromIndex), level);
}

}  // namespace octvol
