#pragma once
// Pipeline stages 1 and 2: crop a scan and triangulate it in the sensor's
// angular space (mesh.hpp), as the follow-up to the source work did
// (Gingras et al. 2010), so a true 3D overhang such as a tunnel comes out as
// a tube, not a curtain.

#include <cstdint>
#include <vector>

#include "ta/core/mesh.hpp"
#include "ta/core/result.hpp"
#include "ta/core/scan.hpp"

namespace ta::meshing {

struct CropParams {
  double max_range_m = 50.0;  // points farther than this are dropped
  // Points whose directions are closer than this (radians) are one point in
  // angular space: the first in input order is kept, the others merged away.
  double duplicate_angle_rad = 1e-6;
};

// Checks ranges; errors name the field under `where`.
Status validateCropParams(const CropParams& params, const std::string& where = "crop");

struct TriangulationReport {
  std::size_t input_points = 0;
  std::size_t dropped_non_finite = 0;    // NaN or infinite coordinate
  std::size_t dropped_zero_range = 0;    // at the sensor origin (< 1 mm)
  std::size_t dropped_beyond_range = 0;  // range > max_range_m
  std::size_t merged_duplicates = 0;     // same direction as an earlier point
  std::size_t vertices = 0;              // points that became mesh vertices
  std::size_t triangles = 0;
  bool full_circle = false;  // the azimuths wrap around (360 deg pan)
};

// Whether a scan leaves anything to triangulate, checked before it is
// accepted (PUT /v1/scans) without triangulating it: after the crop of
// `params` (NaN, zero range and points beyond max_range_m dropped, which is
// the crop's job and no reason to refuse) at least 3 points remain, and
// their directions (azimuth, elevation), duplicates merged, are not all on
// one line, nor all in one plane through the sensor (a great circle, whose
// triangles the triangulation leaves out as flat), each within
// duplicate_angle_rad. Linear in the points (a sort only when they are
// nearly on one line). Errors: kUnprocessable ("points") naming the reason
// and the crop's counts; kInvalid for params out of range.
Status checkTriangulable(const PointCloud& cloud, const CropParams& params);

// Crops `cloud` and returns the Delaunay triangulation of the kept points in
// (azimuth, elevation). Vertex i of the mesh is input point source_index[i].
// A scan whose azimuths cover the full circle (largest azimuth gap below
// 30 deg) is meshed with no seam: triangles cross azimuth +-pi like any other.
// Left out: hull slivers along a border row that, seen from the sensor,
// cover no solid angle or fold back (no winding of theirs would face it),
// and near the seam of a 360 deg scan triangles with a circumradius over
// about 5 deg (sky, big shadows: what the shadow filter removes anyway).
// Errors ("crop" / "triangulate"): fewer than 3 usable points, all usable
// points collinear in angular space, invalid params ("threads" outside
// [1, 256]).
//
// `threads`: a large scan is triangulated in elevation bands on up to that
// many threads. The result (mesh, source_index, report) is the same for
// every thread count: the bands' triangles are proven to be exactly the
// whole scan's Delaunay triangles, or it is triangulated in one piece.
struct Triangulation {
  Mesh mesh;
  std::vector<std::uint32_t> source_index;
  TriangulationReport report;
};
Result<Triangulation> triangulateScan(const PointCloud& cloud, const CropParams& params,
                                      unsigned threads = 1);

}  // namespace ta::meshing
