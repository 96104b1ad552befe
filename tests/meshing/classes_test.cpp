#include "ta/traverse/classes.hpp"

#include <catch2/catch.hpp>
#include <cmath>

#include "support/height_meshes.hpp"
#include "support/physics_class_score.hpp"

TEST_CASE(
    "the physics-based classes score at least 85 % per 2 m cell on a site nobody tuned them on") {
  // The figure; today's is 89.8 % (docs/BENCHMARKS.md,
  // "Traversability"). What is left is mostly rocks of 0.25 to 0.3 m across,
  // as tall and as wide on a 0.1 m grid as the 0.3 m ones the truth counts.
  const auto site = ta::sim::Site::build(ta::physics_score::untunedSite());
  REQUIRE(site.ok());
  const auto poses = ta::physics_score::latticePoses(*site, 6.0);
  REQUIRE(poses.size() >= 40);
  const ta::physics_score::Score score =
      ta::physics_score::scorePhysicsClasses(*site, poses, 60000);
  INFO(score.observed << " cells, physics " << score.accuracy() << ", learned "
                      << score.learnedAccuracy());
  CHECK(score.observed >= 400);
  CHECK(score.accuracy() >= 0.85);
  // Obstacles are found where the learned cell model misses most of them
  // (47 % here). 88 % today: 10 of the 15 missed lie in the cells along the
  // site's edge, seen from one side only; the rest stand out less than
  // 0.1 m on the mesh.
  const auto recall = [](const std::array<std::array<std::size_t, 3>, 3>& m) {
    return static_cast<double>(m[2][2]) / static_cast<double>(m[2][0] + m[2][1] + m[2][2]);
  };
  CHECK(recall(score.confusion) >= 0.85);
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

namespace {

// A half-ellipsoid rock on flat ground: long axis along x.
double rockHeight(double x, double y, double cx, double cy, double long_m, double wide_m,
                  double tall_m) {
  const double u = (x - cx) / (long_m / 2), v = (y - cy) / (wide_m / 2);
  const double rho2 = u * u + v * v;
  return rho2 < 1 ? tall_m * std::sqrt(1 - rho2) : 0.0;
}

ta::traverse::PhysicsClassMap classesOf(const ta::Mesh& mesh, double max_x_m) {
  using namespace ta::traverse;
  const auto heights = rasterizeHeights(mesh, ta::Pose::identity());
  REQUIRE(heights.ok());
  const CostGrid grid = computeCosts(*heights, RoverProfile{}, 1);
  return classifyByPhysics(grid, GridWindow::covering(0, 0, max_x_m - 1e-6, 1.99, kClassCellM));
}

}  // namespace

TEST_CASE("what stands out is measured at its top: where it is and how wide at half its height") {
  using namespace ta::traverse;
  // 0.5 m x 0.3 m, 0.2 m tall, its top at the centre of cell (21, 10).
  const ta::Mesh mesh = ta::height_meshes::heightfield(0, 0, 4, 2, 0.02, [](double x, double y) {
    return rockHeight(x, y, 2.15, 1.05, 0.5, 0.3, 0.2);
  });
  const auto heights = rasterizeHeights(mesh, ta::Pose::identity());
  REQUIRE(heights.ok());
  const CostGrid grid = computeCosts(*heights, RoverProfile{}, 1);
  std::size_t flanks = 0;
  for (std::int64_t r = 0; r < grid.window.rows; ++r)
    for (std::int64_t c = 0; c < grid.window.cols; ++c) {
      const CellCost& cell = grid.cells[grid.window.index(c, r)];
      if (!(cell.rise_m >= kTopRiseM)) continue;
      ++flanks;
      INFO("cell " << c << ", " << r);
      CHECK(grid.window.centreXM(c + cell.top_dc) == Approx(2.15));
      CHECK(grid.window.centreYM(r + cell.top_dr) == Approx(1.05));
      // Its narrowest chord at half height, sqrt(3)/2 of its 0.3 m width.
      CHECK(cell.top_width_m == Approx(0.866 * 0.3).margin(0.03));
    }
  CHECK(flanks >= 8);
}

TEST_CASE("a rock counts in the cell of its top, not the one its flank reaches into") {
  using ta::TerrainClass;
  // A rock 0.6 m across whose centre lies 0.1 m east of the line x = 2.
  const auto map =
      classesOf(ta::height_meshes::heightfield(
                    0, 0, 4, 2, 0.02,
                    [](double x, double y) { return rockHeight(x, y, 2.1, 1.0, 0.6, 0.5, 0.25); }),
                4);
  REQUIRE(map.cells.size() == 2);
  CHECK(map.cells[0].terrain_class == static_cast<std::int8_t>(TerrainClass::kFlat));
  CHECK(map.cells[1].terrain_class == static_cast<std::int8_t>(TerrainClass::kObstacles));
}

TEST_CASE("a rock narrower than a 0.3 m one seen the narrow way is no obstacle, however tall") {
  using ta::TerrainClass;
  // 0.4 m long but 0.12 m wide (0.10 m at half height), 0.15 m tall: the
  // step over a wheel is that of a 0.3 m rock; its width is not.
  const auto narrow = classesOf(
      ta::height_meshes::heightfield(
          0, 0, 2, 2, 0.02,
          [](double x, double y) { return rockHeight(x, y, 1.05, 1.05, 0.4, 0.12, 0.15); }),
      2);
  REQUIRE(narrow.cells.size() == 1);
  CHECK(narrow.cells[0].rise_m == 0);
  CHECK(narrow.cells[0].terrain_class == static_cast<std::int8_t>(TerrainClass::kFlat));
  const auto wide = classesOf(
      ta::height_meshes::heightfield(
          0, 0, 2, 2, 0.02,
          [](double x, double y) { return rockHeight(x, y, 1.05, 1.05, 0.4, 0.3, 0.15); }),
      2);
  CHECK(wide.cells[0].terrain_class == static_cast<std::int8_t>(TerrainClass::kObstacles));
}

TEST_CASE("a bowl whose walls tilt 8.5 deg is hill though its mean gradient is nil") {
  using ta::TerrainClass;
  const auto map = classesOf(
      ta::height_meshes::heightfield(
          0, 0, 2, 2, 0.05, [](double x, double y) { return 0.15 * std::hypot(x - 1, y - 1); }),
      2);
  REQUIRE(map.cells.size() == 1);
  CHECK(map.cells[0].slope_deg > 5);
  CHECK(map.cells[0].terrain_class == static_cast<std::int8_t>(TerrainClass::kHill));
}
