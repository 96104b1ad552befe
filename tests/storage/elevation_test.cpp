#include <catch2/catch.hpp>

#include "fixtures.hpp"
#include "ta/core/dem_grid.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/export.hpp"
#include "ta/storage/ingest.hpp"

using namespace ta;
using storage::Atlas;
using storage::ElevationSource;

namespace {

ta::DemGrid planeDem() {
  ta::DemGrid g;
  g.x0_m = -10;
  g.y0_m = -10;
  g.cell_m = 2;
  g.ncols = 300;  // more than one tile wide
  g.nrows = 20;
  g.heights_m.resize(g.ncols * g.nrows);
  for (std::size_t r = 0; r < g.nrows; ++r) {
    for (std::size_t c = 0; c < g.ncols; ++c) {
      const double x = g.x0_m + (static_cast<double>(c) + 0.5) * g.cell_m;
      const double y = g.y0_m + (static_cast<double>(r) + 0.5) * g.cell_m;
      g.heights_m[r * g.ncols + c] = static_cast<float>(0.01 * x + 0.02 * y + 3);
    }
  }
  return g;
}

}  // namespace

TEST_CASE("the coarse DEM round-trips through the atlas in tiles", "[backends]") {
  auto atlas = ta::test::openAtlas(":memory:");
  REQUIRE(atlas.ok());
  CHECK_FALSE((*atlas)->dem()->has_value());
  auto g = planeDem();
  g.heights_m[5] = NAN;
  REQUIRE((*atlas)->importDem(g, "plane.asc").ok());
  auto back = (*atlas)->dem();
  REQUIRE(back.ok());
  REQUIRE(back->has_value());
  CHECK((*back)->ncols == g.ncols);
  CHECK((*back)->nrows == g.nrows);
  CHECK((*back)->x0_m == g.x0_m);
  CHECK((*back)->cell_m == g.cell_m);
  CHECK(std::isnan((*back)->heights_m[5]));
  for (std::size_t i = 0; i < g.heights_m.size(); ++i) {
    if (i != 5) REQUIRE((*back)->heights_m[i] == g.heights_m[i]);
  }
  auto info = (*atlas)->demInfo();
  REQUIRE(info->has_value());
  CHECK((*info)->source == "plane.asc");
  // A bad grid is refused and the stored one stays.
  ta::DemGrid bad = g;
  bad.cell_m = -1;
  CHECK_FALSE((*atlas)->importDem(bad, "bad").ok());
  CHECK((*atlas)->demInfo()->value().source == "plane.asc");
}

TEST_CASE("elevation comes from the finest covering submap, then the DEM, else is unknown",
          "[backends]") {
  auto opened = ta::test::openAtlas(":memory:");
  REQUIRE(opened.ok());
  Atlas& atlas = **opened;
  CHECK(atlas.elevationAt(0, 0)->source == ElevationSource::kUnknown);
  REQUIRE(atlas.importDem(planeDem(), "plane").ok());

  auto dem = atlas.elevationAt(1, 1);
  REQUIRE(dem.ok());
  CHECK(dem->source == ElevationSource::kDem);
  CHECK(dem->z_m == Approx(0.01 + 0.02 + 3).margin(1e-5));
  CHECK(atlas.elevationAt(5000, 0)->source == ElevationSource::kUnknown);

  // A coarse square (10 m) and a fine one (1 m) over the same spot: both
  // 2 triangles, so the 1 m one is finer. The squares lie 0.5 m below the
  // sensor (z = pose z - 0.5).
  const auto coarse = test::addSquare(atlas, 1, test::poseAt(0, 0, 1.5), 10.0);
  const auto fine = test::addSquare(atlas, 2, test::poseAt(0, 0, 2.5), 1.0);
  auto e = atlas.elevationAt(2.5, 0.1);
  REQUIRE(e.ok());
  CHECK(e->source == ElevationSource::kSubmap);
  REQUIRE(e->submap);
  CHECK(*e->submap == fine.id);
  CHECK(e->z_m == Approx(2.0).margin(1e-4));
  // Outside the fine one, inside the coarse one.
  auto c = atlas.elevationAt(8, 3);
  CHECK(c->source == ElevationSource::kSubmap);
  CHECK(*c->submap == coarse.id);
  CHECK(c->z_m == Approx(1.0).margin(1e-4));
  // A pose update is seen at once (the mesh cache is keyed by version).
  REQUIRE(atlas.updateSubmapPose(fine.id, test::poseAt(100, 0, 2.5)).ok());
  CHECK(*atlas.elevationAt(2.5, 0.1)->submap == coarse.id);
  CHECK(atlas.elevationAt(NAN, 0).error().where == "x");
}

TEST_CASE("on equal triangles elevation takes the latest capture, not the highest id",
          "[backends]") {
  auto opened = ta::test::openAtlas(":memory:");
  REQUIRE(opened.ok());
  Atlas& atlas = **opened;
  // Stored first, captured later (tinyScan's time grows with its number).
  const auto later = test::addSquare(atlas, 2, test::poseAt(0, 0, 1.5), 4.0);
  const auto earlier = test::addSquare(atlas, 1, test::poseAt(0, 0, 2.5), 4.0);
  REQUIRE(later.id.value < earlier.id.value);
  REQUIRE(later.captured_at_ms > earlier.captured_at_ms);
  auto e = atlas.elevationAt(3.3, 0.2);
  REQUIRE(e.ok());
  REQUIRE(e->submap);
  CHECK(*e->submap == later.id);
  CHECK(e->z_m == Approx(1.0).margin(1e-4));
}

TEST_CASE("elevation, the fused DEM and the class map give each cell centre to the same submap",
          "[backends]") {
  auto opened = ta::test::openAtlas(":memory:");
  REQUIRE(opened.ok());
  Atlas& atlas = **opened;
  // An old fine square inside a newer coarse one, and a newer equal pair.
  test::addSquare(atlas, 1, test::poseAt(0, 0, 1.5), 4.0);  // x 2..6, y -2..2, fine, oldest
  test::addSquare(atlas, 5, test::poseAt(0, 0, 0.5), 8.0);  // x 2..10, y -4..4, coarse, newest
  test::addSquare(atlas, 3, test::poseAt(0, 8, 0.5), 4.0);  // x 2..6, y 6..10
  test::addSquare(atlas, 4, test::poseAt(0, 8, 0.7), 4.0);  // the same, newer
  storage::ClassMapQuery q;
  q.region.box = storage::Box3::of2d(0, -6, 12, 12);
  auto answer = atlas.classMap(q);
  REQUIRE(answer.ok());
  const auto& map = answer->map;
  storage::FusedDemRequest request{
      map.grid.x0_m, map.grid.y0_m, map.grid.x0_m + map.grid.cell_m * map.grid.cols,
      map.grid.y0_m + map.grid.cell_m * map.grid.rows, map.grid.cell_m};
  auto fused = storage::fuseDem(atlas, request);
  REQUIRE(fused.ok());
  REQUIRE(fused->grid.ncols == map.grid.cols);
  REQUIRE(fused->grid.nrows == map.grid.rows);
  std::size_t agreed = 0;
  bool fine_won = false;
  for (std::size_t r = 0; r < map.grid.rows; ++r) {
    for (std::size_t c = 0; c < map.grid.cols; ++c) {
      const std::size_t k = r * map.grid.cols + c;
      const double x = map.grid.x0_m + (static_cast<double>(c) + 0.5) * map.grid.cell_m;
      const double y = map.grid.y0_m + (static_cast<double>(r) + 0.5) * map.grid.cell_m;
      auto e = atlas.elevationAt(x, y);
      REQUIRE(e.ok());
      INFO("cell centre " << x << ", " << y);
      if (e->source != ElevationSource::kSubmap) {
        CHECK(fused->source[k] != storage::CellSource::kSubmap);
        continue;
      }
      CHECK(map.source[k] == e->submap->value);
      CHECK(fused->grid.heights_m[k] == Approx(e->z_m).margin(1e-5));
      fine_won = fine_won || e->submap->value == 1;
      ++agreed;
    }
  }
  // The coarse square's 16 cells of 2 m (4 of them won by the older fine one) and the pair's 4.
  CHECK(agreed == 20);
  CHECK(fine_won);
}
