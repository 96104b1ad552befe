#pragma once
// Private to the pipeline (meshing/pipeline/src): the seam of a 360 deg scan, which has no gap to
// cut it open at. Its points near +-pi are copied to the far side, so the triangles across the seam
// are made like any other, and of the copies' triangles the window keeps each once
// (triangulate_seam.cpp).

#include <algorithm>
#include <cmath>
#include <cstdint>

#include "triangulate_sites.hpp"

namespace ta::meshing::detail {

// What the seam of a 360 deg scan needs to decide which triangles to keep
// (see seamKeeps).
struct SeamWindow {
  bool full_circle = false;
  double half = 0;                  // half the azimuth period
  double seam_lo = 0, seam_hi = 0;  // inside these a triangle is kept as is
  double disk_lo = 0, disk_hi = 0;  // the circumdisk bounds near the seam
};

// The window of a scan (full_circle: a 360 deg pan; otherwise seamKeeps is
// not asked).
SeamWindow seamWindow(bool full_circle);

// The sites of the angular points: azimuths on the kAzimuthQuantum grid and,
// for a 360 deg scan, the seam copies after the n points, with the index of
// the point each copies.
SiteSet makeSites(const AngularPoints& pts, const SeamWindow& w);

// Whether the seam of a 360 deg scan keeps the triangle of CGAL face
// (p0, p1, p2) whose vertices are points i0, i1, i2 (copies as their
// originals). Depends on the three sites alone (the circumdisk is computed
// from the lexicographically smallest one, whatever CGAL's rotation of the
// face), so every triangulation holding the face decides the same. Inline:
// it runs for every face of a 360 deg scan, in one part and in parts.
inline bool seamKeeps(const SeamWindow& w, const Point2* p[3], std::uint32_t i0, std::uint32_t i1,
                      std::uint32_t i2) {
  // Every triangle of the periodic triangulation appears once per copy;
  // keep the one whose azimuth centroid lies in [-pi, pi). The sum is exact
  // on the azimuth grid, so a translate never lands on the same side of the
  // window edge as its original.
  const double x0 = p[0]->x(), x1 = p[1]->x(), x2 = p[2]->x();
  const double sum = x0 + x1 + x2;
  if (sum < -3 * w.half || sum >= 3 * w.half) return false;
  const double lo = std::min({x0, x1, x2}), hi = std::max({x0, x1, x2});
  if (lo >= w.seam_lo && hi < w.seam_hi) return true;
  // Near the seam, trust only triangles whose circumdisk lies inside the
  // copied range: no point outside it could have broken them, so they are
  // triangles of the periodic triangulation and both sides of the seam
  // agree on them.
  if (i0 == i1 || i1 == i2 || i2 == i0) return false;
  int first = 0;
  for (int k = 1; k < 3; ++k) {
    if (*p[k] < *p[first]) first = k;
  }
  const Point2& a = *p[first];
  const Point2& b = *p[(first + 1) % 3];
  const Point2& c = *p[(first + 2) % 3];
  const double bx = b.x() - a.x(), by = b.y() - a.y();
  const double cx = c.x() - a.x(), cy = c.y() - a.y();
  const double d = 2 * (bx * cy - by * cx);
  const double b2 = bx * bx + by * by, c2 = cx * cx + cy * cy;
  const double ux = (cy * b2 - by * c2) / d, uy = (bx * c2 - cx * b2) / d;
  const double r = std::sqrt(ux * ux + uy * uy);
  return a.x() + ux - r >= w.disk_lo && a.x() + ux + r <= w.disk_hi;
}

}  // namespace ta::meshing::detail
