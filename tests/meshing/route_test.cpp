#include "ta/traverse/route.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <numbers>

namespace {

using namespace ta::traverse;

// A 20 m x 10 m grid of known, gently sloped cells of cost `cost`.
CostGrid openGround(double cost = 0.1) {
  CostGrid grid;
  grid.window = GridWindow::covering(0, 0, 19.99, 9.99);
  CellCost cell;
  cell.origin = CellOrigin::kMesh;
  cell.cost = static_cast<float>(cost);
  cell.slope_deg = 2;
  cell.gradient_x = static_cast<float>(std::tan(2 * std::numbers::pi / 180));
  cell.roughness_m = 0.01f;
  cell.step_m = 0.02f;
  grid.cells.assign(grid.window.cellCount(), cell);
  grid.source.assign(grid.window.cellCount(), 1);
  return grid;
}

// Marks the cells whose centres lie in [x0, x1] x [y0, y1] with `mark`.
template <typename Mark>
void markBox(CostGrid& grid, double x0, double y0, double x1, double y1, Mark&& mark) {
  for (std::int64_t r = 0; r < grid.window.rows; ++r)
    for (std::int64_t c = 0; c < grid.window.cols; ++c) {
      const double x = grid.window.centreXM(c), y = grid.window.centreYM(r);
      if (x >= x0 && x <= x1 && y >= y0 && y <= y1) mark(grid.cells[grid.window.index(c, r)]);
    }
}

void makeWall(CellCost& cell) {
  cell.cost = 1;
  cell.step_m = 0.6f;
  cell.lethal_by = kLethalStep;
}

void makeUnknown(CellCost& cell) {
  cell = CellCost{};
}

// The smallest distance from the polyline's points, sampled every 0.01 m, to
// the centre of a lethal cell.
double clearanceFromLethal(const CostGrid& grid, const std::vector<Eigen::Vector2d>& line) {
  double best = std::numeric_limits<double>::infinity();
  for (std::size_t k = 1; k < line.size(); ++k) {
    const double len = (line[k] - line[k - 1]).norm();
    for (double s = 0; s <= len; s += 0.01) {
      const Eigen::Vector2d p = line[k - 1] + (line[k] - line[k - 1]) * (s / len);
      for (std::int64_t r = 0; r < grid.window.rows; ++r)
        for (std::int64_t c = 0; c < grid.window.cols; ++c)
          if (grid.cells[grid.window.index(c, r)].lethal())
            best = std::min(
                best,
                (p - Eigen::Vector2d(grid.window.centreXM(c), grid.window.centreYM(r))).norm());
    }
  }
  return best;
}

double polylineLength(const std::vector<Eigen::Vector2d>& line) {
  double sum = 0;
  for (std::size_t k = 1; k < line.size(); ++k) sum += (line[k] - line[k - 1]).norm();
  return sum;
}

}  // namespace

TEST_CASE("a route over open ground is the straight line between its ends") {
  const CostGrid grid = openGround();
  RouteRequest request;
  request.from_w = {2.03, 3.01};
  request.to_w = {17.4, 6.2};
  const auto route = planRoute(grid, RoverProfile{}, request);
  REQUIRE(route.ok());
  REQUIRE(route->points_w.size() == 2);
  CHECK(route->points_w.front() == request.from_w);
  CHECK(route->points_w.back() == request.to_w);
  CHECK(route->properties.length_m == Approx((request.to_w - request.from_w).norm()));
  CHECK(route->properties.max_slope_deg == Approx(2.0));
  CHECK(route->properties.max_step_m == Approx(0.02));
  CHECK(route->properties.unknown_share == 0);
  CHECK(route->properties.cost == Approx(route->properties.length_m * (1 + 4 * 0.1)).epsilon(1e-4));
}

TEST_CASE("a route goes around a wall, keeps radius_m from it and passes its own check") {
  CostGrid grid = openGround();
  markBox(grid, 9.5, 0, 10.5, 7.5, makeWall);
  RoverProfile profile;
  profile.radius_m = 0.5;
  RouteRequest request;
  request.from_w = {2, 4};
  request.to_w = {18, 4};
  const auto route = planRoute(grid, profile, request);
  REQUIRE(route.ok());
  CHECK(route->properties.length_m > 16.5);
  CHECK(route->properties.length_m == Approx(polylineLength(route->points_w)));
  // Any-angle: a few corners, not a staircase of cells.
  CHECK(route->points_w.size() <= 8);
  // Cell centres keep radius_m; a point inside a cell is at most half a
  // diagonal nearer.
  CHECK(clearanceFromLethal(grid, route->points_w) >=
        profile.radius_m - grid.window.cell_m / std::sqrt(2.0));
  const auto check = checkRoute(grid, profile, route->points_w, 0, request.unknown);
  REQUIRE(check.ok());
  CHECK(check->safe());
  CHECK(check->properties.length_m == Approx(route->properties.length_m));
}

TEST_CASE(
    "a polyline across a wall is unsafe along the stretch the inflated wall covers, naming the "
    "step") {
  CostGrid grid = openGround();
  markBox(grid, 9.5, 0, 10.5, 7.5, makeWall);
  RoverProfile profile;
  profile.radius_m = 0.5;
  const auto check = checkRoute(grid, profile, {{2.02, 4.03}, {18.02, 4.03}}, 0, UnknownGround{});
  REQUIRE(check.ok());
  REQUIRE(check->unsafe.size() == 1);
  const UnsafeStretch& s = check->unsafe.front();
  CHECK(s.reason == "step");
  // The wall's cells [9.5, 10.5] and radius_m beyond, to a cell.
  CHECK(s.from_m + 2.02 == Approx(9.0).margin(0.11));
  CHECK(s.to_m + 2.02 == Approx(11.0).margin(0.11));
  // A corridor beside the wall is unsafe where its width reaches it.
  const auto wide = checkRoute(grid, profile, {{2.02, 8.45}, {18.02, 8.45}}, 0, UnknownGround{});
  REQUIRE(wide.ok());
  CHECK(wide->safe());
  const auto corridor =
      checkRoute(grid, profile, {{2.02, 8.45}, {18.02, 8.45}}, 0.5, UnknownGround{});
  REQUIRE(corridor.ok());
  CHECK_FALSE(corridor->safe());
}

TEST_CASE("a route refuses ends off the grid, on lethal ground and on unknown ground, naming why") {
  CostGrid grid = openGround();
  markBox(grid, 9.5, 0, 10.5, 9.99, makeWall);
  markBox(grid, 15, 0, 19.99, 9.99, makeUnknown);
  RouteRequest request;
  request.from_w = {2, 4};
  request.to_w = {25, 4};
  CHECK(planRoute(grid, RoverProfile{}, request).error().where == "route.outside");
  request.to_w = {10, 4};
  CHECK(planRoute(grid, RoverProfile{}, request).error().where == "route.lethal");
  request.to_w = {17, 4};
  CHECK(planRoute(grid, RoverProfile{}, request).error().where == "route.unknown");
  request.to_w = {13, 4};
  const auto walled = planRoute(grid, RoverProfile{}, request);
  REQUIRE_FALSE(walled.ok());
  CHECK(walled.error().code == ta::ErrorCode::kUnprocessable);
  CHECK(walled.error().where == "route.lethal");
  CHECK(walled.error().detail.find("step") != std::string::npos);
}

TEST_CASE("unknown ground is refused when forbidden and crossed at its cost when allowed") {
  CostGrid grid = openGround();
  markBox(grid, 8, 0, 12, 9.99, makeUnknown);
  RouteRequest request;
  request.from_w = {2, 5};
  request.to_w = {18, 5};
  const auto forbidden = planRoute(grid, RoverProfile{}, request);
  REQUIRE_FALSE(forbidden.ok());
  CHECK(forbidden.error().where == "route.unknown");
  request.unknown.forbid = false;
  request.unknown.cost = 0.5;
  const auto allowed = planRoute(grid, RoverProfile{}, request);
  REQUIRE(allowed.ok());
  CHECK(allowed->properties.unknown_share == Approx(4.0 / 16.0).margin(0.01));
  CHECK(allowed->properties.cost == Approx(12 * 1.4 + 4 * 3.0).epsilon(0.01));
  const auto check = checkRoute(grid, RoverProfile{}, allowed->points_w, 0, request.unknown);
  REQUIRE(check.ok());
  CHECK(check->safe());
  const auto strict = checkRoute(grid, RoverProfile{}, allowed->points_w, 0, UnknownGround{});
  REQUIRE(strict.ok());
  REQUIRE(strict->unsafe.size() == 1);
  CHECK(strict->unsafe.front().reason == "unknown");
}

TEST_CASE("a costly patch is skirted when the detour is cheaper") {
  CostGrid grid = openGround(0.0);
  markBox(grid, 8, 3, 12, 7, [](CellCost& c) { c.cost = 0.9f; });
  RouteRequest request;
  request.from_w = {2, 5};
  request.to_w = {18, 5};
  request.cost_weight = 10;
  const auto route = planRoute(grid, RoverProfile{}, request);
  REQUIRE(route.ok());
  CHECK(route->properties.length_m > 16.0);
  CHECK(route->properties.cost < 16 * 1.0 + 4 * 9.0);
  request.cost_weight = 0;
  const auto flat = planRoute(grid, RoverProfile{}, request);
  REQUIRE(flat.ok());
  CHECK(flat->properties.length_m == Approx(16.0));
}

TEST_CASE("a search past its budget answers busy") {
  const CostGrid grid = openGround();
  RouteRequest request;
  request.from_w = {1, 1};
  request.to_w = {19, 9};
  request.max_expanded_cells = 50;
  const auto cells = planRoute(grid, RoverProfile{}, request);
  REQUIRE_FALSE(cells.ok());
  CHECK(cells.error().code == ta::ErrorCode::kBusy);
  request.max_expanded_cells = 4'000'000;
  request.max_area_m2 = 100;
  const auto area = planRoute(grid, RoverProfile{}, request);
  REQUIRE_FALSE(area.ok());
  CHECK(area.error().code == ta::ErrorCode::kBusy);
  CHECK(area.error().where == "route.budget");
}

TEST_CASE("a route request outside its ranges is refused naming the field") {
  RouteRequest request;
  request.from_w = {std::nan(""), 0};
  CHECK(validateRouteRequest(request).error().where == "from");
  request = RouteRequest{};
  request.unknown.forbid = false;
  request.unknown.cost = 1.5;
  CHECK(validateRouteRequest(request).error().where == "unknown.cost");
  CHECK(checkRoute(openGround(), RoverProfile{}, {{1, 1}}, 0, UnknownGround{}).error().where ==
        "polyline");
}
