#pragma once
// Private to the decimation: what one pass hands the next (decimate.cpp,
// decimate_strips.cpp, decimator.cpp).

#include <array>
#include <cstddef>
#include <cstdint>
#include <unordered_map>
#include <utility>
#include <vector>

#include "decimate_index.hpp"
#include "decimate_quadric.hpp"
#include "large_vector.hpp"

namespace ta::meshing::detail {

// Boundary edge (edgeKey) -> the input boundary vertices it replaced, which
// must stay within the bound of it.
using BoundaryRecords = std::unordered_map<std::uint64_t, std::vector<std::uint32_t>>;

// The reference's edges (the input mesh's) around each vertex, in one
// numbering: v's neighbours are neighbours[offsets[v], offsets[v + 1]),
// kNone where a neighbour has no index in it (outside a strip). Beside each,
// in opposite, the third corner of the triangle that holds the directed
// edge v -> neighbour (kNone: none, or more than one), so a walk crosses an
// edge without searching: across x -> y lie opposite(x, y) and opposite(y, x).
struct EdgeLists {
  std::vector<std::uint32_t> offsets, neighbours, opposite;
  bool empty() const { return offsets.empty(); }
  const std::uint32_t* begin(std::uint32_t v) const { return neighbours.data() + offsets[v]; }
  const std::uint32_t* end(std::uint32_t v) const { return neighbours.data() + offsets[v + 1]; }
  // The third corner of the triangle holding x -> y; kNone if none, or if y
  // is not a neighbour of x.
  std::uint32_t oppositeOf(std::uint32_t x, std::uint32_t y) const {
    for (std::uint32_t k = offsets[x]; k != offsets[x + 1]; ++k) {
      if (neighbours[k] == y) return opposite[k];
    }
    return kNone;
  }
};

// Each vertex's neighbours across the triangles' edges, in [0, n).
EdgeLists edgeLists(const std::vector<std::array<std::uint32_t, 3>>& triangles, std::size_t n);

// `edges` in another numbering: `ids[l]` is local vertex l's index in
// edges' numbering, and `local(v)` v's local index (kNone if none).
template <typename Local>
EdgeLists renumberEdges(const EdgeLists& edges, const std::vector<std::uint32_t>& ids,
                        Local local) {
  EdgeLists out;
  out.offsets.resize(ids.size() + 1, 0);
  for (std::size_t l = 0; l < ids.size(); ++l) {
    out.offsets[l + 1] =
        out.offsets[l] + static_cast<std::uint32_t>(edges.end(ids[l]) - edges.begin(ids[l]));
  }
  out.neighbours.reserve(out.offsets.back());
  out.opposite.reserve(out.offsets.back());
  for (const auto g : ids) {
    for (std::uint32_t k = edges.offsets[g]; k != edges.offsets[g + 1]; ++k) {
      out.neighbours.push_back(local(edges.neighbours[k]));
      const std::uint32_t o = edges.opposite[k];
      out.opposite.push_back(o == kNone ? o : local(o));
    }
  }
  return out;
}

// What a Decimator starts from besides its mesh, when an earlier pass (the
// strips, see decimate) did part of the work: every part may be left empty.
struct DecimatorSeed {
  // Vertices [live, n) are removed points alone: no triangle uses them, so
  // they need a position and a place on a triangle's list, and none of the
  // per-vertex state of the ones that can still collapse (0: any may be
  // used). The later passes' meshes are mostly such points.
  std::size_t live = 0;
  // Per live vertex: never removed and never collapsed onto (a strip's seams).
  std::vector<std::uint8_t> frozen;
  // Per vertex: an input point the bound is for (default: the vertices
  // some triangle uses). Those no triangle uses any more were removed.
  std::vector<std::uint8_t> used;
  // The removed points, each with the triangle (of this mesh) it is
  // assigned to, which it lies within the bound of.
  std::vector<std::pair<std::uint32_t, std::uint32_t>> assigned;
  // Boundary edge -> the input boundary vertices it replaced.
  BoundaryRecords between;
  // Per live vertex, the quadric so far (default: computed from the mesh).
  LargeVector<Quadric> quadrics;
  // Between strip passes, by global vertex: the quadrics so far (empty
  // before the first pass, which computes them).
  QuadricTable kept_quadrics;
  double facing_sign = 0;  // +1 or -1, the vote of facesNegative over the whole mesh
  // Per input vertex, in the input's numbering through every pass: 1 for
  // one never removed (decimate's `keep`; empty: none). Others may still
  // collapse onto it: that rewrites only triangles of the removed vertex,
  // so a triangle whose corners are all kept is never touched.
  std::vector<std::uint8_t> keep;
  // The same per live vertex of this pass's mesh (empty: none).
  std::vector<std::uint8_t> kept_here;
  bool kept(std::uint32_t v) const { return !keep.empty() && keep[v]; }
  // A removed point inside the cone of a new triangle (the directions
  // through it from S's origin) must lie within the bound of that triangle,
  // not only of some neighbour (DecimationParams::surface_check).
  bool cone_check = false;
  // With cone_check, no new triangle is seen at more than the shadow
  // filter's largest incidence (cos of it): the reference has none such, and
  // an edge-on one spans depth the surface does not hold.
  double cos_max_incidence = 0;
  // With cone_check, the reference's edges in the input's numbering (owned
  // by decimate, kept through every pass) and in this pass's: each new side
  // a collapse makes must cross them within the bound of the reference
  // (Decimator::checkCrossings).
  const EdgeLists* reference_edges = nullptr;
  EdgeLists local_edges;
};

}  // namespace ta::meshing::detail
