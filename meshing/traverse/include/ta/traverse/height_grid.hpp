#pragma once
// A submap's profile-independent heights (issue 23): per 0.1 m cell of the
// site frame W, what its decoded mesh says at the cell centre — the lowest
// surface there (the floor a rover stands on) and the lowest surface above
// that floor, if any (a ceiling: the roof of a tunnel, an overhanging rock).
// Every traversability measure (cost.hpp) is computed from one submap's
// height grid alone, so a step is never measured across two submaps (pose
// error would make false steps at their seams).
//
// A cell's heights come from the triangles whose xy projection contains its
// centre (cell_rule.hpp's coversXy, edges included), each giving the height
// of its plane there:
//   floor_z_m    the lowest such height; NaN where no triangle covers the
//                centre (unseen);
//   ceiling_z_m  the lowest height more than kCeilingGapM above the floor;
//                +inf where none is (open sky); NaN where unseen;
//   centre_edge_m the mean 3D edge length of those triangles, the cell's
//                claim under the per-cell rule (cell_rule.hpp); +inf unseen.
// Minimums and integer sums make the grid the same whatever the order of the
// mesh's triangles.

#include <cstdint>
#include <vector>

#include "ta/core/mesh.hpp"
#include "ta/core/pose.hpp"
#include "ta/core/result.hpp"
#include "ta/traverse/grid.hpp"

namespace ta::traverse {

// Surfaces closer than this above the floor are the floor itself (a fold of
// the mesh, a nearly vertical face sampled twice), not a ceiling.
inline constexpr double kCeilingGapM = 0.1;
// The most cells one height grid may hold: 4 km^2 at 0.1 m, well past the
// 100 m x 100 m a 50 m LIDAR sees.
inline constexpr std::size_t kMaxHeightGridCells = std::size_t{1} << 28;

struct HeightGrid {
  GridWindow window;
  std::vector<float> floor_z_m;      // per cell, W metres; NaN unseen
  std::vector<float> ceiling_z_m;    // per cell; +inf none, NaN unseen
  std::vector<float> centre_edge_m;  // per cell; +inf unseen

  bool seen(std::size_t i) const { return floor_z_m[i] == floor_z_m[i]; }
  std::size_t seenCount() const;
};

// The height grid of a mesh (in S, placed in W by T_WS) on the lattice of
// cell_m cells: the window is the smallest that covers the mesh's xy box.
// Errors: kInvalid "cell_m" when cell_m is not in [0.01, 10]; kInvalid
// "mesh" when a triangle indexes past the vertices or a vertex is not
// finite; kTooLarge "mesh" when the window would pass kMaxHeightGridCells.
Result<HeightGrid> rasterizeHeights(const Mesh& mesh_s, const Pose& T_WS, double cell_m = kCellM);

}  // namespace ta::traverse
