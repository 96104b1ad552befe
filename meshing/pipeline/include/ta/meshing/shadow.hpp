#pragma once
// Pipeline stage 3: remove shadow triangles, the ones that do not lie on a
// surface the sensor saw. Gingras et al. (2010) used three filters; ours, all
// relative to the sensor's sampling so they hold at any range:
//  - range jump: (r_max - r_min) / (r_min * theta) above max_range_jump,
//    theta being the triangle's longest angular edge (rad). A triangle that
//    bridges an occluder and the ground behind it spans a range jump far
//    larger than its angular size predicts;
//  - incidence: the angle between the triangle's normal and the ray from the
//    sensor to its centroid above max_incidence_deg (seen edge-on);
//  - size: the longest angular edge above max_edge_factor times the scan's
//    typical angular spacing (the median of the vertices' nearest-neighbour
//    angular distances): triangles spanning sky, out-of-range gaps or holes.
// A rock in front of flat ground leaves a hole behind it; flat open ground
// seen from a 0.5 m mast out to 50 m keeps all but its border triangles.

#include <cstddef>
#include <string>
#include <vector>

#include "ta/core/mesh.hpp"
#include "ta/core/result.hpp"

namespace ta::meshing {

// Defaults, for flat ground seen from a 0.5 m mast: a raster triangle there
// spans one row in range, so its range jump is about cot(g) / sqrt(2) at
// grazing angle g: 71 at 50 m (g = 0.57 deg), where incidence is 89.43 deg.
struct ShadowParams {
  // 100 keeps ground down to 0.4 deg from grazing; a bridge spans one raster
  // step, so it goes when the ground it hides is longer than about
  // 100 * sqrt(2) * step of its range: half the range at the paper's 0.2 deg
  // raster (31k points), an eighth at 0.05 deg (500k points).
  double max_range_jump = 100.0;
  // 0.3 deg from grazing: ground to 50 m stays; it catches bridges whose
  // jump is spread over a wide angle, which the range test lets through.
  double max_incidence_deg = 89.7;
  // A raster cell's diagonal is about 1.45 spacings: 4 leaves room for a
  // missing point and removes what spans sky, the range cut or a hole.
  double max_edge_factor = 4.0;
};

// Checks ranges; errors name the field under `where`.
Status validateShadowParams(const ShadowParams& params, const std::string& where = "shadow");

struct ShadowReport {
  std::size_t triangles_before = 0;
  std::size_t removed_range_jump = 0;  // a triangle counts under the first filter that removes it
  std::size_t removed_incidence = 0;
  std::size_t removed_size = 0;
  std::size_t triangles_after = 0;
  std::size_t vertices_dropped = 0;  // vertices left in no triangle, removed from the mesh
  double angular_spacing_rad = 0;    // the typical spacing the size filter used
};

// Removes the shadow triangles from a mesh in S triangulated by
// triangulateScan, then the vertices no triangle uses. `kept_index` (may be
// null) receives, for each remaining vertex, its index before the call.
// Runs on `threads` threads (clamped to [1, 256]); the result is the same
// for any count.
ShadowReport removeShadowTriangles(Mesh& mesh, const ShadowParams& params,
                                   std::vector<std::uint32_t>* kept_index = nullptr,
                                   unsigned threads = 1);

}  // namespace ta::meshing
