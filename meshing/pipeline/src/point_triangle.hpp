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

}  // namespace ta::meshing::detail
