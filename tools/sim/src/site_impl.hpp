#pragma once
// The site's internal representation, shared by site.cpp (building, queries)
// and raycast.cpp (the acceleration structure walk). Not a public header.

#include <cstdint>
#include <vector>

#include "ta/sim/site.hpp"

namespace ta::sim {

// One level of the max pyramid over the heightfield vertices.
struct MaxLevel {
  double cell_m = 0;         // edge of one block, metres
  int nx = 0, ny = 0;        // blocks along x and y
  int cells_per_block = 1;   // heightfield cells along one block edge
  std::vector<float> max_z;  // per block: max over its vertices (boundary included)
};

// Blocks of 8 x 8 cells, then 8 x 8 of those: with 2.5 cm cells that is 20 cm
// and 1.6 m, so a ray well above the ground crosses the site in ~40 steps.
inline constexpr int kPyramidBranching = 8;

struct Site::Impl {
  SiteParams params;
  double cell_m = 0.025;
  int nx = 0, ny = 0;              // cells; vertices are (nx + 1) x (ny + 1)
  std::vector<float> heights;      // vertex heights, index j * (nx + 1) + i
  std::vector<std::uint8_t> rock;  // 1 where the vertex is a rock top
  MaxLevel levels[2];              // [0]: 8 x 8 cells, [1]: 64 x 64 cells
  float global_max_z = 0;
  std::vector<Rock> rocks;
  std::vector<Crater> craters;
  Pipe pipe;

  int stride() const { return nx + 1; }
  float h(int i, int j) const { return heights[static_cast<std::size_t>(j) * stride() + i]; }

  // Triangle-interpolated height at (x, y), clamped to the site.
  double interpolate(double x_m, double y_m) const;
};

// Ray vs the pipe solid: the smallest t in (t_min, t_max) where the ray
// crosses the pipe's boundary, or a negative value if none.
double intersectPipe(const Pipe& pipe, const Eigen::Vector3d& origin, const Eigen::Vector3d& dir,
                     double t_min, double t_max);

}  // namespace ta::sim
