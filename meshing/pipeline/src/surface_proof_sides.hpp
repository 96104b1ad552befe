#pragma once
// Private to the surface proof (surface_proof.cpp): its common case in one
// pass over the whole final mesh, before any triangle's own overlay.
//
// Where the reference covers a final triangle's footprint (no reference
// boundary edge, hole or fold meets it), its cells (surface_proof.hpp) have
// three kinds of corner: the reference vertices inside it, where reference
// edges cross its sides, and its own corners (reference vertices, at
// distance 0). A corner stands for every cell it bounds by its distance to
// the reference feature it lies over: a vertex p, paired with the point of
// the triangle on p's ray, by their distance; a crossing by its distance to
// the crossed edge (every cell there has that edge in its triangle). So the
// triangle is within the largest of those, found by walking each final side
// once through the reference (its crossings, for both triangles along it)
// and flooding each triangle's inside from the reference vertices those
// walks and its corners meet.

#include <cstdint>
#include <vector>

#include "surface_proof_index.hpp"
#include "ta/core/mesh.hpp"

namespace ta::meshing::surface_index {

struct CornerBounds {
  // Per final triangle: proven within `goal` by its corners alone; then
  // its bound and a point of it where that is reached.
  std::vector<std::uint8_t> proven;
  std::vector<double> bound;
  std::vector<Vec3> worst;
};

// The pass for `final_mesh` against `reference` (fans: its Fans; ref_of:
// per final vertex its reference vertex, kNone if none; facing: the sign of
// det(corners) of the reference's unfolded triangles). A triangle is proven
// only if every corner is within `goal`; the others are left to the
// overlay. Its walks and floods run on up to `threads` threads, with the
// same result on any count.
CornerBounds proveByCorners(const Mesh& final_mesh, const Mesh& reference, const Fans& fans,
                            const std::vector<std::uint32_t>& ref_of, double facing, double goal,
                            unsigned threads);

}  // namespace ta::meshing::surface_index
