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

double againstSet(const std::vector<std::array<Vec3, 3>>& set, const Vec3* points, std::size_t n,
                  std::vector<double>& nearest) {
  nearest.assign(n, kInf);
  double fixed = kInf;
  for (const auto& c : set) {
    // A point's distance to c is at least its distance to c's bounding
    // sphere (1 nm wider than rounding can make it): where that cannot
    // lower the point's nearest, and c can no longer lower `fixed`, the
    // exact distance is not needed. The results are those of measuring all.
    const Vec3 centre = (c[0] + c[1] + c[2]) / 3.0;
    const double radius =
        std::sqrt(std::max({(c[0] - centre).squaredNorm(), (c[1] - centre).squaredNorm(),
                            (c[2] - centre).squaredNorm()})) +
        1e-9;
    double far = 0;
    bool over = false;  // far >= fixed already: c cannot lower it
    for (std::size_t k = 0; k < n; ++k) {
      const double below = (points[k] - centre).norm() - radius;
      if (!over && below >= fixed) over = true;
      if (over && below >= nearest[k]) continue;
      const double d = pointTriangleDistance(points[k], c[0], c[1], c[2]);
      nearest[k] = std::min(nearest[k], d);
      if (!over) {
        far = std::max(far, d);
        over = far >= fixed;
      }
    }
    if (!over) fixed = std::min(fixed, far);
  }
  return fixed;
}

}  // namespace ta::meshing::surface_index
