#include "ta/meshing/shadow.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <limits>
#include <numbers>
#include <vector>

#include "large_vector.hpp"
#include "parallel_chunks.hpp"

namespace ta::meshing {
namespace {

// Vertices or triangles a chunk, for the threads.
constexpr std::size_t kChunk = 1 << 14;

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
  if (!std::isfinite(params.max_incidence_deg) || params.max_incidence_deg <= 0 ||
      params.max_incidence_deg > 90) {
    return Error::invalid(where + ".max_incidence_deg", "must be within (0, 90] degrees");
  }
  if (!std::isfinite(params.max_edge_factor) || params.max_edge_factor < 1) {
    return Error::invalid(where + ".max_edge_factor", "must be a finite number >= 1");
  }
  return {};
}

ShadowReport removeShadowTriangles(Mesh& mesh, const ShadowParams& params,
                                   std::vector<std::uint32_t>* kept_index, unsigned threads) {
  ShadowReport report;
  report.triangles_before = mesh.triangles.size();
  const std::size_t n = mesh.vertices_s.size();
  const std::size_t triangle_count = mesh.triangles.size();
  threads = std::clamp(threads, 1u, 256u);

  // Unit directions and ranges once per vertex; the filters only need chords
  // between directions, which stay seamless across azimuth +-pi.
  LargeVector<Eigen::Vector3d> dir_all(n);
  LargeVector<double> range_all(n);
  forEachChunk(n, kChunk, threads, [&](std::size_t, std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const Eigen::Vector3d p = mesh.vertices_s[i].cast<double>();
      range_all[i] = p.norm();
      dir_all[i] = range_all[i] > 0 ? Eigen::Vector3d(p / range_all[i]) : Eigen::Vector3d::Zero();
    }
  });

  // One pass over the triangles does all that needs no spacing: each
  // triangle's angular size and its range-jump and incidence verdicts, and
  // the nearest-edge minima for the spacing from the same three chords.
  // The size verdict waits for the spacing, in the final pass; until then a
  // kept triangle's entry holds its angular size and a removed one's a
  // negative mark (sizes are >= 0 or NaN, which no filter removes).
  constexpr double kRangeJumpMark = -1.0, kIncidenceMark = -2.0;
  std::vector<double> theta_or_mark_all(triangle_count);

  // The typical angular spacing: the median over vertices of the shortest
  // incident edge. A Delaunay mesh holds every vertex's nearest neighbour,
  // so this is the nearest-neighbour distance without a search structure.
  // One array per thread, merged by min: exact, so any split gives the same.
  // Each vertex takes its two edges' chords in the order the edges come
  // (ab, bc, ca), and std::min(kept, new) ignores a NaN chord whatever the
  // order, so the minima are those of updating per edge.
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const std::size_t parts =
      std::min<std::size_t>(threads, std::max<std::size_t>(1, triangle_count / kChunk));
  std::vector<LargeVector<double>> nearest(parts);
  forEachChunk(triangle_count, std::max<std::size_t>(1, (triangle_count + parts - 1) / parts),
               threads, [&](std::size_t part, std::size_t begin, std::size_t end) {
                 nearest[part].assign(n, kInf);
                 // Raw pointers: through the vectors, every store below (a double
                 // may alias anything the compiler cannot rule out) reloaded their
                 // data pointers.
                 double* const nearest2 = nearest[part].data();
                 const Eigen::Vector3d* const dir = dir_all.data();
                 const double* const range = range_all.data();
                 const Eigen::Vector3f* const vertices_s = mesh.vertices_s.data();
                 const Triangle* const triangles = mesh.triangles.data();
                 double* const theta_or_mark = theta_or_mark_all.data();
                 const double max_range_jump = params.max_range_jump;
                 const double cos_max_incidence =
                     std::cos(params.max_incidence_deg * std::numbers::pi / 180.0);
                 for (std::size_t k = begin; k < end; ++k) {
                   const Triangle& t = triangles[k];
                   const std::uint32_t a = t[0], b = t[1], c = t[2];
                   // The ranges are read before the stores below, which could alias
                   // them (as they could the directions, all read by then).
                   const double range_a = range[a], range_b = range[b], range_c = range[c];
                   const double ab2 = (dir[a] - dir[b]).squaredNorm();
                   const double bc2 = (dir[b] - dir[c]).squaredNorm();
                   const double ca2 = (dir[c] - dir[a]).squaredNorm();
                   nearest2[a] = std::min(std::min(nearest2[a], ab2), ca2);
                   nearest2[b] = std::min(std::min(nearest2[b], ab2), bc2);
                   nearest2[c] = std::min(std::min(nearest2[c], bc2), ca2);

                   const double theta = angleOfChord(std::sqrt(std::max({ab2, bc2, ca2})));
                   const double r_min = std::min({range_a, range_b, range_c});
                   const double r_max = std::max({range_a, range_b, range_c});
                   // Written without a division so a zero-size triangle (theta = 0)
                   // with any range spread counts as a jump.
                   if (r_max - r_min > max_range_jump * r_min * theta) {
                     theta_or_mark[k] = kRangeJumpMark;
                     continue;
                   }
                   const Eigen::Vector3d pa = vertices_s[a].cast<double>();
                   const Eigen::Vector3d pb = vertices_s[b].cast<double>();
                   const Eigen::Vector3d pc = vertices_s[c].cast<double>();
                   const Eigen::Vector3d normal = (pb - pa).cross(pc - pa);
                   const Eigen::Vector3d centroid = (pa + pb + pc) / 3.0;
                   const double scale = normal.norm() * centroid.norm();
                   // A degenerate triangle has no normal: it is seen edge-on by
                   // definition.
                   if (!(scale > 0) || std::abs(normal.dot(centroid)) < cos_max_incidence * scale) {
                     theta_or_mark[k] = kIncidenceMark;
                     continue;
                   }
                   theta_or_mark[k] = theta;
                 }
               });
  LargeVector<Eigen::Vector3d>().swap(dir_all);
  LargeVector<double>().swap(range_all);
  LargeVector<double> nearest2 = parts > 0 ? std::move(nearest[0]) : LargeVector<double>();
  for (std::size_t part = 1; part < nearest.size(); ++part) {
    for (std::size_t v = 0; v < n; ++v) nearest2[v] = std::min(nearest2[v], nearest[part][v]);
    LargeVector<double>().swap(nearest[part]);
  }
  nearest2.erase(std::remove(nearest2.begin(), nearest2.end(), kInf), nearest2.end());
  if (!nearest2.empty()) {
    const auto mid = nearest2.begin() + static_cast<std::ptrdiff_t>(nearest2.size() / 2);
    std::nth_element(nearest2.begin(), mid, nearest2.end());
    report.angular_spacing_rad = angleOfChord(std::sqrt(*mid));
  }
  LargeVector<double>().swap(nearest2);

  // Zero spacing (all edges degenerate) would remove everything; then the
  // size filter has nothing to measure against and stays off.
  const double max_edge_rad =
      report.angular_spacing_rad > 0 ? params.max_edge_factor * report.angular_spacing_rad : kInf;

  // The kept triangles in order.
  std::size_t kept = 0;
  for (std::size_t k = 0; k < triangle_count; ++k) {
    const double theta = theta_or_mark_all[k];
    if (theta == kRangeJumpMark) {
      ++report.removed_range_jump;
    } else if (theta == kIncidenceMark) {
      ++report.removed_incidence;
    } else if (theta > max_edge_rad) {
      ++report.removed_size;
    } else {
      mesh.triangles[kept++] = mesh.triangles[k];
    }
  }
  std::vector<double>().swap(theta_or_mark_all);
  mesh.triangles.resize(kept);
  report.triangles_after = kept;

  std::vector<std::uint32_t> old_index = compactVertices(mesh);
  report.vertices_dropped = n - old_index.size();
  if (kept_index) *kept_index = std::move(old_index);
  return report;
}

}  // namespace ta::meshing
