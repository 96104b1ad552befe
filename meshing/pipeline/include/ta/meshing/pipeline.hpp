#pragma once
// The meshing pipeline, one scan in, one submap mesh out (DESIGN.md, "The
// pipeline, one scan"): crop -> angular Delaunay -> shadow filter ->
// error-bounded decimation -> statistics. Pure: no I/O, no global state.

#include <string>
#include <vector>

#include "ta/core/mesh.hpp"
#include "ta/core/result.hpp"
#include "ta/core/scan.hpp"
#include "ta/meshing/decimate.hpp"
#include "ta/meshing/shadow.hpp"
#include "ta/meshing/statistics.hpp"
#include "ta/meshing/triangulate.hpp"

namespace ta::meshing {

struct MeshingParams {
  // crop.max_range_m is taken from the scan's sensor info when that is
  // smaller; duplicate_angle_rad from here.
  CropParams crop;
  ShadowParams shadow;
  DecimationParams decimation;
  StatisticsParams statistics;
  // Threads for the stages that split their work (triangulation, shadow
  // filter, decimation, statistics), [1, 256]; the mesh and statistics are
  // the same for any count. meshScan gives the decimation this many,
  // whatever decimation.threads holds. 1 by default: the server and `atlas
  // ingest` mesh several scans at once already.
  unsigned threads = 1;
  // Prove direction (b) after decimation (surface_proof.hpp), fill the
  // report's surface_error_* fields and enforce it: where a final triangle
  // is not proven within the bound, the reference vertices under it are
  // kept and the decimation runs again (at most kMaxSurfaceRepairs times,
  // then the full-resolution mesh, which holds it trivially, is the
  // result); a scan never fails for the bound. On by default: it is the
  // promise (DESIGN.md, "Decimation semantics"); off (`--no-prove-surface`)
  // gives the points-only decimation, at a half to a third of the time.
  bool prove_surface = true;
  // With prove_surface: rounds of refinement of the proof's figure toward
  // the largest distance attained (SurfaceProofParams::refine_rounds). The
  // mesh is the same for any count; 0 reports the bound as proven (the
  // largest proven bound is about max_error_m, the attained value far
  // under it); 8 brings the two within 0.5 mm on 31k-point scans, for a
  // fifth to two thirds more meshing time (docs/BENCHMARKS.md).
  int surface_refine_rounds = 0;
};

// Decimations after the first that the repair of direction (b) may run.
inline constexpr int kMaxSurfaceRepairs = 6;

// Checks every part; errors name the field ("decimation.max_error_m",
// "threads").
Status validateMeshingParams(const MeshingParams& params);

struct StageTiming {
  std::string stage;  // "triangulate", "shadow", "decimate", "statistics"
  double seconds = 0;
};

struct MeshingReport {
  TriangulationReport triangulation;
  ShadowReport shadow;
  DecimationReport decimation;
  std::vector<StageTiming> stages;
  double total_seconds = 0;
};

// Both meshes carry the scan's intensity at their vertices when it had one
// (Mesh::intensity); it changes nothing of the geometry.
struct MeshedScan {
  Mesh mesh;             // the final mesh, in S
  Mesh full_resolution;  // after the shadow filter, before decimation, in S
  ScanStatistics statistics;
  MeshingReport report;
};

// Runs the pipeline on a scan (points in S, meta.T_WS, meta.sensor).
// Errors name the stage: "crop"/"triangulate" (too few or collinear points),
// "shadow" (nothing left after the filter), "decimate", or the params field.
Result<MeshedScan> meshScan(const Scan& scan, const MeshingParams& params);

}  // namespace ta::meshing
