#pragma once
// How far one triangle surface is from another: a proven upper bound on the
// one-sided Hausdorff distance max_{p on A} min_{q on B} |p - q|, over every
// point of A's triangles, not only its vertices. Compaction uses it to
// re-decimate a stored mesh whose source points are gone (storage's
// compact.hpp): the original points are within measured_error_m of the old
// surface A, so they are within measured_error_m + bound of the new one B.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "ta/core/mesh.hpp"

namespace ta::meshing {

// A point of `from` found far from `to`: inside triangle `from_triangle`
// (never on its edges), `distance_m` from `to`.
struct SurfaceWitness {
  std::uint32_t from_triangle = 0;
  Eigen::Vector3d point_s;
  double distance_m = 0;
};

struct SurfaceDistanceBound {
  double bound_m = 0;      // proven: every point of `from` is within this of `to`
  double lower_m = 0;      // attained: some point of `from` is this far from `to`
  std::size_t pieces = 0;  // sub-triangles of `from` examined
};

// Bounds the distance from every point of `from`'s triangles to the nearest
// point of `to`'s triangles (same frame). Each triangle of `from` is split
// into quarters until, for each piece, one triangle T of `to` is within the
// accepted distance of all three corners: distance to a triangle is a convex
// function, so its largest value over the piece is at a corner, and the
// surface of `to` is no farther than T. Pieces that would need splitting
// below min_edge_m use the Lipschitz bound instead (largest corner distance
// plus the farthest a point of the piece can be from its nearest corner,
// its longest edge / sqrt(3)). A piece is accepted once its bound is within
// tolerance_m of the largest distance attained so far, so bound_m - lower_m
// stays about tolerance_m. Stops early, with bound_m > give_up_above_m, once
// a point of `from` is attained farther than give_up_above_m.
// `to` without triangles: infinity; `from` without triangles: 0.
//
// With `witnesses`, the farthest interior point found of each triangle of
// `from` that is farther than witness_above_m from `to` is appended (at most
// one per triangle): where a re-decimation must keep more of `from`.
SurfaceDistanceBound boundSurfaceDistance(const Mesh& from, const Mesh& to, double tolerance_m,
                                          double give_up_above_m, double min_edge_m = 1e-4,
                                          std::vector<SurfaceWitness>* witnesses = nullptr,
                                          double witness_above_m = 0);

}  // namespace ta::meshing
