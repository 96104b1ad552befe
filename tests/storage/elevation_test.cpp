#include <catch2/catch.hpp>

#include "fixtures.hpp"
#include "ta/core/dem_grid.hpp"
#include "ta/storage/atlas.hpp"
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

TEST_CASE("the coarse DEM round-trips through the atlas in tiles") {
  auto atlas = Atlas::open(":memory:");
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

TEST_CASE("elevation comes from the finest covering submap, then the DEM, else is unknown") {
  auto opened = Atlas::open(":memory:");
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
