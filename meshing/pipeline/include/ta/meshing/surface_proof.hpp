#pragma once
// Direction (b) of the decimation bound (DESIGN.md, "Decimation semantics"):
// every point of the final surface, inside its triangles and on their edges,
// lies within the bound of the reference surface (the shadow-filtered
// full-resolution mesh). This proves an upper bound of that distance by
// subdivision and reports the largest distance it actually found.
//
// How: each final triangle's footprint (the cone of directions through it
// from S's origin) is overlaid on the reference triangles whose cones meet
// it, found by a walk across reference edges from the fans of its corners
// (decimation keeps input positions, so its corners are reference
// vertices). Each reference triangle's part of the footprint is a convex
// polygon on the final triangle, a cell; distance to one fixed triangle is
// convex, so the cell is within the largest distance of its corners to that
// triangle, or to any one of its neighbours (the smaller is taken). Where
// no reference boundary edge, hole or fold meets a footprint (the common
// case, over nine in ten triangles), its cells' corners are the reference
// vertices inside it, the crossings of reference edges with its sides and
// its own corners, and each stands for every cell it bounds by its
// distance to the feature it lies over (a vertex's ray partner, the crossed
// edge): one pass over the whole final mesh walks each final side once
// through the reference and floods each triangle's inside
// (surface_proof_sides.hpp). A triangle that pass leaves has its cells'
// corners found per triangle without clipping, each taken at its distance
// along its ray to the cell's triangle unless that is over the bound, and a
// cell still over is halved against the triangles around its triangle's
// corners. Where the cells do not cover the triangle
// (its footprint reaches past a hole or the boundary of the reference, or
// meets a fold) or a cell is over the bound, the triangle is cut into
// pieces (along the boundary edges that enter it, then halved) against
// the cells' triangles and their neighbours: a piece is within the smaller
// of the min over those of its largest corner distance to one of them and
// its largest corner distance to them all plus its circumradius (distance
// to a set is 1-Lipschitz), split while over the bound, up to max_depth.
// The tight pass over an unproven triangle takes as candidates every
// reference triangle whose box comes within the bound of its own (a tree of
// boxes, built when first needed): the nearest part may lie across a hole.
// Every bound is against a subset of the reference, so it holds for the
// whole.
//
// Neither direction covers points the shadow filter dropped, nor floating
// triangles it kept: the reference is what the filter left.

#include <cstddef>
#include <cstdint>
#include <memory>
#include <vector>

#include "ta/core/mesh.hpp"

namespace ta::meshing {

struct SurfaceProofParams {
  double bound_m = 0.015;  // triangles whose proven bound exceeds it are listed
  // Once a triangle has a point over bound_m, how far above that point's
  // distance its subdivision may stop (so the figure reported is tight).
  double tolerance_m = 0.0005;
  int max_depth = 12;  // levels of 4-way splits, at most
  // Rounds that prove again the triangles whose bound is most over the
  // attained value, toward halfway between, for a tighter figure (0: none,
  // the bound as proven); each takes twice the triangles of the last, the
  // first 32, and they stop once the two are within tolerance_m.
  int refine_rounds = 0;
  std::size_t max_pieces_per_triangle = 1u << 14;
  // Whether a triangle the first pass leaves unproven is proven once more
  // against every reference triangle within the bound of it (the nearest
  // part may lie across a hole). Off, it is reported unproven at once (and
  // restore_vertices and restore_first miss it): for a caller that proves
  // such triangles against another reference anyway.
  bool retry_unproven = true;
  // Whether the retry also runs for a triangle with a point attained over
  // bound_m, for a tight figure. Off, for a caller that asks only whether
  // the mesh holds (a compaction's rewrite, its levels): such a triangle's
  // figure is its first pass's bound, an upper bound all the same, and
  // restore_vertices holds that pass's cells.
  bool tighten_unproven = true;
  // Whether the triangles go to the retry at once, without the first pass:
  // for a caller whose triangles that pass left unproven already (a
  // level's triangles after their cheap step), which would only repeat it.
  // Needs retry_unproven.
  bool skip_first_pass = false;
  // Whether pieces are refined for a tight figure: a proven piece while its
  // bound is over tolerance_m above what its corners attain, and in the
  // tight pass an unproven triangle's pieces past a point found over
  // bound_m. Off, for a caller that asks only whether each triangle holds (a
  // level's proof): the figures are upper bounds all the same.
  bool tight_figures = true;
  unsigned threads = 1;  // [1, 256]; the result is the same for any count
};

// Added to every proven bound: the float inputs are exact, the arithmetic is
// double, and midpoints round by far less than this.
inline constexpr double kSurfaceProofRoundingMarginM = 1e-7;

struct SurfaceProof {
  // Max over final triangles of the proven upper bound of the distance from
  // any of its points to the reference surface, rounding margin included.
  double proven_m = 0;
  // The exact distance to the reference surface of the point of the final
  // surface where the largest bound was found: attained, so a lower bound
  // of the true largest distance, and proven_m >= attained_m.
  double attained_m = 0;
  // Final triangles whose proven bound exceeds bound_m, ascending.
  std::vector<std::uint32_t> unproven_triangles;
  // Per final triangle, its proven bound, rounding margin included (what
  // proven_m is the max of): a caller may prove the unproven ones again
  // against another reference and keep each triangle's smaller figure.
  std::vector<double> triangle_bounds_m;
  // When some triangle is unproven, the reference vertices a repair keeps,
  // ascending: those of the reference triangles under each unproven one
  // (keeping them makes those parts of the surface the reference's own) and
  // the final mesh's own (so a repair never loses what held).
  std::vector<std::uint32_t> restore_vertices;
  // The fewer a first repair keeps, ascending: the vertices of the
  // reference triangles on the rays of each unproven triangle's worst
  // points (there its sides or its inside stray; kept, they split it),
  // and the final mesh's own.
  std::vector<std::uint32_t> restore_first;
  std::size_t subdivided_triangles = 0;  // triangles the cells alone did not prove
  std::size_t pieces = 0;                // pieces evaluated, all triangles
  std::size_t open_pieces = 0;           // pieces left open at the depth cap or budget
  std::size_t index_bytes = 0;           // the reference's fans and the vertex map
};

// The triangles earlier proofs proved, by their corners (reference vertex
// ids), for proofs against the same reference with the same params: a
// triangle's proof depends on its corners alone, and a repair leaves most
// of a mesh's triangles as they were.
class SurfaceProofCache {
 public:
  SurfaceProofCache();
  ~SurfaceProofCache();
  SurfaceProofCache(SurfaceProofCache&&) noexcept;
  SurfaceProofCache& operator=(SurfaceProofCache&&) noexcept;
  std::size_t size() const;
  std::size_t hits() const;  // triangles taken from it, over every proof

  struct Entries;  // surface_proof.cpp

 private:
  friend class SurfaceProofCacheAccess;
  std::unique_ptr<Entries> entries_;
};

// What a proof builds of its reference alone (the triangles around each
// vertex, the triangles' boxes, its winding): made by the first proof given
// it and used as it is by the later ones, so that proofs of several meshes
// against one reference (a repair's, the levels') build it once. It belongs
// to that one reference, which must stay as it is while the index is used,
// and to one proof at a time (the first one fills it).
class SurfaceReferenceIndex {
 public:
  SurfaceReferenceIndex();
  ~SurfaceReferenceIndex();
  SurfaceReferenceIndex(SurfaceReferenceIndex&&) noexcept;
  SurfaceReferenceIndex& operator=(SurfaceReferenceIndex&&) noexcept;

  struct Parts;  // surface_proof.cpp

 private:
  friend class SurfaceReferenceIndexAccess;
  std::unique_ptr<Parts> parts_;
};

// Proves direction (b) for `final_mesh` against `reference` (both in S, with
// their own vertex arrays). A final mesh with no triangles gives zeros; a
// reference with no triangles makes every final triangle unproven with an
// infinite bound. With `cache`, triangles proven before are taken from it
// and the newly proven ones added; with `index`, the reference's index is
// taken from it (made there by the first proof). Deterministic: the same
// result for any params.threads, with or without either.
SurfaceProof proveSurfaceBound(const Mesh& final_mesh, const Mesh& reference,
                               const SurfaceProofParams& params, SurfaceProofCache* cache = nullptr,
                               SurfaceReferenceIndex* index = nullptr);

}  // namespace ta::meshing
