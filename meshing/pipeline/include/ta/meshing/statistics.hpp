#pragma once
// Pipeline stage 5: the scan statistics of DESIGN.md's table, computed in the
// site frame W (the mesh is in S and mapped by T_WS), after Rekleitis et al.
// (2007), Section 5, with the additions DESIGN.md lists.
//
// Slope of a triangle: the angle between its unit normal and +z, folded into
// [0, 90] degrees (acos |n_z|), so the roof of a tunnel counts as flat.

#include <cstdint>
#include <vector>

#include "ta/core/mesh.hpp"
#include "ta/core/pose.hpp"
#include "ta/core/result.hpp"
#include "ta/core/scan.hpp"

namespace ta::meshing {

struct SlopeHistogram {
  double bin_deg = 5.0;               // bins [k * bin_deg, (k + 1) * bin_deg) over [0, 90]
  std::vector<std::uint32_t> counts;  // triangles per bin
  std::vector<double> area_fraction;  // share of the total 3D area per bin

  bool operator==(const SlopeHistogram&) const = default;
};

struct StatisticsParams {
  double slope_bin_deg = 5.0;              // must divide 90 into whole bins
  std::size_t effective_range_drop = 100;  // farthest points dropped for effective_range_m
};

Status validateStatisticsParams(const StatisticsParams& params,
                                const std::string& where = "statistics");

struct ScanStatistics {
  double effective_range_m = 0;  // depth of field
  double total_area_m2 = 0;
  double projected_area_m2 = 0;
  // Share of the viewable sector the mesh covers seen from above, x100
  // (sectorCoveragePct): the sector of radius effective_range_m, and of the
  // sensor's max_range_m. At most 100 by construction.
  double coverage_pct = 0;
  double coverage_max_range_pct = 0;
  double perimeter_m = 0;      // boundary edges: outer boundary plus holes and shadows
  double max_elevation_m = 0;  // highest vertex z above the rover's ground
  double relief_m = 0;         // highest minus lowest vertex z
  double mean_slope_deg = 0;   // count-weighted over triangles
  double slope_std_deg = 0;
  double mean_slope_area_deg = 0;  // area-weighted
  double slope_std_area_deg = 0;
  SlopeHistogram slope_histogram;       // of the final mesh
  SlopeHistogram slope_histogram_full;  // of the full-resolution mesh

  bool operator==(const ScanStatistics&) const = default;
};

// coverage_pct's definition: the area of the union of the xy projections
// (in W) of the mesh's triangles inside the viewable sector, over the
// sector's area, x100. The viewable sector lies on the xy plane of W: apex
// at the sensor, centred on the sensor's forward axis (x of S) projected on
// that plane, opening hfov_deg (a full disc from 360 on), radius range_m;
// its area is (hfov in rad / 2) range_m^2. A union, so ground seen twice
// (an overhang over its floor, folds) counts once, and only inside the
// sector, so the figure is never above 100 — by construction, not by a
// clamp. Both areas are measured on the same kCoverageLines lines across
// the sector (each line's covered length is exact; the areas are their sums
// times the spacing, at most 2 range_m / kCoverageLines), so the covered
// measure never exceeds the sector's. A triangle covers the lines from its
// lowest corner's v up to, not including, its highest's, so a line through
// a row of corners counts the triangles above it once. 0 when range_m or
// hfov_deg is not positive or the mesh is empty. Cost: linear in the
// triangles, plus per line the edges it crosses that are not shared by a
// triangle on each side (boundaries, holes, folds, overhangs).
inline constexpr int kCoverageLines = 4096;
double sectorCoveragePct(const Mesh& mesh_s, const Pose& T_WS, double hfov_deg, double range_m);

// Statistics of `final_mesh`, and the full-resolution slope histogram of
// `full_mesh`, both in S, seen from T_WS with `sensor`'s field of view, mast
// height and max range. effective_range_m drops the effective_range_drop
// farthest vertices of the full-resolution mesh (the retained points), then
// takes the largest sensor-to-point distance (0 if none remain). The
// full-resolution histogram runs on `threads` threads (clamped to [1, 256]);
// the statistics are the same for any count.
ScanStatistics computeStatistics(const Mesh& final_mesh, const Mesh& full_mesh, const Pose& T_WS,
                                 const SensorInfo& sensor, const StatisticsParams& params,
                                 unsigned threads = 1);

// The statistics of a stored submap: those of `stored_mesh_s` (the mesh as
// the atlas decodes it, in S) seen from T_WS, with the two figures that come
// from the full-resolution mesh, which the atlas does not keep, given:
// effective_range_m (a distance from the sensor, the same at every pose;
// coverage_pct follows it) and the full-resolution slope histogram. Every
// writer of a submap's statistics (ingest, pose edit, compaction, the
// recompute on open) calls this on the mesh it stores, so the same mesh at
// the same pose always gives the same bits.
ScanStatistics storedMeshStatistics(const Mesh& stored_mesh_s, const Pose& T_WS,
                                    const SensorInfo& sensor, const StatisticsParams& params,
                                    double effective_range_m,
                                    const SlopeHistogram& slope_histogram_full);

}  // namespace ta::meshing
