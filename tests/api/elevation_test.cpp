#include <catch2/catch.hpp>
#include <cmath>
#include <nlohmann/json.hpp>

#include "api/api_fixtures.hpp"
#include "storage/fixtures.hpp"
#include "ta/api/service.hpp"
#include "ta/core/dem_grid.hpp"

using namespace ta;
using nlohmann::json;
using test::ApiHarness;
using test::problemOf;

namespace {

// A 100 m x 100 m DEM around W's origin, 1.5 m high everywhere.
ta::DemGrid flatDem() {
  ta::DemGrid g;
  g.x0_m = -50;
  g.y0_m = -50;
  g.cell_m = 10;
  g.ncols = 10;
  g.nrows = 10;
  g.heights_m.assign(100, 1.5f);
  return g;
}

api::Response post(const ApiHarness& api, const std::string& body,
                   const std::string& content_type = "application/json") {
  return api.call("POST", "/v1/elevation", {{"content-type", content_type}}, body);
}

}  // namespace

TEST_CASE("a single elevation names its source: a submap, the DEM or unknown") {
  ApiHarness api;
  // The square covers W x 2..3, y -0.5..0.5 at z = 0.
  const auto rec = test::addSquare(*api.atlas, 1, test::poseAt(0, 0));
  const auto on = api.getJson("/v1/elevation?x=2.5&y=0.1");
  CHECK(on["x"] == 2.5);
  CHECK(on["y"] == 0.1);
  CHECK(on["source"] == "submap");
  CHECK(on["submap_id"] == rec.id.value);
  CHECK(std::abs(on["z_m"].get<double>()) < 0.002);

  const auto nowhere = api.getJson("/v1/elevation?x=30&y=30");
  CHECK(nowhere["source"] == "unknown");
  CHECK(nowhere["z_m"].is_null());
  CHECK(nowhere["submap_id"].is_null());

  REQUIRE(api.atlas->importDem(flatDem(), "test").ok());
  const auto dem = api.getJson("/v1/elevation?x=30&y=30");
  CHECK(dem["source"] == "dem");
  CHECK(dem["z_m"] == 1.5);
  CHECK(dem["submap_id"].is_null());
  // The submap still wins where it covers.
  CHECK(api.getJson("/v1/elevation?x=2.5&y=0.1")["source"] == "submap");
}

TEST_CASE("bad single elevation parameters answer 400 naming x or y") {
  const ApiHarness api;
  const std::pair<const char*, const char*> cases[] = {
      {"y=1", "x"},         {"x=1", "y"},       {"x=&y=1", "x"},
      {"x=1&y=abc", "y"},   {"x=nan&y=1", "x"}, {"x=1&y=-inf", "y"},
      {"x=1e400&y=1", "x"}, {"x=1,2&y=1", "x"}, {"x=1&y=1&z=0", "z"},
  };
  for (const auto& [query, field] : cases) {
    INFO(query);
    CHECK(problemOf(api.get(std::string("/v1/elevation?") + query), 400)["field"] == field);
  }
}

TEST_CASE("a batch of elevations answers each point in order") {
  ApiHarness api;
  const auto rec = test::addSquare(*api.atlas, 1, test::poseAt(0, 0));
  REQUIRE(api.atlas->importDem(flatDem(), "test").ok());
  const auto r = post(api, R"({"points": [[2.5, 0.1], [30, 30], [500, 500], [-2e1, 1.0]]})",
                      "Application/JSON; charset=utf-8");
  INFO(r.body);
  REQUIRE(r.status == 200);
  const auto results = json::parse(r.body)["results"];
  REQUIRE(results.size() == 4);
  CHECK(results[0]["source"] == "submap");
  CHECK(results[0]["submap_id"] == rec.id.value);
  CHECK(results[1]["source"] == "dem");
  CHECK(results[1]["z_m"] == 1.5);
  CHECK(results[2]["source"] == "unknown");
  CHECK(results[3]["x"] == -20.0);
  CHECK(results[3]["y"] == 1.0);
  CHECK(results[3]["source"] == "dem");

  const auto empty = post(api, R"({"points": []})");
  REQUIRE(empty.status == 200);
  CHECK(json::parse(empty.body)["results"].empty());
}

TEST_CASE("a batch holds at most 10,000 points") {
  ApiHarness api;
  REQUIRE(api.atlas->importDem(flatDem(), "test").ok());
  auto bodyOf = [](std::size_t n) {
    std::string body = R"({"points": [)";
    for (std::size_t i = 0; i < n; ++i) body += (i ? ",[" : "[") + std::to_string(i % 90) + ",1]";
    return body + "]}";
  };
  const auto full = post(api, bodyOf(api::kMaxElevationPoints));
  REQUIRE(full.status == 200);
  CHECK(json::parse(full.body)["results"].size() == api::kMaxElevationPoints);
  CHECK(problemOf(post(api, bodyOf(api::kMaxElevationPoints + 1)), 400)["field"] == "points");
}

TEST_CASE("JSON nested too deep is refused before it is parsed") {
  const ApiHarness api;
  const std::string deep = R"({"points": )" + std::string(40, '[') + std::string(40, ']') + "}";
  CHECK(problemOf(post(api, deep), 400)["field"] == "body");
  // Far deeper than any stack would survive if it were parsed recursively.
  const std::string bomb = std::string(1'000'000, '[') + std::string(1'000'000, ']');
  CHECK(problemOf(post(api, bomb), 400)["field"] == "body");
  const std::string objects = [] {
    std::string s;
    for (int i = 0; i < 100; ++i) s += R"({"a":)";
    return s + "1" + std::string(100, '}');
  }();
  CHECK(problemOf(post(api, objects), 400)["field"] == "body");
}

TEST_CASE("every bad batch body answers 4xx naming its field") {
  const ApiHarness api;
  const std::pair<const char*, const char*> cases[] = {
      {"", "body"},
      {"{", "body"},
      {"not json", "body"},
      {R"({"points": [[1, 2]]} trailing)", "body"},
      {"[]", "body"},
      {"42", "body"},
      {"{}", "points"},
      {R"({"points": null})", "points"},
      {R"({"points": {"x": 1}})", "points"},
      {R"({"points": [[1, 2], [3]]})", "points[1]"},
      {R"({"points": [[1, 2, 3]]})", "points[0]"},
      {R"({"points": [1, 2]})", "points[0]"},
      {R"({"points": [[1, "2"]]})", "points[0][1]"},
      {R"({"points": [[null, 2]]})", "points[0][0]"},
      {R"({"points": [[1e400, 2]]})", "points[0][0]"},  // named by the parser
      {R"({"points": [[true, 2]]})", "points[0][0]"},
      {R"({"points": [[1, 2]], "srs": "W"})", "srs"},
  };
  for (const auto& [body, field] : cases) {
    INFO(body);
    const auto r = post(api, body);
    CHECK(r.status == 400);
    CHECK(r.content_type == "application/problem+json");
    CHECK(json::parse(r.body)["field"] == field);
  }
  CHECK(problemOf(post(api, R"({"points": []})", "text/plain"), 415)["field"] == "content-type");
  CHECK(problemOf(api.call("POST", "/v1/elevation", {}, R"({"points": []})"), 415)["field"] ==
        "content-type");
  CHECK(problemOf(api.call("POST", "/v1/elevation?x=1", {{"content-type", "application/json"}},
                           R"({"points": []})"),
                  400)["field"] == "x");
}
