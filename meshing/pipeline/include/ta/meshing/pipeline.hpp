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

class SurfaceReferenceIndex;  // surface_proof.hpp

// Levels of detail with a guaranteed error (issue 22): beside the mesh at
// decimation.max_error_m, coarser meshes at each of max_error_m, made as
// checkpoints of one continued decimation (decimate.hpp, DecimationLevel)
// against the full-resolution points, continued from the decimation that
// gave the mesh, and each proven for direction (b) against the
// full-resolution surface (when MeshingParams::prove_surface), triangle by
// triangle through the finer proven meshes first, far cheaper
// (MeshLevel::reference_error_m); a triangle none proves is split or left
// out, else the level is its finer mesh (MeshLevel::finer_copy).
struct LevelParams {
  // The levels' promises, metres, ascending, each over
  // decimation.max_error_m; empty (the default here): no levels. Storage's
  // ingest sets the atlas's own (kDefaultLevelMaxErrorsM unless changed).
  std::vector<double> max_error_m;
  double target_ratio = 0.999;  // of the input vertices, [0, 1)
  // Of each level's max_error_m, the share kept back for Draco's
  // quantization, [0, 0.5]: the level is decimated to (1 - share) of it.
  double reserved_share = 0;
};

// The share of a level's bound (its promise less the reserved share) its
// decimation works to; the proof holds it to the whole bound. Over coarse
// triangles the proof subdivides until the slack between what it finds and
// the bound covers a piece's size: decimating right up to the bound costs
// it several times more.
inline constexpr double kLevelDecimationShare = 0.8;

// The default levels' promises (LevelParams::max_error_m), metres.
inline constexpr double kDefaultLevelMaxErrorsM[] = {0.05, 0.20, 1.00};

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
  LevelParams levels;
};

// Whether a level of promise max_error_m can be made with `params` (its
// working bound over the decimation's, validateMeshingParams' rule), given
// the levels already there are below it.
bool levelFits(const MeshingParams& params, double max_error_m);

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

// Both meshes carry the scan's intensity and colour at their vertices when it had them
// (Mesh::intensity, Mesh::colour); they change nothing of the geometry.
// One level of detail of a meshed scan (LevelParams).
struct MeshLevel {
  double max_error_m = 0;  // its promise (LevelParams::max_error_m)
  Mesh mesh;               // in S
  // Against the full-resolution mesh: bound_m, what the decimation worked
  // to (a part of max_error_m less the reserved share, so that the proof,
  // held to all of that, has room); measured_max_error_m over every
  // retained point, exact; surface_error_proven_m proven to max_error_m
  // less the reserved share, and the repair's figures, as for the scan's
  // mesh.
  DecimationReport report;
  // 0: direction (b) proven against the full-resolution surface itself.
  // Else some of its triangles are proven against a finer mesh (the scan's,
  // or a finer level's) that is itself proven within at most this of it,
  // and surface_error_proven_m is the largest over its triangles of their
  // proof's figure plus the error of the mesh it was proven against (the
  // triangle inequality); surface_error_attained_m is then the largest
  // distance found to one of those meshes.
  double reference_error_m = 0;
  // Vertices of a finer mesh put back, each splitting a triangle that the
  // proof through that mesh did not prove cheaply (a triangle or two more
  // each than the checkpoint held); report's measured_max_error_m and
  // counts are then the split mesh's, measured again.
  std::size_t restored_vertices = 0;
  // Triangles left out: no proof through the finer meshes held them, no
  // split settled them, and every full-resolution point lies within the
  // level's proof bound without them (report's figures and counts are then
  // the mesh's without them, and its bound_m that proof bound).
  std::size_t dropped_triangles = 0;
  // Whether the level is the finer mesh's own (the level below, or the
  // scan's mesh), its figures and counts: where its own decimation could
  // not be proven through the finer meshes.
  bool finer_copy = false;
};

struct MeshedScan {
  Mesh mesh;             // the final mesh, in S
  Mesh full_resolution;  // after the shadow filter, before decimation, in S
  ScanStatistics statistics;
  MeshingReport report;
  std::vector<MeshLevel> levels;  // ascending by max_error_m, as asked (LevelParams)
};

// Runs the pipeline on a scan (points in S, meta.T_WS, meta.sensor), and
// makes the levels of params.levels (stage "levels" in the report).
// Errors name the stage: "crop"/"triangulate" (too few or collinear points),
// "shadow" (nothing left after the filter), "decimate", or the params field.
Result<MeshedScan> meshScan(const Scan& scan, const MeshingParams& params);

// Direction (b), proven and enforced on `mesh`, decimated from `reference`
// with `decimation` (report its DecimationReport), to proof_bound_m: where a
// triangle is not proven, the reference triangles under it are kept as they
// are (their vertices never removed) and the decimation runs again, until
// all are proven (at most kMaxSurfaceRepairs times, the last keeping every
// reference vertex); fills report's surface_error_* and repair fields. With
// `levels`, each decimation again continues into them (decimate.hpp). (The
// scan's mesh does not: a repair keeps every vertex of the mesh before it,
// which would keep them in its levels too; the first decimation's levels
// have their vertices among the repaired mesh's all the same.)
// `refine_rounds`: SurfaceProofParams::refine_rounds of the last proof;
// `index`: the reference's (surface_proof.hpp), made here if not yet.
// meshScan's step, and a mesh-only compaction's against the stored mesh.
Status enforceSurface(const Mesh& reference, Mesh& mesh, DecimationReport& report,
                      const DecimationParams& decimation, double proof_bound_m,
                      std::vector<DecimationLevel>* levels = nullptr, int refine_rounds = 0,
                      SurfaceReferenceIndex* index = nullptr);

}  // namespace ta::meshing
