#pragma once
// Private to the decimation: the passes over strips of the mesh that come
// before the pass over the whole of it (decimate.cpp), and the renumbering
// between them.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "decimate_seed.hpp"
#include "ta/core/mesh.hpp"

namespace ta::meshing::detail {

// A strip pass's layout: strip s is [begins[s], begins[s + 1]); active[s]
// whether it runs (stripPass; empty: all run).
struct StripLayout {
  std::vector<std::uint32_t> begins;
  std::vector<std::uint8_t> active;
};

// The strip passes for a mesh of n vertices: about n / 16384 strips (at
// least 8), equal runs; then bands of half a strip centred on the first
// pass's seams, the rest (decimated already, to the target) passed through:
// the band edges run through the middles of the first pass's strips, so the
// seams they leave hold few vertices. Then, if that is fewer strips than the
// first pass, an eighth as many (at least 8) whole strips, each pooling the
// budget of several first-pass strips, so that rough ones which the bound
// stopped short are made up for by smooth ones near them, in the cache
// rather than in the pass over the whole mesh (decimate), which takes what
// is left. (The bands instead of whole strips in the second pass save ~15 %
// of the decimation's instructions at 31k points; at 500k points, leaving
// out the third pass saves instructions too, but moves its ~24k collapses to
// the whole-mesh pass, which is serial and out of cache: slower, on two
// threads by ~15 %. At 31k the third pass would have the first pass's strips
// again, and gains nothing.) The layouts depend on n alone, never on the
// thread count.
std::vector<StripLayout> stripPlan(std::size_t n);

// What a strip pass reads (stripPass): the mesh of `vertices` and
// `triangles`, cut by `layout`, decimated toward `target_ratio` within
// `bound_m` on `threads` threads. The references must outlive the call.
struct StripPassInput {
  const std::vector<Eigen::Vector3f>& vertices;
  const std::vector<Triangle>& triangles;
  const StripLayout& layout;
  double bound_m;
  double target_ratio;
  unsigned threads;
};

// A strip pass over `input`'s mesh, whose triangles after it go to
// `triangles_out` (which may be input.triangles). The mesh's vertices are
// cut into runs of consecutive indices (input.layout), which depend on the
// vertex count alone, never on the thread count. Scans come in raster order,
// so a run is a band of whole rows (all azimuths, a 360-degree pan's
// wrap-around included): compact in memory and in angle, and cut from its
// neighbours by one row of triangles. A triangle with all three vertices in
// one strip belongs to that strip; the others are seam triangles. Each strip
// is decimated by its own Decimator over a sub-mesh of its triangles plus
// the seam triangles around it, with every vertex of a seam triangle frozen.
// So a collapse of v onto u there (neither frozen, so all the triangles of
// both are the strip's) reads and writes only the strip's own triangles, its
// vertices' quadrics, the points assigned to its triangles and the boundary
// records of its edges; no seam triangle and no frozen vertex changes, and
// strips run side by side without sharing anything they write. The sub-mesh
// also holds, as vertices without triangles, the removed points its
// triangles and records refer to.
//
// Each strip keeps all its frozen vertices and (1 - target_ratio) of its
// other input points, so the seams' share of the removals is left to the
// next pass. `in` carries what earlier passes did (removed points with their
// triangles, boundary records, quadrics; a first pass has none of the three
// and computes the quadrics); triangles_out and the returned seed carry it
// on: the strips' live triangles in strip order, then the seam triangles.
//
// A strip with `layout.active[s]` 0 is passed through: its vertices are left
// as they are, its triangles and what they carry kept, and the vertices of
// the seam triangles beside it frozen in its neighbours. Later passes run
// only on bands around the earlier seams.
DecimatorSeed stripPass(const StripPassInput& input, DecimatorSeed in,
                        std::vector<Triangle>& triangles_out);

// The mesh for the last pass, of `vertices` and `triangles`, renumbered into
// `mesh`: the live vertices (some triangle uses them) first, then the
// removed input points, each in vertex order; vertices neither (no input
// point) are dropped. The seed follows, its quadrics cut to the live
// vertices (DecimatorSeed::live). The live vertices keep their order, so the
// collapses, whose ties go by vertex index, and the final mesh
// (compactVertices) are the same as without it.
void liveFirst(const std::vector<Eigen::Vector3f>& vertices, std::vector<Triangle> triangles,
               DecimatorSeed& seed, Mesh& mesh);

}  // namespace ta::meshing::detail
