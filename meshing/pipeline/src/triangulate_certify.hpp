#pragma once
// Private to the pipeline (meshing/pipeline/src): what proves that a face of one part's
// triangulation is a face of the whole scan's (triangulate_parts.cpp): no
// site outside the part lies in its circumdisk, or outside its hull edge.
// The disk tests are proven despite rounding; the few they cannot decide go
// to exact CGAL predicates against the sites of a grid. The tests run for
// every face of every part: inline.

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

#include "triangulate_delaunay.hpp"

namespace ta::meshing::detail {

// Least gap (rad) between a certified circumdisk and another part's sites,
// on top of the bound on its rounding.
inline constexpr double kBandSlackRad = 1e-9;

// A closed range of elevations (y), lo <= y <= hi: the sites a part holds.
struct YRange {
  double lo = 0, hi = 0;
};

// A hull edge (u, v) of a part's triangulation, its inside on the right,
// and the least y of the sites that could change it there.
struct HullEdge {
  const Point2& u;
  const Point2& v;
  double y_min = 0;
};

// An axis-aligned box of sites (empty: x0 > x1).
struct Box {
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  bool empty() const { return x0 > x1; }
  void add(const Point2& p) {
    x0 = std::min(x0, p.x()), x1 = std::max(x1, p.x());
    y0 = std::min(y0, p.y()), y1 = std::max(y1, p.y());
  }
};

// The circumdisk of a CCW triangle (a, b, c), for tests proven despite
// rounding. The centre a + u is computed as usual; its error is bounded by
// about a thousand roundings of the terms it is made of, times the
// cancellation in the determinant (the differences of coordinates are exact
// or correct to one rounding, by the Sterbenz lemma). A point q is outside
// when dist(a + u, q) - |u| exceeds twice that bound, tested as
// |w|^2 - 2 w.u for w = q - a: no cancellation of the huge radius of a
// sliver along a border row.
class Circumdisk {
 public:
  Circumdisk(const Point2& a, const Point2& b, const Point2& c) : a_(a) {
    const double bx = b.x() - a.x(), by = b.y() - a.y();
    const double cx = c.x() - a.x(), cy = c.y() - a.y();
    const double p1 = bx * cy, p2 = by * cx;
    const double det = p1 - p2;
    if (!(det > 0)) return;
    const double b2 = bx * bx + by * by, c2 = cx * cx + cy * cy;
    ux_ = (cy * b2 - by * c2) / (2 * det);
    uy_ = (bx * c2 - cx * b2) / (2 * det);
    const double cancel = (std::abs(p1) + std::abs(p2)) / det;
    u_err_ =
        kRel * ((std::abs(cy * b2) + std::abs(by * c2) + std::abs(bx * c2) + std::abs(cx * b2)) /
                    (2 * det) +
                (std::abs(ux_) + std::abs(uy_)) * (1 + cancel));
    u_len_ = std::sqrt(ux_ * ux_ + uy_ * uy_);
    ok_ = std::isfinite(u_len_) && std::isfinite(u_err_);
  }

  // Whether the disk, closed, misses the closed box: proven (false when that
  // cannot be told).
  bool misses(const Box& box) const {
    if (box.empty()) return true;
    return outside(std::clamp(a_.x() + ux_, box.x0, box.x1),
                   std::clamp(a_.y() + uy_, box.y0, box.y1));
  }
  // Whether q is strictly outside the disk: proven (false when that cannot
  // be told).
  bool outside(double qx, double qy) const {
    if (!ok_) return false;
    const double wx = qx - a_.x(), wy = qy - a_.y();
    const double w2 = wx * wx + wy * wy;
    const double lhs = w2 - 2 * (wx * ux_ + wy * uy_);
    const double lhs_err = kRel * (w2 + 2 * (std::abs(wx * ux_) + std::abs(wy * uy_)));
    return lhs - lhs_err >
           2 * u_err_ * (std::sqrt(w2) + 2 * u_len_) + kBandSlackRad * kBandSlackRad;
  }

 private:
  static constexpr double kRel = 1e-13;
  Point2 a_;
  double ux_ = 0, uy_ = 0, u_err_ = 0, u_len_ = 0;
  bool ok_ = false;
};

// Whether the circumdisk of the CCW triangle (a, b, c) lies strictly inside
// lo < y < hi: the quick test for the many small, well-shaped triangles
// (the determinant's cancellation below 1000), whose circumcentre is then
// correct to far better than the 1e-9 relative and 1e-12 rad of slack.
// False when it cannot tell (Circumdisk then decides).
inline bool diskInStrip(const Point2& a, const Point2& b, const Point2& c, double lo, double hi) {
  const double bx = b.x() - a.x(), by = b.y() - a.y();
  const double cx = c.x() - a.x(), cy = c.y() - a.y();
  const double p1 = bx * cy, p2 = by * cx;
  const double det = p1 - p2;
  if (!(std::abs(p1) + std::abs(p2) < 1e3 * det)) return false;
  const double b2 = bx * bx + by * by, c2 = cx * cx + cy * cy;
  const double inv = 0.5 / det;
  const double ux = (cy * b2 - by * c2) * inv, uy = (bx * c2 - cx * b2) * inv;
  const double r2 = (ux * ux + uy * uy) * (1 + 1e-9);
  const double y = a.y() + uy;
  const double below = y - lo - 1e-12, above = hi - y - 1e-12;
  return below > 0 && below * below > r2 && above > 0 && above * above > r2;
}

// Whether the closed box lies strictly on the right of the line through u
// and v (inside a hull edge (u, v) seen as an infinite face; exact).
inline bool boxInside(const Point2& u, const Point2& v, const Box& b) {
  return CGAL::orientation(u, v, Point2(b.x0, b.y0)) == CGAL::RIGHT_TURN &&
         CGAL::orientation(u, v, Point2(b.x1, b.y0)) == CGAL::RIGHT_TURN &&
         CGAL::orientation(u, v, Point2(b.x0, b.y1)) == CGAL::RIGHT_TURN &&
         CGAL::orientation(u, v, Point2(b.x1, b.y1)) == CGAL::RIGHT_TURN;
}

// All sites in a grid of cells with their bounding boxes, to find the few
// of another part's that may lie in a big circumdisk or outside a part's
// hull edge. Built once, by the first part that needs it
// (triangulate_certify.cpp).
class SiteGrid {
 public:
  explicit SiteGrid(const std::vector<Point2>& sites);

  // Appends the sites here that lie outside the hull edge (u, v) of a
  // triangulation (its inside on the right: (u, v) as an infinite face
  // has them) or on it between u and v: the sites whose insertion would
  // change that edge (exact).
  // Only sites outside `held` and at or above edge.y_min are looked at.
  void hullConflicts(const HullEdge& edge, YRange held, std::vector<std::uint32_t>& out) const;

  // Appends the sites here that lie in the circumdisk of the CCW finite
  // face f, perturbed as the triangulation `dt` decides it (exact). Only
  // sites outside `held` are looked at. A face of dt has none of dt's other
  // vertices in it, so what this finds is not in dt.
  void conflicts(const Delaunay& dt, Delaunay::Face_handle f, YRange held,
                 std::vector<std::uint32_t>& out) const;

 private:
  static constexpr int kBlock = 8;

  // visit(site) for the sites of every non-empty cell whose box, and whose
  // block's box, skip(box) does not rule out.
  template <class Skip, class Visit>
  void forCells(const Skip& skip, const Visit& visit) const;

  // The cell p lies in (clamped to the grid).
  std::uint32_t cellOf(const Point2& p) const;

  const std::vector<Point2>& sites_;
  int cells_ = kBlock;  // per side
  double x0_ = 0, y0_ = 0, sx_ = 0, sy_ = 0;
  std::vector<std::uint32_t> start_, index_;
  std::vector<Box> boxes_, blocks_;
};

}  // namespace ta::meshing::detail
