#include "support/surface_sampler.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <limits>
#include <unordered_map>
#include <vector>

namespace ta::testing {
namespace {

double segment(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = b - a;
  const double l2 = d.dot(d);
  double t = l2 > 0 ? (p - a).dot(d) / l2 : 0;
  t = std::min(1.0, std::max(0.0, t));
  return (a + t * d - p).norm();
}

// Inside the triangle's prism: the distance to its plane; else to an edge.
double pointToTriangle(const Eigen::Vector3d& p, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                       const Eigen::Vector3d& c) {
  const Eigen::Vector3d n = (b - a).cross(c - a);
  const double n2 = n.dot(n);
  if (n2 > 0) {
    const Eigen::Vector3d q = p - n * (n.dot(p - a) / n2);
    const double s0 = (b - a).cross(q - a).dot(n), s1 = (c - b).cross(q - b).dot(n),
                 s2 = (a - c).cross(q - c).dot(n);
    if (s0 >= 0 && s1 >= 0 && s2 >= 0) return std::abs(n.dot(p - a)) / std::sqrt(n2);
  }
  return std::min(segment(p, a, b), std::min(segment(p, b, c), segment(p, c, a)));
}

class Grid {
 public:
  explicit Grid(const Mesh& mesh) : mesh_(mesh) {
    double edge_sum = 0;
    for (const auto& t : mesh.triangles) {
      edge_sum += (mesh.vertices_s[t[0]] - mesh.vertices_s[t[1]]).cast<double>().norm();
    }
    cell_ = std::max(1e-3, 2 * edge_sum / std::max<std::size_t>(1, mesh.triangles.size()));
    for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
      Eigen::Vector3d lo = at(i, 0), hi = lo;
      for (int k = 1; k < 3; ++k) {
        lo = lo.cwiseMin(at(i, k));
        hi = hi.cwiseMax(at(i, k));
      }
      const Eigen::Vector3i l = cellOf(lo), h = cellOf(hi);
      for (int x = l.x(); x <= h.x(); ++x)
        for (int y = l.y(); y <= h.y(); ++y)
          for (int z = l.z(); z <= h.z(); ++z) cells_[key(x, y, z)].push_back(i);
      if (i == 0) {
        lo_ = l;
        hi_ = h;
      }
      lo_ = lo_.cwiseMin(l);
      hi_ = hi_.cwiseMax(h);
    }
  }

  // Exact distance from p to the nearest triangle when it is over
  // `enough`; else some value at most `enough` (the search stops at the
  // first triangle that near: a sample that close cannot raise a maximum).
  double distance(const Eigen::Vector3d& p, double enough = -1) const {
    if (cells_.empty()) return std::numeric_limits<double>::infinity();
    const Eigen::Vector3i c = cellOf(p);
    // Beyond this ring every cell of the grid has been seen.
    const int last =
        std::max({std::abs(c.x() - lo_.x()), std::abs(c.x() - hi_.x()), std::abs(c.y() - lo_.y()),
                  std::abs(c.y() - hi_.y()), std::abs(c.z() - lo_.z()), std::abs(c.z() - hi_.z())});
    double best = std::numeric_limits<double>::infinity();
    for (int r = 0; r <= last; ++r) {
      for (int x = c.x() - r; x <= c.x() + r; ++x)
        for (int y = c.y() - r; y <= c.y() + r; ++y)
          for (int z = c.z() - r; z <= c.z() + r; ++z) {
            if (std::max({std::abs(x - c.x()), std::abs(y - c.y()), std::abs(z - c.z())}) != r)
              continue;  // the shell only
            const auto it = cells_.find(key(x, y, z));
            if (it == cells_.end()) continue;
            for (const auto i : it->second) {
              best = std::min(best, pointToTriangle(p, at(i, 0), at(i, 1), at(i, 2)));
              if (best <= enough) return best;
            }
          }
      // Every cell outside the cube of rings 0..r is at least r * cell_ away.
      if (best <= r * cell_) break;
    }
    return best;
  }

 private:
  Eigen::Vector3d at(std::size_t t, int k) const {
    return mesh_.vertices_s[mesh_.triangles[t][static_cast<std::size_t>(k)]].cast<double>();
  }
  Eigen::Vector3i cellOf(const Eigen::Vector3d& p) const {
    return {static_cast<int>(std::floor(p.x() / cell_)),
            static_cast<int>(std::floor(p.y() / cell_)),
            static_cast<int>(std::floor(p.z() / cell_))};
  }
  static std::int64_t key(int x, int y, int z) {
    return (static_cast<std::int64_t>(x & 0x1FFFFF) << 42) |
           (static_cast<std::int64_t>(y & 0x1FFFFF) << 21) |
           static_cast<std::int64_t>(z & 0x1FFFFF);
  }

  const Mesh& mesh_;
  double cell_ = 1;
  std::unordered_map<std::int64_t, std::vector<std::size_t>> cells_;
  Eigen::Vector3i lo_{0, 0, 0}, hi_{0, 0, 0};
};

}  // namespace

SurfaceSampling sampleSurfaceDistance(const Mesh& final_mesh, const Mesh& reference,
                                      double spacing_m, double over_m) {
  SurfaceSampling out;
  const Grid grid(reference);
  for (std::size_t t = 0; t < final_mesh.triangles.size(); ++t) {
    const auto& tri = final_mesh.triangles[t];
    const Eigen::Vector3d a = final_mesh.vertices_s[tri[0]].cast<double>(),
                          b = final_mesh.vertices_s[tri[1]].cast<double>(),
                          c = final_mesh.vertices_s[tri[2]].cast<double>();
    const double longest = std::max({(a - b).norm(), (b - c).norm(), (c - a).norm()});
    const int n = std::max(1, static_cast<int>(std::ceil(longest / spacing_m)));
    for (int i = 0; i <= n; ++i) {
      for (int j = 0; i + j <= n; ++j) {
        const double u = static_cast<double>(i) / n, v = static_cast<double>(j) / n;
        const Eigen::Vector3d p = a + u * (b - a) + v * (c - a);
        const double d = grid.distance(p, std::min(out.max_m, over_m));
        ++out.samples;
        if (d > over_m) ++out.over;
        if (d > out.max_m) {
          out.max_m = d;
          out.worst = p;
          out.worst_triangle = t;
        }
      }
    }
  }
  return out;
}

}  // namespace ta::testing
