// Per-cell classes from the traversability measures (classes.hpp).
#include "ta/traverse/classes.hpp"

#include <algorithm>
#include <cmath>
#include <numbers>

#include "ta/core/scan.hpp"

namespace ta::traverse {

PhysicsClassMap classifyByPhysics(const CostGrid& grid, const GridWindow& window) {
  PhysicsClassMap out;
  out.window = window;
  out.cells.assign(window.cellCount(), PhysicsCell{});
  struct Sum {
    double gx = 0, gy = 0, rise = 0;
    std::size_t measured = 0;
  };
  std::vector<Sum> sums(window.cellCount());
  const GridWindow& g = grid.window;
  for (std::int64_t r = 0; r < g.rows; ++r) {
    for (std::int64_t c = 0; c < g.cols; ++c) {
      const CellCost& cell = grid.cells[g.index(c, r)];
      if (cell.origin != CellOrigin::kMesh) continue;
      const auto big = window.cellOf(g.centreXM(c), g.centreYM(r));
      if (!big) continue;
      Sum& s = sums[window.index((*big)[0], (*big)[1])];
      s.gx += cell.gradient_x;
      s.gy += cell.gradient_y;
      s.rise = std::max(s.rise, static_cast<double>(cell.rise_m));
      ++s.measured;
    }
  }
  const double per_big = std::pow(window.cell_m / g.cell_m, 2);
  for (std::size_t i = 0; i < sums.size(); ++i) {
    const Sum& s = sums[i];
    PhysicsCell& cell = out.cells[i];
    cell.measured_share = static_cast<float>(static_cast<double>(s.measured) / per_big);
    if (s.measured == 0 || cell.measured_share < 0.5f) continue;
    const auto n = static_cast<double>(s.measured);
    cell.slope_deg =
        static_cast<float>(std::atan(std::hypot(s.gx / n, s.gy / n)) * 180 / std::numbers::pi);
    cell.rise_m = static_cast<float>(s.rise);
    const TerrainClass c = s.rise >= kObstacleRiseM          ? TerrainClass::kObstacles
                           : cell.slope_deg >= kHillSlopeDeg ? TerrainClass::kHill
                                                             : TerrainClass::kFlat;
    cell.terrain_class = static_cast<std::int8_t>(c);
  }
  return out;
}

}  // namespace ta::traverse
