#include "lib/tm/zplane_template.h"

#include <algorithm>
#include <cmath>
#include <glm/geometric.hpp>

namespace octvol {

const BoxEdge kBoxEdges[12] = {{0, 1}, {2, 3}, {4, 5}, {6, 7}, {0, 2}, {1, 3},
                               {4, 6}, {5, 7}, {0, 4}, {1, 5}, {2, 6}, {3, 7}};

namespace {

glm::dvec3 bits(int c) { return glm::dvec3(c & 1, (c >> 1) & 1, (c >> 2) & 1); }

// Puts the vertices [first, end) of a convex polygon in cyclic order, by angle
// about their centroid as given by `at` (positions where no two coincide).
template <class Vertex, class Position>
void orderCyclic(std::vector<Vertex>& v, size_t first, Position at) {
  glm::dvec2 centre(0);
  for (size_t i = first; i < v.size(); ++i) centre += glm::dvec2(at(v[i]));
  centre /= double(v.size() - first);
  std::vector<std::pair<double, Vertex>> keyed;
  for (size_t i = first; i < v.size(); ++i) {
    const glm::dvec2 d = glm::dvec2(at(v[i])) - centre;
    keyed.push_back({std::atan2(d.y, d.x), v[i]});
  }
  std::stable_sort(keyed.begin(), keyed.end(),
                   [](const auto& a, const auto& b) { return a.first < b.first; });
  for (size_t i = 0; i < keyed.size(); ++i) v[first + i] = keyed[i].second;
}

}  // namespace

// ---- shape ----------------------------------------------------------------

TmBlockShape::TmBlockShape(const ViewGrid& grid, int log2Size, double margin)
    : log2_(log2Size),
      margin_(margin),
      edge_(double(1u << log2Size) + 2 * margin),
      gridFromVolume_(grid.gridFromVolume),
      base_(glm::dvec3(grid.base)) {
  // The bottom corner takes the +side on each axis whose step lowers grid z; an axis
  // parallel to the planes takes the low side (either is lowest then).
  for (int ax = 0; ax < 3; ++ax)
    if (gridFromVolume_[ax].z < 0) bottom_ |= 1 << ax;
  for (int c = 0; c < 8; ++c) {
    corner_[c] = gridFromVolume_ * (edge_ * (bits(c) - bits(bottom_)));
    height_ = std::max(height_, corner_[c].z);
  }
  corner_[bottom_] = glm::dvec3(0);
}

glm::dvec3 TmBlockShape::local(int c) const { return edge_ * bits(c); }

glm::dvec3 TmBlockShape::place(const format::BlockRecord& b) const {
  const glm::dvec3 lo = glm::dvec3(b.x, b.y, b.z) - 0.5 - margin_;
  return gridFromVolume_ * (lo + edge_ * bits(bottom_) - base_);
}

double tmMargin(const ViewGrid& grid) {
  const double pixel =
      std::sqrt(double(glm::dot(grid.ex, grid.ex)) + double(glm::dot(grid.ey, grid.ey)));
  return std::max(0.01, 0.05 * pixel);
}

// ---- template ---------------------------------------------------------------

TmTemplate::TmTemplate(const TmBlockShape& shape) : shape_(shape) {
  // Where a corner crosses a plane as q runs over [0, 1): the subinterval ends.
  std::vector<double> ends;
  for (int c = 0; c < 8; ++c) {
    const double z = shape.corner(c).z;
    ends.push_back(std::ceil(z) - z);
  }
  std::sort(ends.begin(), ends.end());
  ends.erase(std::unique(ends.begin(), ends.end()), ends.end());
  const double height = shape.height();
  for (size_t m = 0; m < ends.size(); ++m) {
    Subtemplate sub;
    sub.qLo = ends[m];
    sub.qHi = m + 1 < ends.size() ? ends[m + 1] : 1.0;
    // Inside the subinterval no corner lies on a plane, so which edges a plane cuts,
    // and the cyclic order of the cuts, are read at its middle.
    const double mid = 0.5 * (sub.qLo + sub.qHi);
    for (int32_t plane = int32_t(std::floor(mid + height)); plane >= 1; --plane) {
      const size_t first = sub.vertices.size();
      for (const BoxEdge& e : kBoxEdges) {
        int lo = e.a, hi = e.b;
        if (shape.corner(lo).z > shape.corner(hi).z) std::swap(lo, hi);
        const double zLo = mid + shape.corner(lo).z, zHi = mid + shape.corner(hi).z;
        if (!(zLo < plane && zHi >= plane)) continue;
        const double dz = shape.corner(hi).z - shape.corner(lo).z;
        const glm::dvec3 span = shape.corner(hi) - shape.corner(lo);
        const glm::dvec3 spanLocal = shape.local(hi) - shape.local(lo);
        const double t = (double(plane) - (sub.qLo + shape.corner(lo).z)) / dz;
        Vertex v;
        v.grid = glm::dvec3(0, 0, sub.qLo) + shape.corner(lo) + t * span;
        v.grid.z = double(plane);
        v.local = shape.local(lo) + t * spanLocal;
        v.gridPerQ = glm::dvec3(0, 0, 1) - span / dz;
        v.gridPerQ.z = 0;
        v.localPerQ = -spanLocal / dz;
        sub.vertices.push_back(v);
      }
      if (sub.vertices.size() - first < 3) {
        sub.vertices.resize(first);
        continue;
      }
      const double toMid = mid - sub.qLo;
      orderCyclic(sub.vertices, first,
                  [&](const Vertex& v) { return v.grid + toMid * v.gridPerQ; });
      sub.polygons.push_back({plane, uint32_t(first), uint32_t(sub.vertices.size() - first)});
    }
    subs_.push_back(std::move(sub));
  }
}

uint64_t TmTemplate::bytes() const {
  uint64_t total = 0;
  for (const Subtemplate& s : subs_)
    total += s.vertices.size() * sizeof(Vertex) + s.polygons.size() * sizeof(Polygon);
  return total;
}

const TmTemplate::Subtemplate& TmTemplate::at(double q) const {
  // The last subtemplate starting at or below q.
  auto it = std::upper_bound(subs_.begin(), subs_.end(), q,
                             [](double x, const Subtemplate& s) { return x < s.qLo; });
  return it == subs_.begin() ? subs_.front() : *(it - 1);
}

void TmTemplate::paste(const glm::dvec3& bottom, TmPolygons& out) const {
  const double k = std::floor(bottom.z);
  const double q = bottom.z - k;
  const Subtemplate& sub = at(q);
  const double d = q - sub.qLo;
  const glm::dvec3 shift(bottom.x, bottom.y, k);
  for (const Polygon& p : sub.polygons) {
    const uint32_t first = uint32_t(out.vertices.size());
    for (uint32_t i = 0; i < p.count; ++i) {
      const Vertex& v = sub.vertices[p.first + i];
      TmVertex w;
      w.grid = shift + v.grid + d * v.gridPerQ;
      w.grid.z = k + double(p.plane);
      w.local = v.local + d * v.localPerQ;
      out.vertices.push_back(w);
    }
    out.polygons.push_back({int32_t(k) + p.plane, first, p.count});
  }
}

// ---- brute force ------------------------------------------------------------

void intersectPlanes(const TmBlockShape& shape, const glm::dvec3& bottom, TmPolygons& out) {
  glm::dvec3 corner[8];
  for (int c = 0; c < 8; ++c) corner[c] = bottom + shape.corner(c);
  const double top = bottom.z + shape.height();
  // Planes with some corner strictly below and some at or above: bottom < k <= top.
  for (double plane = std::floor(top); plane > bottom.z; plane -= 1.0) {
    const uint32_t first = uint32_t(out.vertices.size());
    for (const BoxEdge& e : kBoxEdges) {
      int lo = e.a, hi = e.b;
      if (corner[lo].z > corner[hi].z) std::swap(lo, hi);
      if (!(corner[lo].z < plane && corner[hi].z >= plane)) continue;
      const double t = (plane - corner[lo].z) / (corner[hi].z - corner[lo].z);
      TmVertex v;
      v.grid = corner[lo] + t * (corner[hi] - corner[lo]);
      v.grid.z = plane;
      v.local = shape.local(lo) + t * (shape.local(hi) - shape.local(lo));
      out.vertices.push_back(v);
    }
    if (out.vertices.size() - first < 3) {
      out.vertices.resize(first);
      continue;
    }
    orderCyclic(out.vertices, first, [](const TmVertex& v) { return v.grid; });
    out.polygons.push_back({int32_t(plane), first, uint32_t(out.vertices.size() - first)});
  }
}

}  // namespace octvol
