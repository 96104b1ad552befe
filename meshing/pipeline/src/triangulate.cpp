#include "ta/meshing/triangulate.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <exception>
#include <new>
#include <string>
#include <utility>
#include <vector>

#include "triangulate_detail.hpp"
#include "triangulate_steps.hpp"

// triangulateScan is a pipeline of the steps in triangulate_steps.hpp:
// crop -> seam -> (collinear?) -> Delaunay in angular space (merging
// duplicates and again, if it shows any) -> canonical order -> vertices ->
// flat filter -> drop the points left with no triangle.

namespace ta::meshing {
namespace {

// The lower bound keeps mergeDuplicates' cell indices within 32 bits.
constexpr double kMinDuplicateAngleRad = 1e-8;
constexpr double kMaxDuplicateAngleRad = 1e-2;

// The arguments' ranges, beyond validateCropParams'.
Status validateArguments(const PointCloud& cloud, const CropParams& params, unsigned threads,
                         std::size_t force_parts) {
  TA_RETURN_IF_ERROR(validateCropParams(params));
  if (threads < 1 || threads > 256) return Error::invalid("threads", "must be within [1, 256]");
  if (force_parts > 64) return Error::invalid("parts", "must be within [0, 64]");
  if (cloud.size() >= detail::kCopyBit) {
    return Error::tooLarge("crop",
                           "more than 2^31 - 1 points (" + std::to_string(cloud.size()) + ")");
  }
  return {};
}

// The error for a scan left with fewer than 3 points.
Error tooFewPoints(const TriangulationReport& report, const CropParams& params) {
  return Error::invalid(
      "crop", "fewer than 3 usable points: " + detail::cropSummary(report, params.max_range_m));
}

// The error for `count` points on one line in angular space.
Error collinearPoints(std::size_t count) {
  return Error::invalid("triangulate", "all " + std::to_string(count) +
                                           " usable points are collinear in angular space "
                                           "(azimuth, elevation): there is no surface to "
                                           "triangulate");
}

// Whether the directions of the kept points `source` all lie within tol_rad
// of one plane through the sensor (a great circle): every triangle of theirs
// is then flat as seen from the sensor, so none would be kept. The plane is
// the one through the first direction and the direction most across it.
bool onOneGreatCircle(const PointCloud& cloud, const std::vector<std::uint32_t>& source,
                      double tol_rad) {
  const auto direction = [&](std::uint32_t i) {
    return Eigen::Vector3d(cloud.points_s[i].cast<double>()).normalized();
  };
  const Eigen::Vector3d a = direction(source[0]);
  Eigen::Vector3d normal = Eigen::Vector3d::Zero();
  for (const std::uint32_t i : source) {
    const Eigen::Vector3d n = a.cross(direction(i));
    if (n.squaredNorm() > normal.squaredNorm()) normal = n;
  }
  if (normal.norm() < tol_rad) return false;  // one direction: the line test's case
  normal.normalize();
  for (const std::uint32_t i : source) {
    if (std::abs(normal.dot(direction(i))) >= tol_rad) return false;
  }
  return true;
}

// The error for `count` points whose directions lie on one great circle.
Error greatCirclePoints(std::size_t count) {
  return Error::unprocessable("points", "the directions of all " + std::to_string(count) +
                                            " usable points lie in one plane through the sensor "
                                            "(a great circle): no triangle would face it");
}

// The Delaunay triangulation into `angular`. Most scans hold no duplicates:
// look for them in the triangulation, and only when it shows some, merge
// (a sort, counted in `report`) and triangulate again. May throw what CGAL
// throws.
Status triangulateMergingDuplicates(detail::AngularPoints& pts, const CropParams& params,
                                    detail::AngularOptions options, TriangulationReport& report,
                                    detail::AngularTriangles& angular) {
  using detail::Outcome;
  Outcome outcome = detail::triangulateAngular(pts, options, angular);
  if (outcome == Outcome::kDuplicates) {
    report.merged_duplicates += detail::mergeDuplicates(pts, params.duplicate_angle_rad);
    if (pts.size() < 3) return tooFewPoints(report, params);
    if (detail::nearlyCollinear(pts, params.duplicate_angle_rad)) {
      return collinearPoints(pts.size());
    }
    // Merged points lie at least the tolerance apart (a pair right at it
    // would trip the short-edge test), so only coincidence is checked.
    options.short_edge_rad = 0.0;
    outcome = detail::triangulateAngular(pts, options, angular);
    if (outcome == Outcome::kDuplicates) {
      return Error::internal("triangulate", "coincident points survived duplicate merging");
    }
  }
  if (outcome == Outcome::kCollinear) return collinearPoints(pts.size());
  return {};
}

// A point can lose all its triangles (a flat sliver, or near the seam of a
// 360 deg scan, see kSeamBandRad in triangulate_seam.cpp); such points are
// not vertices.
void dropUnusedVertices(Triangulation& out) {
  std::vector<char> used(out.mesh.vertices_s.size(), 0);
  for (const auto& t : out.mesh.triangles) used[t[0]] = used[t[1]] = used[t[2]] = 1;
  if (std::find(used.begin(), used.end(), 0) == used.end()) return;
  const std::vector<std::uint32_t> old = compactVertices(out.mesh);
  std::vector<std::uint32_t> source(old.size());
  for (std::size_t k = 0; k < old.size(); ++k) source[k] = out.source_index[old[k]];
  out.source_index = std::move(source);
}

// The mesh of the triangulated points: the pieces in canonical order, the
// vertices gathered, the flat triangles and then the unused vertices
// dropped. Takes the points' buffers.
void finishMesh(const PointCloud& cloud, unsigned threads, detail::AngularPoints& pts,
                std::vector<std::vector<Triangle>>& pieces, Triangulation& out) {
  std::vector<Triangle> triangles;
  // The azimuths are not read after the triangulation: their buffer takes
  // the squared norms.
  std::vector<double> norm2 = std::move(pts.azimuth_rad);
  if (threads == 1 && pieces.size() == 1) {
    triangles = std::move(pieces[0]);
    detail::sortCanonically(triangles, pts.size());
    detail::gatherVertices(cloud.points_s, pts.source, threads, out.mesh.vertices_s, norm2);
    detail::dropFlatTriangles(out.mesh.vertices_s, norm2, triangles);
  } else {
    detail::sortCanonicallyParallel(pieces, pts.size(), threads, triangles);
    detail::gatherVertices(cloud.points_s, pts.source, threads, out.mesh.vertices_s, norm2);
    detail::dropFlatTrianglesParallel(out.mesh.vertices_s, norm2, triangles, threads);
  }
  std::vector<double>().swap(norm2);
  out.mesh.triangles = std::move(triangles);
  out.source_index = std::move(pts.source);
  dropUnusedVertices(out);
}

}  // namespace

Status validateCropParams(const CropParams& params, const std::string& where) {
  if (!std::isfinite(params.max_range_m) || params.max_range_m <= detail::kZeroRangeM ||
      params.max_range_m > 1e6) {
    return Error::invalid(where + ".max_range_m", "must be within (0.001, 1e6] m");
  }
  if (!std::isfinite(params.duplicate_angle_rad) ||
      params.duplicate_angle_rad < kMinDuplicateAngleRad ||
      params.duplicate_angle_rad > kMaxDuplicateAngleRad) {
    return Error::invalid(where + ".duplicate_angle_rad", "must be within [1e-8, 0.01] rad");
  }
  return {};
}

Status checkTriangulable(const PointCloud& cloud, const CropParams& params) {
  TA_RETURN_IF_ERROR(validateCropParams(params));
  TriangulationReport report;
  report.input_points = cloud.size();
  detail::AngularPoints pts = detail::cropScan(cloud, params, 1, report);
  auto refuse = [&](const Error& e) { return Error::unprocessable("points", e.detail); };
  if (pts.size() < 3) return refuse(tooFewPoints(report, params));
  detail::placeSeam(pts.azimuth_rad);
  // As triangulateScanInParts decides it: within the duplicate tolerance of
  // a line is a line.
  if (!detail::nearlyCollinear(pts, params.duplicate_angle_rad)) {
    if (onOneGreatCircle(cloud, pts.source, params.duplicate_angle_rad))
      return greatCirclePoints(pts.size());
    return {};
  }
  report.merged_duplicates += detail::mergeDuplicates(pts, params.duplicate_angle_rad);
  if (pts.size() < 3) return refuse(tooFewPoints(report, params));
  return refuse(collinearPoints(pts.size()));
}

Result<Triangulation> triangulateScan(const PointCloud& cloud, const CropParams& params,
                                      unsigned threads) {
  return detail::triangulateScanInParts(cloud, params, threads, 0);
}

namespace detail {

Result<Triangulation> triangulateScanInParts(const PointCloud& cloud, const CropParams& params,
                                             unsigned threads, std::size_t force_parts,
                                             std::size_t* parts_used) {
  TA_RETURN_IF_ERROR(validateArguments(cloud, params, threads, force_parts));
  Triangulation out;
  TriangulationReport& report = out.report;
  report.input_points = cloud.size();

  AngularPoints pts = cropScan(cloud, params, threads, report);
  if (pts.size() < 3) return tooFewPoints(report, params);
  report.full_circle = placeSeam(pts.azimuth_rad);

  // Points spread less than the duplicate tolerance across a line are a
  // line: what they enclose is rounding, not a surface.
  if (nearlyCollinear(pts, params.duplicate_angle_rad)) {
    report.merged_duplicates += mergeDuplicates(pts, params.duplicate_angle_rad);
    if (pts.size() < 3) return tooFewPoints(report, params);
    return collinearPoints(pts.size());
  }

  std::size_t usable = pts.size();
  AngularTriangles angular;
  try {
    // The margin covers the azimuth rounding, so no duplicate pair is missed.
    const AngularOptions options{
        report.full_circle, params.duplicate_angle_rad + 4 * kAzimuthQuantum, threads, force_parts};
    TA_RETURN_IF_ERROR(triangulateMergingDuplicates(pts, params, options, report, angular));
    usable = pts.size();
    finishMesh(cloud, threads, pts, angular.pieces, out);
  } catch (const std::bad_alloc&) {
    return Error::tooLarge("triangulate",
                           "out of memory for " + std::to_string(pts.size()) + " points");
  } catch (const std::exception& e) {
    return Error::internal("triangulate", std::string("CGAL failed: ") + e.what());
  }
  report.vertices = out.mesh.vertices_s.size();
  report.triangles = out.mesh.triangles.size();
  if (parts_used) *parts_used = angular.parts;
  if (report.triangles == 0) {
    return Error::invalid("triangulate",
                          "no triangle faces the sensor: the directions of the " +
                              std::to_string(usable) +
                              " usable points lie in one plane through it (a great circle), or "
                              "are too sparse");
  }
  return out;
}

}  // namespace detail

}  // namespace ta::meshing
