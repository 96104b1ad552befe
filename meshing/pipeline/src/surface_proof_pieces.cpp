// The geometry of the surface proof's pieces (surface_proof_pieces.hpp).
#include "surface_proof_pieces.hpp"

#include <algorithm>

namespace ta::meshing::surface_index {

double polygonArea(const std::vector<Vec3>& poly) {
  Vec3 sum = Vec3::Zero();
  for (std::size_t k = 1; k + 1 < poly.size(); ++k) {
    sum += (poly[k] - poly[0]).cross(poly[k + 1] - poly[0]);
  }
  return 0.5 * sum.norm();
}

double pieceRadius(const std::array<Vec3, 3>& p) {
  const double a = (p[1] - p[2]).norm(), b = (p[2] - p[0]).norm(), c = (p[0] - p[1]).norm();
  const double longest = std::max({a, b, c});
  const double twice_area = (p[1] - p[0]).cross(p[2] - p[0]).norm();
  if (!(twice_area > 0)) return longest;
  return std::min(longest, a * b * c / (2 * twice_area));
}

double polygonRadius(const std::vector<Vec3>& poly) {
  Vec3 mean = Vec3::Zero();
  for (const Vec3& p : poly) mean += p;
  mean /= static_cast<double>(poly.size());
  double r = 0, diameter = 0;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    r = std::max(r, (poly[i] - mean).norm());
    for (std::size_t j = i + 1; j < poly.size(); ++j)
      diameter = std::max(diameter, (poly[i] - poly[j]).norm());
  }
  return std::min(2 * r, diameter);
}

double againstSet(const TriangleSet& set, const Vec3* points, std::size_t n,
                  std::vector<double>& nearest) {
  nearest.assign(n, kInf);
  return againstSetFrom(set, points, n, nearest, kInf);
}

double againstSetFrom(const TriangleSet& set, const Vec3* points, std::size_t n,
                      std::vector<double>& nearest, double fixed) {
  // The points' own sphere: a triangle whose sphere lies farther from it
  // than both `fixed` and every point's nearest so far can lower neither,
  // and is passed over at once. The margin covers the rounding of this
  // test and of each point's own below.
  Vec3 mean = Vec3::Zero();
  for (std::size_t k = 0; k < n; ++k) mean += points[k];
  mean /= static_cast<double>(std::max<std::size_t>(n, 1));
  double spread = 0;
  for (std::size_t k = 0; k < n; ++k) spread = std::max(spread, (points[k] - mean).norm());
  spread += 1e-9;
  double farthest_nearest = n == 0 ? kInf : *std::max_element(nearest.begin(), nearest.end());
  for (std::size_t i = 0; i < set.size(); ++i) {
    const Vec3& centre = set.centre(i);
    const double radius = set.radius(i);
    const double gap = (mean - centre).norm() - spread - radius;
    if (gap >= fixed && gap >= farthest_nearest) continue;
    const std::array<Vec3, 3>& c = set.corners(i);
    // A point's distance to c is at least its distance to c's sphere:
    // where that cannot lower the point's nearest, and c can no longer
    // lower `fixed`, the exact distance is not needed. The results are
    // those of measuring all.
    double far = 0;
    bool over = false;  // far >= fixed already: c cannot lower it
    bool lowered = false;
    for (std::size_t k = 0; k < n; ++k) {
      const double below = (points[k] - centre).norm() - radius;
      if (!over && below >= fixed) over = true;
      if (over && below >= nearest[k]) continue;
      const double d = pointTriangleDistance(points[k], c[0], c[1], c[2]);
      if (d < nearest[k]) {
        nearest[k] = d;
        lowered = true;
      }
      if (!over) {
        far = std::max(far, d);
        over = far >= fixed;
      }
    }
    if (!over) fixed = std::min(fixed, far);
    if (lowered) farthest_nearest = *std::max_element(nearest.begin(), nearest.end());
  }
  return fixed;
}

}  // namespace ta::meshing::surface_index
