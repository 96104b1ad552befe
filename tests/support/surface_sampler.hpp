#pragma once
// An independent measure of direction (b) of the decimation bound (DESIGN.md,
// "Decimation semantics"): dense samples of the final surface, each measured
// exactly to the reference surface. Shares no code with decimation or the
// surface proof: its own point-triangle distance (plane projection, then
// edges) and its own search (a uniform 3D grid of the reference triangles'
// boxes, searched in growing shells of cells until no farther cell can hold
// a nearer triangle; a sample stops at the first triangle that shows it can
// raise neither the maximum nor the count over `over_m`).
//
// Samples: every final triangle on a barycentric grid of n x n steps with n
// = ceil(longest edge / spacing_m), so neighbouring samples on its edges and
// inside it are at most spacing_m apart; corners and edges (the boundary
// included) are on the grid.

#include <Eigen/Core>
#include <cstddef>

#include "ta/core/mesh.hpp"

namespace ta::testing {

struct SurfaceSampling {
  double max_m = 0;                // largest sample distance to the reference
  Eigen::Vector3d worst{0, 0, 0};  // where
  std::size_t worst_triangle = 0;
  std::size_t samples = 0;
  std::size_t over = 0;  // samples farther than the `over_m` given
};

// Samples `final_mesh` at spacing_m or finer and measures every sample to
// `reference` (same frame). Slow and simple: test code, built at the build
// type's level without the sanitizers (tests/CMakeLists.txt).
SurfaceSampling sampleSurfaceDistance(const Mesh& final_mesh, const Mesh& reference,
                                      double spacing_m = 0.005, double over_m = 0.015);

}  // namespace ta::testing
