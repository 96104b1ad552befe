#pragma once
// Terrain classes per ground cell from the traversability measures alone
// (issue 23): flat, hill or obstacles, with thresholds that come from what
// the classes mean, never fitted to a site.
//
// Over a 2 m cell, from the 0.1 m cells of a merged cost grid (cost.hpp)
// measured on a mesh:
//   slope_deg   the mean, over its measured 0.1 m cells, of the tilt of the
//               quarter (1 m square) each lies in, atan |mean (gradient_x,
//               gradient_y)| of that quarter's cells: the class's "mean
//               slope" of the ground, in which a rock's rise and fall and
//               the roughness's short waves cancel out within a quarter,
//               while the opposite walls of a crater's bowl, in different
//               quarters, do not;
//   rise_m      the largest rise_m (cost.hpp) of at least kObstacleRiseM
//               among the 0.1 m cells, of any 2 m cell, whose top
//               (top_dc/dr) lies in this cell and is not narrower than
//               kObstacleNarrowestM (a width NaN does not bar it); else 0:
//               what stands out of the ground, counted where its top is, as
//               the truth counts a rock where its centre is.
// Classes, first match:
//   obstacles   rise_m >= kObstacleRiseM (0.1 m): a rock 0.3 m across
//               standing at least a third of its width, as half-buried rocks
//               do (Golombek & Rapp 1997: heights about half the diameter);
//   hill        slope_deg >= kHillSlopeDeg (5 deg), the class's definition;
//   flat        otherwise.
// kObstacleNarrowestM: a half-ellipsoid 0.3 m long, 0.6 of that wide (the
// simulator's rocks, tools/sim site.hpp, are 0.6 to 1.0 as wide as long), is
// sqrt(3)/2 of its width wide at half its height: 0.156 m, seen the narrow
// way. What is narrower is a smaller rock, however tall it stands.
// A cell is observed when at least half its 0.1 m cells were measured on a
// mesh; others are kUnobservedClass.

#include <cstdint>
#include <vector>

#include "ta/traverse/cost.hpp"
#include "ta/traverse/grid.hpp"

namespace ta::traverse {

inline constexpr double kObstacleRiseM = kTopRiseM;
inline constexpr double kObstacleNarrowestM = 0.8660254037844386 * 0.6 * 0.3;
inline constexpr double kHillSlopeDeg = 5.0;
inline constexpr double kClassCellM = 2.0;
inline constexpr std::int8_t kUnobservedClass = -1;

struct PhysicsCell {
  std::int8_t terrain_class = kUnobservedClass;  // TerrainClass code or kUnobservedClass
  float slope_deg = 0;
  float rise_m = 0;
  float measured_share = 0;  // share of its 0.1 m cells measured on a mesh
};

struct PhysicsClassMap {
  GridWindow window;  // cells of kClassCellM on the lattice (grid.hpp)
  std::vector<PhysicsCell> cells;
};

// The classes of the kClassCellM cells that `window` spans (a window of
// kClassCellM cells), from `grid`'s 0.1 m cells. Cells of `grid` outside
// `window` are ignored.
PhysicsClassMap classifyByPhysics(const CostGrid& grid, const GridWindow& window);

}  // namespace ta::traverse
