#pragma once
// Direction (b) of the decimation bound (DESIGN.md, "Decimation semantics"):
// every point of the final surface, inside its triangles and on their edges,
// lies within the bound of the reference surface (the shadow-filtered
// full-resolution mesh). This proves an upper bound of that distance by
// subdivision and reports the largest distance it actually found.
//
// How (issue 18): each final triangle gets the reference triangles whose
// angular footprint (the directions of their points, seen from S's origin)
// meets its own footprint widened by a cover angle asin(cover / range): a
// subset of the reference surface, so a bound against it holds for the whole,
// and one that holds the nearest reference point of every point of the final
// triangle that lies within `cover` of the reference. The final triangle is
// cut into pieces (4-way, at edge midpoints); a piece's bound is the smaller
// of
//   - the min over candidates of its largest corner distance to that one
//     candidate (distance to a fixed triangle is convex: its maximum over a
//     piece is at a corner), and
//   - its largest corner distance to the candidate set plus its circumradius
//     (distance to a set is 1-Lipschitz);
// a piece is split until its bound is within the goal: the bound when no
// corner over it has been found, else the attained value plus tolerance_m,
// and never below the scan's largest probe distance plus tolerance_m (so the
// proven figure is tight to tolerance_m). A piece still open at max_depth (or
// past the triangle's piece budget) keeps its bound as the conservative value.
//
// Neither direction covers points the shadow filter dropped, nor floating
// triangles it kept: the reference is what the filter left.

#include <cstddef>
#include <cstdint>
#include <vector>

#include "ta/core/mesh.hpp"

namespace ta::meshing {

struct SurfaceProofParams {
  double bound_m = 0.015;  // triangles whose proven bound exceeds it are listed
  // Cover distance for the candidate sets; each triangle widens it to twice
  // its largest probe distance (centroid, edge midpoints) when that is more.
  double cover_m = 0.03;
  double tolerance_m = 0.0005;  // how far above the attained value the proof may stop
  int max_depth = 12;           // levels of 4-way splits, at most
  std::size_t max_pieces_per_triangle = 1u << 14;
  unsigned threads = 1;  // [1, 256]; the result is the same for any count
};

// Added to every proven bound: the float inputs are exact, the arithmetic is
// double, and midpoints round by far less than this.
inline constexpr double kSurfaceProofRoundingMarginM = 1e-7;

struct SurfaceProof {
  // Max over final triangles of the proven upper bound of the distance from
  // any of its points to the reference surface, rounding margin included.
  double proven_m = 0;
  // The largest distance to the reference surface found at a piece corner
  // (a probe point): attained, so proven_m >= attained_m.
  double attained_m = 0;
  // Final triangles whose proven bound exceeds bound_m, ascending.
  std::vector<std::uint32_t> unproven_triangles;
  // Of those, the ones where a point over bound_m was found.
  std::size_t violating_triangles = 0;
  std::size_t pieces = 0;       // pieces evaluated, all triangles
  std::size_t open_pieces = 0;  // pieces left open at the depth cap or budget
  std::size_t index_bytes = 0;  // the angular index over the reference
};

// Proves direction (b) for `final_mesh` against `reference` (both in S, with
// their own vertex arrays; the angular grid index is built over `reference`).
// A final mesh with no triangles gives zeros; a reference with no triangles
// makes every final triangle unproven with an infinite bound.
// Deterministic: the same result for any params.threads.
SurfaceProof proveSurfaceBound(const Mesh& final_mesh, const Mesh& reference,
                               const SurfaceProofParams& params);

}  // namespace ta::meshing
