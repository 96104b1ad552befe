#pragma once
// Pipeline stage 4: error-bounded decimation (DESIGN.md, "Decimation
// semantics"). Vertices are removed by half-edge collapses, cheapest first,
// toward target_ratio; a collapse is taken only if every input point of the
// mesh as given (the full-resolution vertices) stays within the bound of the
// triangle it projects into in the sensor's angular space, and boundary and
// hole edges stay within the bound of the boundary they replace. Vertices
// keep their input positions (no new points are made), so the final mesh is
// a subset of the input points, re-triangulated.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "ta/core/mesh.hpp"
#include "ta/core/result.hpp"

namespace ta::meshing {

struct DecimationParams {
  double target_ratio = 0.90;  // fraction of the vertices to remove, [0, 1)
  double max_error_m = 0.015;  // the guarantee: input points to final mesh
  // Part of max_error_m kept back for a later stage that moves vertices
  // (Draco quantization); decimation works to max_error_m - reserved_error_m.
  double reserved_error_m = 0.0;
  // Worker threads for the strip pass, [1, 256]. The output is the same for
  // any count. 1 by default: the server meshes several scans at once already.
  unsigned threads = 1;
  // The collapse loop's check for direction (b) of the bound: a removed
  // point must lie within the bound of the new triangle its direction from
  // S's origin passes through, not only of a neighbour, and where a new
  // side crosses an edge of the input mesh the crossing must lie within the
  // bound of it. A triangle seen nearly edge-on that spans ground farther
  // along the rays then never forms, nor a side that cuts a ridge. Not a
  // proof (surface_proof.hpp is); it keeps the repair rare.
  bool surface_check = false;
  // With surface_check, no new triangle is seen at more than this incidence
  // (the angle between its normal and the ray to its centroid): meshScan
  // sets the shadow filter's, which the full-resolution mesh already meets.
  double surface_check_incidence_deg = 89.7;
};

// Checks ranges; errors name the field under `where`.
Status validateDecimationParams(const DecimationParams& params,
                                const std::string& where = "decimate");

struct DecimationReport {
  std::size_t vertices_before = 0;
  std::size_t vertices_after = 0;
  std::size_t triangles_before = 0;
  std::size_t triangles_after = 0;
  double achieved_ratio = 0;        // 1 - vertices_after / vertices_before
  double bound_m = 0;               // the bound decimation worked to
  double measured_max_error_m = 0;  // measureMaxError over every input vertex
  bool stopped_by_bound = false;    // the target was not reached: no collapse kept the bound
  // Direction (b), filled by meshScan after decimation when it proves it
  // (MeshingParams::prove_surface, surface_proof.hpp): the proven upper
  // bound of the distance from any point of the final surface to the
  // full-resolution one, and the largest distance found.
  double surface_error_proven_m = 0;
  double surface_error_attained_m = 0;
  std::size_t surface_triangles_unproven = 0;  // final triangles not proven within bound_m
  double surface_proof_seconds = 0;
  // The repair of direction (b): decimations run again with the vertices
  // under unproven triangles kept, and how many vertices were kept.
  int surface_repairs = 0;
  std::size_t surface_kept_vertices = 0;
};

// Decimates `mesh` (in S, wound as triangulateScan winds it) in place, on
// params.threads threads; the result is the same for any thread count (the
// work is cut into strips of consecutive vertices by the vertex count alone),
// and fastest for vertices in scan (raster) order.
// measured_max_error_m is computed independently of the collapse bookkeeping,
// exactly, over all input vertices (measureMaxError); the call fails with
// kInternal if it ever exceeds bound_m, so a returned report proves the bound.
// On any error `mesh` is left as it was.
Result<DecimationReport> decimate(Mesh& mesh, const DecimationParams& params);

// decimate on a copy of `input`, written to `output`, without making the
// copy: the way to keep the full-resolution mesh beside the decimated one.
// `output` is replaced (empty on error); `input` is not changed (unless it
// is `output`: then this is the in-place decimate).
Result<DecimationReport> decimate(const Mesh& input, Mesh& output, const DecimationParams& params);

// The same with the input vertices v where keep[v] != 0 kept: never removed
// nor collapsed onto, so every input triangle whose corners are all kept is
// in the output as it was (the repair of direction (b), meshScan). `keep` is
// empty (none kept) or holds one entry per input vertex; the target then
// counts the kept vertices among the ones to keep.
Result<DecimationReport> decimate(const Mesh& input, Mesh& output, const DecimationParams& params,
                                  const std::vector<std::uint8_t>& keep);

// A level of detail (DESIGN.md; the levels of issue 22): a checkpoint of the
// decimation continued past its own bound. The caller sets bound_m and
// target_ratio; decimate fills the rest.
struct DecimationLevel {
  double bound_m = 0;           // the bound this checkpoint was decimated to, > the decimation's
  double target_ratio = 0.999;  // of the input vertices, [0, 1)
  Mesh mesh;                    // in S, vertices at input positions
  // Counts against the input (vertices_before is the input's), bound_m,
  // achieved_ratio, stopped_by_bound, and measured_max_error_m: exact over
  // every input point, as for the decimation itself.
  DecimationReport report;
};

// The same, and then the levels: once the decimation has stopped (the mesh
// for `output`), its bound is raised to levels[0].bound_m and it continues
// toward levels[0].target_ratio, the mesh there is levels[0]'s, and so on:
// ONE continued decimation, each checkpoint starting from the one before
// with every input point (not the checkpoint's vertices) still the
// reference, so each level's measured_max_error_m is to the full input.
// `levels` ascend by bound_m, each over params' bound (kInvalid at
// "levels"). `output` is the same mesh as without levels. Levels are not
// proven for direction (b) here (pipeline.hpp does that).
Result<DecimationReport> decimate(const Mesh& input, Mesh& output, const DecimationParams& params,
                                  const std::vector<std::uint8_t>& keep,
                                  std::vector<DecimationLevel>& levels);

// The largest Euclidean distance from any of `points` to the nearest triangle
// of `mesh` (same frame), exact, with an AABB tree. 0 for no points;
// infinity for points and a mesh with no triangles.
double measureMaxError(const std::vector<Eigen::Vector3f>& points, const Mesh& mesh);

}  // namespace ta::meshing
