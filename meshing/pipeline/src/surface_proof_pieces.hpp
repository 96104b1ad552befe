#pragma once
// Private to the surface proof (surface_proof.cpp): the geometry of its
// pieces — a final triangle's cone, convex pieces of its plane cut by
// planes through S's origin — and their bounds against fixed triangles.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <array>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

#include "surface_proof_index.hpp"

namespace ta::meshing::surface_index {

inline constexpr double kInf = std::numeric_limits<double>::infinity();
// Relative slack of the coverage tests: a reference edge this close to a
// final triangle's footprint counts as meeting it (the safe side: the
// triangle then takes the subdivision path).
inline constexpr double kCoverSlack = 1e-9;
// A piece is covered by the cells under it when their areas, lifted onto
// it, add up to all but this share of its own (the rest is rounding: a
// real gap this thin is a few times the rounding margin across a metre).
inline constexpr double kCoverAreaShare = 1e-7;
// At most this many fixed-triangle candidates for one final triangle.
inline constexpr std::size_t kMaxCandidates = 1u << 14;
// Levels of halving of one cell over its target, at most.
inline constexpr int kCellDepth = 10;

// A final triangle's cone (the directions seen from S's origin through it)
// and its plane (normal.dot(x) = offset).
struct Cone {
  std::array<Vec3, 3> corner;
  Vec3 normal;
  double offset = 0;
  double area = 0;
  double sign = 1;  // the winding's sign on the sphere, det(corners)
  bool proper = false;

  explicit Cone(const std::array<Vec3, 3>& p) : corner(p) {
    const double det = p[0].dot(p[1].cross(p[2]));
    const double scale = p[0].norm() * p[1].norm() * p[2].norm();
    sign = det < 0 ? -1 : 1;
    normal = (p[1] - p[0]).cross(p[2] - p[0]);
    offset = normal.dot(p[0]);
    area = 0.5 * normal.norm();
    // Edge-on to the sensor (the cone flat) or with no area: no overlay.
    proper = std::abs(det) > 1e-9 * scale && area > 0 && std::abs(offset) > 0;
  }
};

// A convex polygon of the final triangle's plane, wound as the triangle,
// with the planes through S's origin and each side (m[i].dot(d) >= 0 inside).
struct Piece {
  std::vector<Vec3> v;
  std::vector<Vec3> m;
  std::vector<double> m_norm;

  void planes(double sign) {
    m.resize(v.size());
    m_norm.resize(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
      m[i] = sign * v[i].cross(v[(i + 1) % v.size()]);
      m_norm[i] = m[i].norm();
    }
  }

  // Whether the segment a-b meets the piece's cone widened by kCoverSlack,
  // beyond touching it at a corner it shares or running along a side
  // (within the slack of a side's plane: then `along` is set, and the
  // hairline between, which the reference may not cover, is what
  // alongMargin pays for). A segment from a corner of a convex cone enters
  // it at once or never, so there the two planes through the corner tell.
  bool meets(const Vec3& a, const Vec3& b, bool& along) const {
    const std::size_t n = v.size();
    std::size_t ka = n, kb = n;
    for (std::size_t k = 0; k < n; ++k) {
      if (v[k] == a) ka = k;
      if (v[k] == b) kb = k;
    }
    if (ka < n && kb < n) return false;
    if (ka < n || kb < n) {
      const std::size_t k = ka < n ? ka : kb;
      const Vec3& p = ka < n ? b : a;
      const std::size_t before = (k + n - 1) % n;
      const double reach = p.norm();
      const double fk = m[k].dot(p), fb = m[before].dot(p);
      const double sk = kCoverSlack * m_norm[k] * reach, sb = kCoverSlack * m_norm[before] * reach;
      if (!(fk > -sk && fb > -sb)) return false;
      if (fk <= sk || fb <= sb) {
        along = true;
        return false;
      }
      return true;
    }
    const double reach = std::max(a.norm(), b.norm());
    double lo = 0, hi = 1;
    for (std::size_t i = 0; i < n; ++i) {
      const double slack = kCoverSlack * m_norm[i] * reach;
      const double da = m[i].dot(a), db = m[i].dot(b);
      if (std::abs(da) <= slack && std::abs(db) <= slack) {
        along = true;
        return false;
      }
      const double fa = da + slack, fb = db + slack;
      if (fa < 0 && fb < 0) return false;
      if (fa < 0 || fb < 0) {
        const double t = fa / (fa - fb);
        if (fa < 0) {
          lo = std::max(lo, t);
        } else {
          hi = std::min(hi, t);
        }
      }
    }
    return lo <= hi;
  }
};

// Keeps the part of `poly` where n.dot(x) >= 0 (Sutherland-Hodgman, one plane).
inline void clipByPlane(const Vec3& n, std::vector<Vec3>& poly, std::vector<Vec3>& scratch) {
  scratch.clear();
  for (std::size_t k = 0; k < poly.size(); ++k) {
    const Vec3& a = poly[k];
    const Vec3& b = poly[(k + 1) % poly.size()];
    const double fa = n.dot(a), fb = n.dot(b);
    if (fa >= 0) scratch.push_back(a);
    if ((fa >= 0) != (fb >= 0)) scratch.push_back(a + (b - a) * (fa / (fa - fb)));
  }
  poly.swap(scratch);
}

// The area of the convex polygon `poly`.
double polygonArea(const std::vector<Vec3>& poly);

// Every point of the piece is within this of one of its corners: its
// circumradius, or its longest edge when that is less (flat pieces).
double pieceRadius(const std::array<Vec3, 3>& p);

// Every point of a convex polygon is within this of one of its corners:
// its diameter (the farthest pair of corners), or twice the farthest
// corner's distance from their mean (a ball about the mean holds them all,
// so the polygon too) when that is less.
double polygonRadius(const std::vector<Vec3>& poly);

// Fixed triangles to measure points against, each with a sphere that holds
// it (1 nm wider than rounding can make it), so that a far one costs a
// comparison; and, for a large set, a grid of their boxes, so that the far
// ones cost nothing where the points' figures so far bound what matters.
class TriangleSet {
 public:
  // From this many triangles, and after kGridAfter queries of the set (it
  // costs a few of them to make), a query goes through the grid.
  static constexpr std::size_t kGridMinimum = 128;
  static constexpr std::size_t kGridAfter = 4;

  void clear() {
    corners_.clear();
    centre_.clear();
    radius_.clear();
    grid_ready_ = false;
    queries_ = 0;
  }
  void add(const Vec3& a, const Vec3& b, const Vec3& c) {
    const Vec3 centre = (a + b + c) / 3.0;
    corners_.push_back({a, b, c});
    centre_.push_back(centre);
    radius_.push_back(std::sqrt(std::max({(a - centre).squaredNorm(), (b - centre).squaredNorm(),
                                          (c - centre).squaredNorm()})) +
                      1e-9);
    grid_ready_ = false;
    queries_ = 0;
  }
  std::size_t size() const { return corners_.size(); }
  const std::array<Vec3, 3>& corners(std::size_t i) const { return corners_[i]; }
  const Vec3& centre(std::size_t i) const { return centre_[i]; }
  double radius(std::size_t i) const { return radius_[i]; }

  // Whether a query should go through the grid (counts the queries).
  bool gridWorthIt() const { return size() >= kGridMinimum && ++queries_ > kGridAfter; }
  // The triangles whose boxes meet the box [lo, hi], each once (a superset
  // of those within the box's reach), valid until the next call; or null
  // where the box spans so much of the grid that going through every
  // triangle costs less.
  const std::vector<std::uint32_t>* meeting(const Vec3& lo, const Vec3& hi) const;

 private:
  void buildGrid() const;
  // The cell along axis a of an offset from origin_, clamped to the grid.
  std::int64_t cellIndex(double offset, std::size_t a) const {
    const double c = std::floor(offset / cell_);
    if (!(c > 0)) return 0;  // and NaN, from an infinite cell
    return c >= static_cast<double>(dims_[a] - 1) ? dims_[a] - 1 : static_cast<std::int64_t>(c);
  }

  std::vector<std::array<Vec3, 3>> corners_;
  std::vector<Vec3> centre_;
  std::vector<double> radius_;
  // The grid, made at the first query after a change: cells of side cell_
  // from origin_, dims_ of them along each axis; cell k's triangles are
  // ids_[offsets_[k], offsets_[k + 1]). Per thread, as the set is.
  mutable bool grid_ready_ = false;
  mutable std::size_t queries_ = 0;
  mutable std::vector<Vec3> lo_, hi_;  // each triangle's box
  mutable Vec3 origin_ = Vec3::Zero();
  mutable double cell_ = 1;
  mutable std::array<std::int64_t, 3> dims_ = {1, 1, 1};
  mutable std::vector<std::uint32_t> offsets_, ids_;
  mutable std::vector<std::uint32_t> stamp_;
  mutable std::uint32_t now_ = 0;
  mutable std::vector<std::uint32_t> found_;
};

// The points [points, points + n) against a set of fixed triangles: into
// `nearest`, each point's distance to the nearest of them; returned, the
// smallest over the set of the largest point distance to one (a convex
// piece with these corners is within it: distance to one triangle is
// convex).
double againstSet(const TriangleSet& set, const Vec3* points, std::size_t n,
                  std::vector<double>& nearest);
// The same, going on from another set's figures (`nearest` as that left
// it, its returned value as `fixed`): the figures of the two sets as one.
double againstSetFrom(const TriangleSet& set, const Vec3* points, std::size_t n,
                      std::vector<double>& nearest, double fixed);

}  // namespace ta::meshing::surface_index
