#include "ta/meshing/shadow.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include <Eigen/Core>
#include <Eigen/Geometry>

#include "large_vector.hpp"

namespace ta {
namespace {

// The angle subtended by a chord of the unit sphere. Below 0.05 rad the
// series is exact to 3e-8 relative and saves an asin per triangle.
double angleOfChord(double chord) {
  if (chord < 0.05) return chord * (1.0 + chord * chord / 24.0);
  return 2.0 * std::asin(std::min(1.0, 0.5 * chord));
}

}  // namespace

Status validateShadowParams(const ShadowParams& params, const std::string& where) {
  if (!std::isfinite(params.max_range_jump) || params.max_range_jump <= 0) {
    return Error::invalid(where + ".max_range_jump", "must be a finite number > 0");
  }
  if (!std::isfinite(params.max_incidence_deg) || params.max_incidence_deg <= 0 || params.max_incidence_deg > 90) {
    return Error::invalid(where + ".max_incidence_deg", "must be within (0, 90] degrees");
  }
  if (!std::isfinite(params.max_edge_factor) || params.max_edge_factor < 1) {
    return Error::invalid(where + ".max_edge_factor", "must be a finite number >= 1");
  }
  return {};
}

ShadowReport removeShadowTriangles(Mesh& mesh, const ShadowParams& params, std::vector<std::uint32_t>* kept_index) {
  ShadowReport report;
  report.triangles_before = mesh.triangles.size();
  const std::size_t n = mesh.vertices_s.size();

  // Unit directions and ranges once per vertex; the filters only need chords
  // between directions, which stay seamless across azimuth +-pi.
  LargeVector<Eigen::Vector3d> dir(n);
  LargeVector<double> range(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d p = mesh.vertices_s[i].cast<double>();
    range[i] = p.norm();
    dir[i] = range[i] > 0 ? Eigen::Vector3d(p / range[i]) : Eigen::Vector3d::Zero();
  }

  // The typical angular spacing: the median over vertices of the shortest
  // incident edge. A Delaunay mesh holds every vertex's nearest neighbour,
  // so this is the nearest-neighbour distance without a search structure.
  constexpr double kInf = std::numeric_limits<double>::infinity();
  LargeVector<double> nearest2(n, kInf);
  for (const Triangle& t : mesh.triangles) {
    for (int e = 0; e < 3; ++e) {
      const std::uint32_t a = t[e], b = t[(e + 1) % 3];
      const double d2 = (dir[a] - dir[b]).squaredNorm();
      nearest2[a] = std::min(nearest2[a], d2);
      nearest2[b] = std::min(nearest2[b], d2);
    }
  }
  nearest2.erase(std::remove(nearest2.begin(), nearest2.end(), kInf), nearest2.end());
  if (!nearest2.empty()) {
    const auto mid = nearest2.begin() + static_cast<std::ptrdiff_t>(nearest2.size() / 2);
    std::nth_element(nearest2.begin(), mid, nearest2.end());
    report.angular_spacing_rad = angleOfChord(std::sqrt(*mid));
  }

  const double cos_max_incidence = std::cos(params.max_incidence_deg * std::numbers::pi / 180.0);
  // Zero spacing (all edges degenerate) would remove everything; then the
  // size filter has nothing to measure against and stays off.
  const double max_edge_rad =
      report.angular_spacing_rad > 0 ? params.max_edge_factor * report.angular_spacing_rad : kInf;

  std::size_t kept = 0;
  for (const Triangle& t : mesh.triangles) {
    const std::uint32_t a = t[0], b = t[1], c = t[2];
    const double longest2 =
        std::max({(dir[a] - dir[b]).squaredNorm(), (dir[b] - dir[c]).squaredNorm(), (dir[c] - dir[a]).squaredNorm()});
    const double theta = angleOfChord(std::sqrt(longest2));
    const double r_min = std::min({range[a], range[b], range[c]});
    const double r_max = std::max({range[a], range[b], range[c]});
    // Written without a division so a zero-size triangle (theta = 0) with
    // any range spread counts as a jump.
    if (r_max - r_min > params.max_range_jump * r_min * theta) {
      ++report.removed_range_jump;
      continue;
    }
    const Eigen::Vector3d pa = mesh.vertices_s[a].cast<double>();
    const Eigen::Vector3d pb = mesh.vertices_s[b].cast<double>();
    const Eigen::Vector3d pc = mesh.vertices_s[c].cast<double>();
    const Eigen::Vector3d normal = (pb - pa).cross(pc - pa);
    const Eigen::Vector3d centroid = (pa + pb + pc) / 3.0;
    const double scale = normal.norm() * centroid.norm();
    // A degenerate triangle has no normal: it is seen edge-on by definition.
    if (!(scale > 0) || std::abs(normal.dot(centroid)) < cos_max_incidence * scale) {
      ++report.removed_incidence;
      continue;
    }
    if (theta > max_edge_rad) {
      ++report.removed_size;
      continue;
    }
    mesh.triangles[kept++] = t;
  }
  mesh.triangles.resize(kept);
  report.triangles_after = kept;

  std::vector<std::uint32_t> old_index = compactVertices(mesh);
  report.vertices_dropped = n - old_index.size();
  if (kept_index) *kept_index = std::move(old_index);
  return report;
}

}  // namespace ta
