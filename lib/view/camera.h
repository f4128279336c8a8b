// The camera (parallel or perspective projection) and the one sample grid of a view.
//
// Every rendering path takes its samples from a ViewGrid: sample (i, j, k) is the
// k-th point, one step apart, along the ray through the centre of pixel (i, j), and
// its position in volume coordinates (voxel centres at integers) is
//   volumeFromGrid(i, j, k) = base + i * ex + j * ey + k * ez,
// evaluated by one function in float. Because all paths evaluate the same
// expression for the same integers, they sample bit-identical positions; that is
// what makes templated, brute-force and reference images comparable bit for bit.
// k is anchored at the view plane through the volume centre (a third of a step past
// it, so that axis-aligned views sample no voxel face exactly; see camera.cpp), so
// the grid depends on the view only, not on any block.
//
// Under perspective (CameraSpec::fieldOfViewDeg) the rays leave one eye, each in its
// own direction, so there is no shared ez: ray (i, j) is ViewGrid::ray(i, j), one
// double-precision function rounded to float, and its sample k lies at
// origin + k * dir, `step` apart along the ray (equal steps, so one opacity
// correction serves every ray). All paths take the ray from that one function, so
// they still sample bit-identical positions.
#pragma once

#include <cstdint>
#include <glm/mat3x3.hpp>
#include <glm/vec2.hpp>
#include <glm/vec3.hpp>
#include <optional>

#include "format/reader.h"

namespace octvol {

struct CameraSpec {
  // Orientation: the eye sits at direction (sin az cos el, cos az cos el, sin el)
  // from the volume centre in world axes (x right, y front, z up for RAS data);
  // az = el = 0 looks along -y with +z up. Roll turns the image about the view axis.
  double azimuthDeg = 30.0, elevationDeg = 20.0, rollDeg = 0.0;
  // Or explicitly: the viewing direction (eye to scene) and an up vector, world axes.
  std::optional<glm::dvec3> direction;
  glm::dvec3 up{0, 0, 1};
  double zoom = 1.0;         // 1: the volume's bounding sphere fits the smaller image side
  glm::dvec2 pan{0.0, 0.0};  // in pixels, x right, y up
  uint32_t width = 512, height = 512;
  double step = 1.0;  // sample spacing along rays, in units of the smallest voxel spacing
  // Where samples lie in depth: this fraction of a step (of a voxel, for steps longer
  // than one) past whole steps from the view plane through the volume centre. The
  // default keeps axis-aligned views off the voxel faces (see camera.cpp); 0 puts
  // samples on that plane, for tests that need exact alignments. In [0, 1).
  double depthPhase = 1.0 / 3.0;
  // Perspective: the full angle the smaller image side spans, in degrees, in (0, 180);
  // 0 is a parallel view. The eye stands on the view axis where the volume's bounding
  // sphere just fills that angle; zoom narrows the angle about the centre (the image
  // grows by zoom there, as in a parallel view) and pan shifts the image plane.
  double fieldOfViewDeg = 0;
  // Perspective: the eye's distance from the volume centre in radii of the bounding
  // sphere; below 1 the eye is inside it (a fly-through). Unset: 1 / sin(FOV / 2),
  // where the sphere just fills the field.
  std::optional<double> eyeDistance;
};

// One ray of a grid: sample k at origin + float(k) * dir.
struct GridRay {
  glm::vec3 origin{0}, dir{0};
};

struct ViewGrid {
  uint32_t width = 0, height = 0;
  glm::vec3 base{0}, ex{0}, ey{0}, ez{0};  // volume coordinates, see volumeFromGrid()
  glm::dmat3 gridFromVolume{1.0};          // inverse of [ex ey ez] (double, for placement)
  glm::dvec3 baseD{0};                     // base in double
  glm::vec3 towardsViewer{0, 0, -1};       // unit, view space: from a sample to the eye
  glm::mat3 viewFromVolumeGradient{1.0};   // a gradient per voxel into view space, per world unit
  glm::mat3 worldFromVolumeGradient{1.0};  // the same into world axes (its length is the same)
  float stepWorld = 1.0f;                  // world length of one step
  int kNear = 0, kFar = 0;                 // k range spanning the volume's bounding sphere
  double pixelsPerVoxel = 1;  // the smallest voxel side over the pixel side (perspective:
                              // a pixel at the volume centre's depth)

  // Perspective only (base, ex, ey and ez are then the parallel grid of the view
  // plane through the volume centre, for what needs only a rough direction): ray
  // (i, j) runs from the eye along the world vector w0 + i wx + j wy (forward
  // component 1), its sample k the world distance (firstStep + k) stepWorld from the
  // eye; k in [kNear, kFar] = [0, kFar] spans the bounding sphere.
  bool perspective = false;
  glm::dvec3 eyeD{0};                  // the eye, volume coordinates
  glm::dvec3 w0{0}, wx{0}, wy{0};      // world vectors, see above
  glm::dmat3 volumeFromWorld{1.0};     // a world vector in volume coordinates
  double firstStep = 0;                // a whole number of steps plus the depth phase
  double eyeDistance = 0, radius = 0;  // world: eye to volume centre, bounding sphere
  // Projection: v = pixelFromVolume * (p - eyeD) puts volume point p on pixel
  // (v.x / v.z, v.y / v.z), v.z its world depth along the view axis (in front: > 0).
  glm::dmat3 pixelFromVolume{1.0};

  // The ray of pixel (i, j) (of a sparse grid's ray (i, j)): for a parallel grid
  // {rayOrigin(i, j), ez}, the same bits as rayOrigin and ez.
  GridRay ray(int32_t i, int32_t j) const {
    if (!perspective) return {rayOrigin(i, j), ez};
    return perspectiveRay(i, j);
  }
  GridRay perspectiveRay(int32_t i, int32_t j) const;

  // Evaluated as (base + i ex + j ey) + k ez, left to right: rayOrigin() is the
  // bracket, so a loop over k may hoist it and still get the same bits.
  glm::vec3 rayOrigin(int32_t i, int32_t j) const { return base + float(i) * ex + float(j) * ey; }
  glm::vec3 volumeFromGrid(int32_t i, int32_t j, int32_t k) const {
    return rayOrigin(i, j) + float(k) * ez;
  }
};

// The grid of `camera` on a volume of `dims` voxels whose index-to-world map has the
// linear part `worldFromIndex` (column a: the world step of one voxel along index
// axis a; translation plays no part in a parallel view). The camera's axes are the
// world's; for a file's world (format 1.3) that is RAS+, so azimuth and elevation 0
// look at the subject's face with superior up whatever the order of the stored axes.
// Throws UsageError for an image size of 0 or beyond 16384, a zoom or step that is
// not positive, an angle that is not finite, a step so small that a ray would take
// more than 2^23 samples, a direction parallel to `up`, or a singular map.
ViewGrid makeViewGrid(const CameraSpec& camera, const glm::u32vec3& dims,
                      const glm::dmat3& worldFromIndex);
// The same in index space scaled by `spacing` (worldFromIndex = diag(spacing)): the
// camera's axes are the stored axes.
ViewGrid makeViewGrid(const CameraSpec& camera, const glm::u32vec3& dims,
                      const glm::dvec3& spacing);

// The grid of the same view whose rays lie `pixels` (> 1) pixels apart: ray (0, 0) is
// pixel (0, 0)'s, ray (a, b) passes through pixel (a pixels, b pixels) of `grid`,
// and its size is the least that reaches past the last pixel on each axis, so that
// every pixel of `grid` lies between four of its rays. Same depth steps (k) as `grid`.
ViewGrid sparserGrid(const ViewGrid& grid, double pixels);

// The same view on level `level` of the resolution pyramid (format 1.2), whose voxel
// v covers the 2^level voxels [2^level v, 2^level (v + 1)) of level 0 per axis: the
// grid of `grid` (made for level 0) in that level's volume coordinates, with steps
// 2^level times as long (the same count of the level's voxels per step as level 0
// takes of its own). Pixels, and every sample's world position, stay where they
// were; level 0 gives `grid` back.
ViewGrid levelGrid(const ViewGrid& grid, int level);

// Which axes the camera's azimuth, elevation, direction and up are given in.
enum class CameraSpace {
  kWorld,  // the file's world (format 1.3's affine; diag(spacing) for files without one)
  kIndex,  // the stored axes, scaled by the spacing (octvol before 1.3's world)
};

// The linear part of `level`'s index-to-world map in `space`: for kWorld the file's
// affine (OctvFile::world()), for kIndex diag(spacing); for level k, 2^k times
// level 0's.
glm::dmat3 worldFromIndexOf(const format::OctvFile& level, CameraSpace space);
// The whole map of `level`'s voxel centres into `space`, translation included (kIndex:
// level 0's voxel centre (i, j, k) at (i, j, k) * spacing).
glm::dmat4 levelWorldMap(const format::OctvFile& level, CameraSpace space);

// Where a renderer of one level of the pyramid stands: level 0's dims and
// index-to-world map (the camera's frame of reference), the level, and the map of the
// drawn level (2^level times level 0's). Both renderers make their frames' grids,
// step lengths and gradient scales through it.
struct LevelFrame {
  LevelFrame(const format::OctvFile& level, CameraSpace space);

  // The frame's grid in the volume coordinates of the drawn level.
  ViewGrid viewGrid(const CameraSpec& camera) const;
  // A step of `step` voxels of the drawn level, in level-0 voxels (opacity correction).
  double step(double step) const { return step * scale; }

  glm::u32vec3 dims;                    // level 0's
  glm::dmat3 worldFromIndex{1.0};       // level 0's
  glm::dmat3 levelWorldFromIndex{1.0};  // the drawn level's
  glm::dmat4 levelWorld{1.0};           // the drawn level's, translation included
  int level = 0;
  double scale = 1;  // 2^level
};

}  // namespace octvol
