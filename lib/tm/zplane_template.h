// Z-plane polygons of texture blocks: by template (paper Section 3.4, Figures 5 to 7)
// or by plane/box intersection (the brute-force twin).
//
// Texture mapping draws each block as the polygons that the view's sample planes
// (grid z = k, integer k, one step apart; see camera.h) cut from it, back to front.
// Every block of one size has the same shape in grid space, a parallelepiped, so the
// cut of a block whose bottom vertex (lowest grid z) sits at (x, y, k + q), k integer
// and q in [0, 1), is the cut of a sample block with its bottom vertex at (0, 0, q)
// translated by (x, y, k). As q grows each polygon vertex slides along its edge by
// q * p_e (p_e in the plane, per edge), which holds while every plane cuts the same
// edges: the corners' offsets q_i = ceil(z_i) - z_i split [0, 1) into subintervals,
// and a subtemplate per subinterval, built at its low end, serves every q in it.
//
// Each block is cut from its box grown by `margin` voxels per face. A fragment shader
// keeps exactly the samples whose positions lie in the block's half-open box (the
// test the raycaster trims with), so a sample on a shared face belongs to one block
// only; the margin makes sure the rasterized polygons cover every such sample
// despite rounding and the rasterizer's snapping of vertices to sub-pixel steps.
//
// Everything here is in double precision; the renderer converts to float for GL.
#pragma once

#include <cstdint>
#include <glm/vec3.hpp>
#include <vector>

#include "format/layout.h"
#include "lib/view/camera.h"

namespace octvol {

// A polygon vertex: grid position (x = pixel column, y = pixel row, z = the plane k,
// an integer) and position inside the grown box, in voxels from its low corner.
struct TmVertex {
  glm::dvec3 grid;
  glm::dvec3 local;
};

struct TmPolygon {
  int32_t plane;          // k
  uint32_t first, count;  // vertices [first, first + count) of the owning TmPolygons
};

// The polygons of one or more blocks, back to front (decreasing k) per block.
struct TmPolygons {
  std::vector<TmVertex> vertices;
  std::vector<TmPolygon> polygons;
  void clear() {
    vertices.clear();
    polygons.clear();
  }
};

// A block size's grown box in grid space, and where a block of that size sits.
class TmBlockShape {
 public:
  TmBlockShape(const ViewGrid& grid, int log2Size, double margin);
  int log2Size() const { return log2_; }
  double margin() const { return margin_; }
  double edge() const { return edge_; }  // s + 2 margin, voxels
  // Grid position of corner c (bit 0: +x, 1: +y, 2: +z of the box) relative to the
  // bottom corner, and that corner's local position.
  const glm::dvec3& corner(int c) const { return corner_[c]; }
  glm::dvec3 local(int c) const;
  int bottom() const { return bottom_; }
  double height() const { return height_; }  // grid z of the top corner above the bottom
  // Grid position of block b's bottom corner.
  glm::dvec3 place(const format::BlockRecord& b) const;

 private:
  int log2_;
  double margin_, edge_;
  int bottom_ = 0;
  glm::dvec3 corner_[8];
  double height_ = 0;
  glm::dmat3 gridFromVolume_;
  glm::dvec3 base_;
};

// The 12 edges of a box, as corner pairs differing in one bit.
struct BoxEdge {
  uint8_t a, b;
};
extern const BoxEdge kBoxEdges[12];

class TmTemplate {
 public:
  struct Vertex {
    glm::dvec3 grid;  // at the subinterval's low end, relative to the block's (x, y, k)
    glm::dvec3 local;
    glm::dvec3 gridPerQ;   // p_e: the grid shift per unit of q (z component 0)
    glm::dvec3 localPerQ;  // the same for the local position
  };
  struct Polygon {
    int32_t plane;  // relative to k
    uint32_t first, count;
  };
  struct Subtemplate {
    double qLo, qHi;  // [qLo, qHi)
    std::vector<Vertex> vertices;
    std::vector<Polygon> polygons;  // decreasing plane: back to front
  };

  explicit TmTemplate(const TmBlockShape& shape);
  const TmBlockShape& shape() const { return shape_; }
  const std::vector<Subtemplate>& subtemplates() const { return subs_; }
  // Memory held by the subtemplates' vertices and polygons.
  uint64_t bytes() const;
  // The subtemplate serving offset q in [0, 1).
  const Subtemplate& at(double q) const;
  // Appends block b's polygons, back to front; or those of a block of this size
  // whose bottom corner sits at grid position `bottom`.
  void paste(const format::BlockRecord& b, TmPolygons& out) const { paste(shape_.place(b), out); }
  void paste(const glm::dvec3& bottom, TmPolygons& out) const;

 private:
  TmBlockShape shape_;
  std::vector<Subtemplate> subs_;
};

// Brute force: intersects every plane with block b's grown box. Appends back to front.
void intersectPlanes(const TmBlockShape& shape, const glm::dvec3& bottom, TmPolygons& out);
inline void intersectPlanes(const TmBlockShape& shape, const format::BlockRecord& b,
                            TmPolygons& out) {
  intersectPlanes(shape, shape.place(b), out);
}

// The margin the renderer grows boxes by: enough that rasterization covers every
// pixel centre inside a box (1/20 pixel, at least 0.01 voxel).
double tmMargin(const ViewGrid& grid);

}  // namespace octvol
