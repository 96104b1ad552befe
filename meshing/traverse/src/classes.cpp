// Per-cell classes from the traversability measures (classes.hpp).
#include "ta/traverse/classes.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <numbers>

#include "ta/core/scan.hpp"

namespace ta::traverse {

PhysicsClassMap classifyByPhysics(const CostGrid& grid, const GridWindow& window) {
  PhysicsClassMap out;
  out.window = window;
  out.cells.assign(window.cellCount(), PhysicsCell{});
  // A quarter of a class cell: its measured cells' summed gradients.
  struct Quarter {
    double gx = 0, gy = 0;
    std::size_t measured = 0;
  };
  struct Sum {
    std::array<Quarter, 4> quarters;  // south-west, south-east, north-west, north-east
    double rise = 0;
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
      const bool east = g.centreXM(c) >= window.centreXM((*big)[0]);
      const bool north = g.centreYM(r) >= window.centreYM((*big)[1]);
      Quarter& q = s.quarters[(east ? 1 : 0) + (north ? 2 : 0)];
      q.gx += cell.gradient_x;
      q.gy += cell.gradient_y;
      ++q.measured;
      ++s.measured;
      if (!(cell.rise_m >= kObstacleRiseM) || cell.top_width_m < kObstacleNarrowestM) continue;
      const auto top = window.cellOf(g.centreXM(c + cell.top_dc), g.centreYM(r + cell.top_dr));
      if (!top) continue;
      Sum& t = sums[window.index((*top)[0], (*top)[1])];
      t.rise = std::max(t.rise, static_cast<double>(cell.rise_m));
    }
  }
  const double per_big = std::pow(window.cell_m / g.cell_m, 2);
  for (std::size_t i = 0; i < sums.size(); ++i) {
    const Sum& s = sums[i];
    PhysicsCell& cell = out.cells[i];
    cell.measured_share = static_cast<float>(static_cast<double>(s.measured) / per_big);
    if (s.measured == 0 || cell.measured_share < 0.5f) continue;
    double slope_sum_deg = 0;
    for (const Quarter& q : s.quarters) {
      if (q.measured == 0) continue;
      const auto n = static_cast<double>(q.measured);
      slope_sum_deg += n * std::atan(std::hypot(q.gx / n, q.gy / n)) * 180 / std::numbers::pi;
    }
    cell.slope_deg = static_cast<float>(slope_sum_deg / static_cast<double>(s.measured));
    cell.rise_m = static_cast<float>(s.rise);
    const TerrainClass c = s.rise >= kObstacleRiseM          ? TerrainClass::kObstacles
                           : cell.slope_deg >= kHillSlopeDeg ? TerrainClass::kHill
                                                             : TerrainClass::kFlat;
    cell.terrain_class = static_cast<std::int8_t>(c);
  }
  return out;
}

}  // namespace ta::traverse
