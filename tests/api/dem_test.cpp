#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <string>

#include "api/api_fixtures.hpp"
#include "storage/fixtures.hpp"
#include "support/temp_dir.hpp"
#include "ta/api/service.hpp"
#include "ta/formats/esri_grid.hpp"

using ta::test::ApiHarness;
using ta::test::problemOf;

namespace {

using ta::test::headerOf;

// 3 x 2 cells with a nodata hole and heights that need every digit.
ta::DemGrid holedGrid() {
  ta::DemGrid g;
  g.x0_m = -12.25;
  g.y0_m = 3.125;
  g.cell_m = 0.5;
  g.ncols = 3;
  g.nrows = 2;
  g.heights_m = {1.f, 2.5f, std::numeric_limits<float>::quiet_NaN(), 0.1f, -3.75f, 1234.567f};
  return g;
}

}  // namespace

TEST_CASE(
    "GET /v1/dem answers the stored DEM as an ESRI ASCII grid that reads back cell for cell") {
  const ApiHarness api;
  const auto grid = holedGrid();
  REQUIRE(api.atlas->importDem(grid, "test.asc").ok());
  const auto r = api.get("/v1/dem");
  INFO(r.body);
  REQUIRE(r.status == 200);
  CHECK(r.content_type == "text/plain; charset=utf-8");
  const auto back = ta::formats::parseEsriAscii(r.body);
  REQUIRE(back.ok());
  CHECK(back->x0_m == grid.x0_m);
  CHECK(back->y0_m == grid.y0_m);
  CHECK(back->cell_m == grid.cell_m);
  CHECK(back->ncols == grid.ncols);
  CHECK(back->nrows == grid.nrows);
  REQUIRE(back->heights_m.size() == grid.heights_m.size());
  for (std::size_t i = 0; i < grid.heights_m.size(); ++i) {
    INFO(i);
    if (std::isnan(grid.heights_m[i])) {
      CHECK(std::isnan(back->heights_m[i]));
    } else {
      CHECK(back->heights_m[i] == grid.heights_m[i]);
    }
  }
}

TEST_CASE("GET /v1/dem revalidates with its ETag, which changes with the DEM") {
  const ApiHarness api;
  REQUIRE(api.atlas->importDem(holedGrid(), "a.asc").ok());
  const auto first = api.get("/v1/dem");
  const std::string etag = headerOf(first, "ETag");
  REQUIRE_FALSE(etag.empty());
  const auto same = api.call("GET", "/v1/dem", {{"if-none-match", etag}});
  CHECK(same.status == 304);
  CHECK(same.body.empty());

  auto other = holedGrid();
  other.heights_m[0] = 2.f;
  REQUIRE(api.atlas->importDem(other, "b.asc").ok());
  const auto changed = api.call("GET", "/v1/dem", {{"if-none-match", etag}});
  CHECK(changed.status == 200);
  CHECK(headerOf(changed, "ETag") != etag);
}

TEST_CASE("GET /v1/dem is 404 without a DEM, needs a reader's token and takes no parameters") {
  const ApiHarness api;
  const auto none = problemOf(api.get("/v1/dem"), 404);
  CHECK(none["field"] == "dem");
  REQUIRE(api.atlas->importDem(holedGrid(), "a.asc").ok());
  problemOf(api.callAnonymous("GET", "/v1/dem"), 401);
  CHECK(problemOf(api.get("/v1/dem?x=1"), 400)["field"] == "x");
  ta::api::ServiceOptions anonymous;
  anonymous.allow_anonymous_reads = true;
  const ApiHarness open(anonymous);
  REQUIRE(open.atlas->importDem(holedGrid(), "a.asc").ok());
  CHECK(open.callAnonymous("GET", "/v1/dem").status == 200);
}

TEST_CASE("a damaged DEM tile answers 500 problem+json naming the tile, never a height") {
  ta::test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  {
    auto atlas = ta::storage::Atlas::open(path);
    REQUIRE(atlas.ok());
    REQUIRE((*atlas)->importDem(holedGrid(), "holed.asc").ok());
  }
  // The high byte of cell (1, 0)'s 2.5 m: 0x40 ^ 0x5a makes it about 1.5e-36 m.
  ta::test::flipDemTileByte(path, 0, 0, 4 * 1 + 3);
  auto atlas = ta::storage::Atlas::open(path);
  REQUIRE(atlas.ok());
  const ta::api::Service service({"test", path}, **atlas);
  const auto token = ta::storage::generateToken();
  REQUIRE(token.ok());
  REQUIRE((*atlas)
              ->addToken("ops", ta::storage::Role::kOperator, ta::storage::tokenDigest(*token))
              .ok());
  for (const std::string target : {"/v1/dem", "/v1/elevation?x=-11.5&y=3.3"}) {
    INFO(target);
    ta::api::Request req;
    req.method = "GET";
    req.target = target;
    req.headers = {{"authorization", "Bearer " + *token}};
    const auto body = problemOf(service.handle(req), 500);
    CHECK(body["title"] == "corrupt");
    CHECK(body["field"] == "dem tile (0, 0)");
    CHECK(body["detail"] == "heights fail their checksum");
  }
}
