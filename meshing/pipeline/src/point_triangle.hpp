#pragma once
// Private to the pipeline: the exact point-segment and point-triangle
// distances the decimation's checks and the surface proof both measure by.

#include <Eigen/Core>
#include <algorithm>
#include <cmath>

namespace ta::meshing::detail {

// Squared distance from p to the segment ab (a point when a == b).
inline double pointSegmentDistanceSq(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                     const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = b - a;
  const double len2 = d.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(d) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + t * d)).squaredNorm();
}

// Squared distance from p to triangle abc (Ericson, Real-Time Collision
// Detection, 5.1.5), exact up to rounding for any triangle, degenerate ones
// included.
inline double pointTriangleDistanceSq(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                                      const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  using V3 = Eigen::Vector3d;
  const V3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return ap.squaredNorm();
  const V3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return bp.squaredNorm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return (ap - v * ab).squaredNorm();
  }
  const V3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return cp.squaredNorm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return (ap - w * ac).squaredNorm();
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return (bp - w * (c - b)).squaredNorm();
  }
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 0)) {
    // Degenerate triangle with p "inside" by rounding: its edges.
    return std::min({pointSegmentDistanceSq(p, a, b), pointSegmentDistanceSq(p, b, c),
                     pointSegmentDistanceSq(p, c, a)});
  }
  const double v = vb / denom, w = vc / denom;
  return (ap - ab * v - ac * w).squaredNorm();
}

// A quick sufficient test of pointTriangleDistanceSq(p, a, b, c) <= limit_sq
// for points whose nearest point lies inside the triangle (nearly all that a
// decimation files on a triangle): where p's orthogonal projection falls
// strictly inside abc, its distance is its height over the plane. Set up
// once a triangle, then a few products a point instead of the exact
// distance's case analysis. Never says yes where the exact distance is
// over the limit: it answers for limits a margin (kMargin, relative) below
// the one asked, far over both computations' rounding; where it says no,
// the exact distance decides.
class InteriorTest {
 public:
  explicit InteriorTest(const Eigen::Vector3d (&corner)[3]) {
    n_ = (corner[1] - corner[0]).cross(corner[2] - corner[0]);
    nn_ = n_.squaredNorm();
    // Unnormalized: the sides' normals only give signs, and the height is
    // compared squared against the limit times |n|^2.
    for (int i = 0; i < 3; ++i) m_[i] = n_.cross(corner[(i + 1) % 3] - corner[i]);
  }
  // True only if p is within sqrt(limit_sq) of the triangle of `corner`,
  // the corners it was set up with.
  bool within(const Eigen::Vector3d& p, const Eigen::Vector3d (&corner)[3], double limit_sq) const {
    const Eigen::Vector3d pa = p - corner[0];
    if (!(m_[0].dot(pa) > 0 && m_[1].dot(p - corner[1]) > 0 && m_[2].dot(p - corner[2]) > 0))
      return false;
    const double h = n_.dot(pa);
    return h * h <= limit_sq * (1.0 - kMargin) * nn_;
  }

 private:
  static constexpr double kMargin = 1e-9;
  Eigen::Vector3d n_;
  Eigen::Vector3d m_[3];
  double nn_;
};

}  // namespace ta::meshing::detail
