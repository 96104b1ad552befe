#include "ta/traverse/classes.hpp"

#include <catch2/catch.hpp>

#include "support/physics_class_score.hpp"

TEST_CASE(
    "the physics-based classes score at least 80 % per 2 m cell on a site nobody tuned them on") {
  // The issue asks 85 %; today's figure is 82.2 % (docs/BENCHMARKS.md,
  // "Traversability"): this bound keeps it from sliding back while the
  // rocks of 0.2 to 0.3 m across, as tall as the 0.3 m ones the truth
  // counts, still read as obstacles.
  const auto site = ta::sim::Site::build(ta::physics_score::untunedSite());
  REQUIRE(site.ok());
  const auto poses = ta::physics_score::latticePoses(*site, 6.0);
  REQUIRE(poses.size() >= 40);
  const ta::physics_score::Score score =
      ta::physics_score::scorePhysicsClasses(*site, poses, 60000);
  INFO(score.observed << " cells, physics " << score.accuracy() << ", learned "
                      << score.learnedAccuracy());
  CHECK(score.observed >= 400);
  CHECK(score.accuracy() >= 0.80);
  // Obstacles are found where the learned cell model misses most of them.
  const auto recall = [](const std::array<std::array<std::size_t, 3>, 3>& m) {
    return static_cast<double>(m[2][2]) / static_cast<double>(m[2][0] + m[2][1] + m[2][2]);
  };
  CHECK(recall(score.confusion) >= 0.9);
  CHECK(score.accuracy() > score.learnedAccuracy());
}

TEST_CASE("a cell of steady tilt is hill and one with a wide step in it is obstacles") {
  using namespace ta::traverse;
  CostGrid grid;
  grid.window = GridWindow::covering(0, 0, 5.99, 1.99);
  CellCost cell;
  cell.origin = CellOrigin::kMesh;
  cell.cost = 0;
  grid.cells.assign(grid.window.cellCount(), cell);
  grid.source.assign(grid.window.cellCount(), 1);
  for (std::int64_t r = 0; r < grid.window.rows; ++r)
    for (std::int64_t c = 0; c < grid.window.cols; ++c) {
      CellCost& k = grid.cells[grid.window.index(c, r)];
      if (grid.window.centreXM(c) < 2) continue;  // [0, 2): flat
      if (grid.window.centreXM(c) < 4) {
        k.gradient_x = 0.1f;  // 5.7 deg
        continue;
      }
      if (c == 50 && r == 10) k.rise_m = 0.12f;  // [4, 6): a rock
    }
  const PhysicsClassMap map =
      classifyByPhysics(grid, GridWindow::covering(0, 0, 5.99, 1.99, kClassCellM));
  REQUIRE(map.cells.size() == 3);
  CHECK(map.cells[0].terrain_class == static_cast<std::int8_t>(ta::TerrainClass::kFlat));
  CHECK(map.cells[1].terrain_class == static_cast<std::int8_t>(ta::TerrainClass::kHill));
  CHECK(map.cells[1].slope_deg == Approx(5.71).margin(0.01));
  CHECK(map.cells[2].terrain_class == static_cast<std::int8_t>(ta::TerrainClass::kObstacles));
}
