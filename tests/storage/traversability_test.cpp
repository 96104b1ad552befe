#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>

#include "damage.hpp"
#include "fixtures.hpp"
#include "support/temp_dir.hpp"
#include "ta/storage/atlas.hpp"

// The atlas's cost maps and routes (atlas.hpp "Traversability") over flat
// square submaps: each square lies side_m ahead of its sensor, 0.5 m below
// it, so a square of side 6 at poseAt(x, y) covers [x + 2, x + 8] x
// [y - 3, y + 3] at z = 0.

namespace {

using namespace ta;

const traverse::CellCost& cellAt(const traverse::CostGrid& grid, double x, double y) {
  const auto cell = grid.window.cellOf(x, y);
  REQUIRE(cell);
  return grid.cells[grid.window.index((*cell)[0], (*cell)[1])];
}

storage::CostMapQuery box(double x0, double y0, double x1, double y1) {
  storage::CostMapQuery q;
  q.min_x_m = x0;
  q.min_y_m = y0;
  q.max_x_m = x1;
  q.max_y_m = y1;
  return q;
}

// A DEM tilted 3 deg up to the north over [-20, 40] x [-20, 20].
DemGrid tiltedDem() {
  DemGrid g;
  g.x0_m = -20;
  g.y0_m = -20;
  g.cell_m = 1;
  g.ncols = 60;
  g.nrows = 40;
  const double tan3 = std::tan(3 * std::numbers::pi / 180);
  for (std::size_t r = 0; r < g.nrows; ++r)
    for (std::size_t c = 0; c < g.ncols; ++c)
      g.heights_m.push_back(static_cast<float>(tan3 * (g.y0_m + (static_cast<double>(r) + 0.5))));
  return g;
}

}  // namespace

TEST_CASE(
    "an atlas's cost map is known and free on its submaps, unknown off them, and follows a pose "
    "edit",
    "[backends]") {
  auto atlas = test::memoryAtlas();
  const storage::SubmapRecord s = test::addSquare(*atlas, 1, test::poseAt(0, 0), 6.0);
  auto first = atlas->costMap(box(0, -4, 20, 4));
  REQUIRE(first.ok());
  CHECK(first->submaps == 1);
  CHECK(cellAt(first->grid, 5.05, 0.05).known());
  CHECK(cellAt(first->grid, 5.05, 0.05).cost < 0.01f);
  CHECK(first->grid.source[first->grid.window.index(50, 40)] == s.id.value);
  CHECK_FALSE(cellAt(first->grid, 15.05, 0.05).known());
  // A pose edit makes a new version: its heights are measured again there.
  REQUIRE(atlas->updateSubmapPose(s.id, test::poseAt(10, 0)).ok());
  auto moved = atlas->costMap(box(0, -4, 20, 4));
  REQUIRE(moved.ok());
  CHECK_FALSE(cellAt(moved->grid, 5.05, 0.05).known());
  CHECK(cellAt(moved->grid, 15.05, 0.05).known());
}

TEST_CASE("an atlas's cost map refuses a bad box, one too large and a bad profile", "[backends]") {
  auto atlas = test::memoryAtlas();
  CHECK(atlas->costMap(box(5, 0, 1, 1)).error().where == "bbox");
  CHECK(atlas->costMap(box(0, 0, 1000, 1000)).error().code == ErrorCode::kTooLarge);
  storage::CostMapQuery q = box(0, 0, 1, 1);
  q.profile.radius_m = 0;
  CHECK(atlas->costMap(q).error().where == "profile.radius_m");
}

TEST_CASE("a route across two submaps is straight, and ends off the atlas are outside",
          "[backends]") {
  auto atlas = test::memoryAtlas();
  test::addSquare(*atlas, 1, test::poseAt(0, 0), 6.0);
  test::addSquare(*atlas, 2, test::poseAt(5, 0), 6.0);
  storage::RouteQuery q;
  q.request.from_w = {3, 0};
  q.request.to_w = {12, 0.5};
  auto route = atlas->route(q);
  REQUIRE(route.ok());
  CHECK(route->submaps == 2);
  CHECK(route->route.points_w.size() == 2);
  CHECK(route->route.properties.length_m == Approx((q.request.to_w - q.request.from_w).norm()));
  CHECK(route->route.properties.unknown_share == 0);
  auto check = atlas->checkRoute(route->route.points_w, 0, q.profile, q.request.unknown);
  REQUIRE(check.ok());
  CHECK(check->safe());
  q.request.to_w = {40, 0};
  const auto outside = atlas->route(q);
  REQUIRE_FALSE(outside.ok());
  CHECK(outside.error().where == "route.outside");
  // Inside the submaps' boxes' span but on ground none saw.
  const auto unknown =
      atlas->checkRoute({{3, 0}, {3, 2.9}, {3, 6}}, 0, q.profile, q.request.unknown);
  REQUIRE(unknown.ok());
  REQUIRE_FALSE(unknown->safe());
  CHECK(unknown->unsafe.back().reason == "unknown");
}

TEST_CASE("where no submap measured, the DEM's slope stands in, flagged as such", "[backends]") {
  auto atlas = test::memoryAtlas();
  test::addSquare(*atlas, 1, test::poseAt(0, 0), 6.0);
  REQUIRE(atlas->importDem(tiltedDem(), "tilted.asc").ok());
  auto costs = atlas->costMap(box(0, -4, 20, 4));
  REQUIRE(costs.ok());
  CHECK(costs->dem_cells > 0);
  const traverse::CellCost& off = cellAt(costs->grid, 15.05, 0.05);
  CHECK(off.origin == traverse::CellOrigin::kDem);
  CHECK(off.slope_deg == Approx(3.0).margin(1e-3));
  CHECK(cellAt(costs->grid, 5.05, 0.05).origin == traverse::CellOrigin::kMesh);
  storage::RouteQuery q;
  q.request.from_w = {5, 0};
  q.request.to_w = {25, 0};
  auto route = atlas->route(q);
  REQUIRE(route.ok());
  CHECK(route->route.properties.dem_share > 0.5);
  q.dem_fallback = false;
  CHECK(atlas->route(q).error().where == "route.outside");
}

TEST_CASE("an atlas stores named rover profiles, each edit a new version, and refuses bad ones",
          "[backends]") {
  auto atlas = test::memoryAtlas();
  const auto shipped = atlas->profile("default");
  REQUIRE(shipped.ok());
  CHECK(shipped->version == 1);
  CHECK(shipped->profile.radius_m == traverse::RoverProfile{}.radius_m);
  traverse::RoverProfile p;
  p.max_slope_deg = 30;
  p.radius_m = 0.3;
  auto made = atlas->setProfile("scout-2", p);
  REQUIRE(made.ok());
  CHECK(made->version == 1);
  CHECK(made->updated_at_ms > 0);
  p.max_slope_deg = 15;
  auto edited = atlas->setProfile("scout-2", p);
  REQUIRE(edited.ok());
  CHECK(edited->version == 2);
  CHECK(atlas->profile("scout-2")->profile.max_slope_deg == 15);
  CHECK(atlas->profile("scout-2")->profile.radius_m == 0.3);
  // Refused, naming the field, and nothing written.
  p.max_slope_deg = 61;
  CHECK(atlas->setProfile("scout-2", p).error().where == "profile.max_slope_deg");
  p.max_slope_deg = 15;
  p.radius_m = 0;
  CHECK(atlas->setProfile("scout-3", p).error().where == "profile.radius_m");
  CHECK(atlas->setProfile("a b", traverse::RoverProfile{}).error().code == ErrorCode::kInvalid);
  CHECK(atlas->profile("scout-3").error().code == ErrorCode::kNotFound);
  CHECK(atlas->profile("").error().code == ErrorCode::kInvalid);
  CHECK(atlas->profile("scout-2")->version == 2);
  const auto all = atlas->profiles();
  REQUIRE(all.ok());
  REQUIRE(all->size() == 2);
  CHECK((*all)[0].name == "default");
  CHECK((*all)[1].name == "scout-2");
}

TEST_CASE("an atlas deletes a profile and its cached costs, but never the shipped default",
          "[backends]") {
  auto atlas = test::memoryAtlas();
  test::addSquare(*atlas, 1, test::poseAt(0, 0), 6.0);
  traverse::RoverProfile scout;
  scout.max_slope_deg = 12;
  REQUIRE(atlas->setProfile("scout", scout).ok());
  REQUIRE(atlas->setProfile("twin", scout).ok());
  traverse::RoverProfile other;
  other.max_slope_deg = 14;
  REQUIRE(atlas->setProfile("other", other).ok());
  storage::CostMapQuery q = box(0, -4, 10, 4);
  for (const traverse::RoverProfile& p : {scout, other, traverse::RoverProfile{}}) {
    q.profile = p;
    REQUIRE(atlas->costMap(q).ok());
  }
  REQUIRE(atlas->cachedCostGrids() == 3);
  // "twin" has scout's values: its costs stay while it does.
  const auto gone = atlas->deleteProfile("scout");
  REQUIRE(gone.ok());
  CHECK(gone->name == "scout");
  CHECK(gone->profile.max_slope_deg == 12);
  CHECK(atlas->profile("scout").error().code == ErrorCode::kNotFound);
  CHECK(atlas->cachedCostGrids() == 3);
  REQUIRE(atlas->deleteProfile("twin").ok());
  CHECK(atlas->cachedCostGrids() == 2);
  REQUIRE(atlas->deleteProfile("other").ok());
  CHECK(atlas->cachedCostGrids() == 1);
  // Refused, naming why, and nothing changed.
  const auto shipped = atlas->deleteProfile("default");
  CHECK(shipped.error().code == ErrorCode::kConflict);
  CHECK(shipped.error().where == "profile");
  CHECK(shipped.error().detail.find("ships with the atlas") != std::string::npos);
  CHECK(atlas->deleteProfile("scout").error().code == ErrorCode::kNotFound);
  CHECK(atlas->deleteProfile("a b").error().code == ErrorCode::kInvalid);
  CHECK(atlas->profile("default").ok());
  CHECK(atlas->cachedCostGrids() == 1);
  const auto all = atlas->profiles();
  REQUIRE(all.ok());
  CHECK(all->size() == 1);
}

namespace {

// submap_heights' (col0, seen_cells) of a submap, or (-1, -1) without a row.
// check's warnings about height grids (a square is also one-way only).
std::size_t heightWarnings(const storage::CheckReport& report) {
  std::size_t n = 0;
  for (const auto& w : report.warnings) n += w.detail.find("height grid") != std::string::npos;
  return n;
}

std::pair<std::int64_t, std::int64_t> heightsRow(const std::string& path, std::int64_t id) {
  const auto row = test::rawRow(
      path, "SELECT col0, seen_cells FROM submap_heights WHERE submap_id = " + std::to_string(id),
      2);
  if (row.empty()) return {-1, -1};
  return {row[0], row[1]};
}

}  // namespace

TEST_CASE(
    "a submap's height grid is stored at ingest and moves with a pose edit, atlas check catches "
    "its damage and open fills a missing one",
    "[backends]") {
  test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  SubmapId id{};
  {
    auto atlas = ta::test::openAtlas(path);
    REQUIRE(atlas.ok());
    id = test::addSquare(**atlas, 1, test::poseAt(0, 0), 6.0).id;
    // The square covers [2, 8] x [-3, 3]: 60 x 60 cells, their edges on
    // the mesh's, so the window may take a row and column more.
    const auto [col0, seen] = heightsRow(path, id.value);
    CHECK((col0 == 19 || col0 == 20));
    CHECK(seen >= 3600);
    CHECK(seen <= 61 * 61);
    REQUIRE((*atlas)->updateSubmapPose(id, test::poseAt(10, 0)).ok());
    CHECK(heightsRow(path, id.value).first == col0 + 100);
    CHECK(heightsRow(path, id.value).second == seen);
    auto report = (*atlas)->check();
    REQUIRE(report.ok());
    CHECK(report->ok());
    CHECK(heightWarnings(*report) == 0);
  }
  test::damageBlob(path, "submap_heights", "heights_zstd", id.value, 3);
  {
    auto atlas = ta::test::openAtlas(path);
    REQUIRE(atlas.ok());
    auto report = (*atlas)->check();
    REQUIRE(report.ok());
    REQUIRE(report->issues.size() == 1);
    CHECK(report->issues[0].where == "submap " + std::to_string(id.value));
    CHECK(report->issues[0].detail == "the height grid fails its checksum");
    auto costs = (*atlas)->costMap(box(10, -4, 20, 4));
    REQUIRE_FALSE(costs.ok());
    CHECK(costs.error().code == ErrorCode::kCorrupt);
  }
  // A submap without a row (stored before schema/0012): its cost map comes
  // from the mesh, check warns, and the next open for writing stores it.
  test::tamper(path, "DELETE FROM submap_heights");
  {
    auto atlas = ta::test::openAtlas(path, {.create = false, .read_only = true});
    REQUIRE(atlas.ok());
    auto costs = (*atlas)->costMap(box(10, -4, 20, 4));
    REQUIRE(costs.ok());
    CHECK(cellAt(costs->grid, 15.05, 0.05).known());
    auto report = (*atlas)->check();
    REQUIRE(report.ok());
    CHECK(report->ok());
    CHECK(heightWarnings(*report) == 1);
  }
  {
    auto atlas = ta::test::openAtlas(path);
    REQUIRE(atlas.ok());
    CHECK(heightsRow(path, id.value).first >= 119);
    auto report = (*atlas)->check();
    REQUIRE(report.ok());
    CHECK(report->ok());
    CHECK(heightWarnings(*report) == 0);
  }
}
