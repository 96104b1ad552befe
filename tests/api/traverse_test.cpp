#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "api_fixtures.hpp"

// GET /v1/costmap, GET /v1/route, POST /v1/route/check (api/src/traverse.cpp)
// on flat square submaps: a square of side 6 at poseAt(x, y) covers
// [x + 2, x + 8] x [y - 3, y + 3].

namespace {

using nlohmann::json;
using ta::test::ApiHarness;

struct TwoSquares : ApiHarness {
  TwoSquares() {
    ta::test::addSquare(*atlas, 1, ta::test::poseAt(0, 0), 6.0);
    ta::test::addSquare(*atlas, 2, ta::test::poseAt(5, 0), 6.0);
  }
};

json bodyOf(const ta::api::Response& r) {
  return json::parse(r.body);
}

}  // namespace

TEST_CASE("GET /v1/costmap answers the box's costs, free on the submaps and null off them") {
  TwoSquares api;
  const auto r = api.call("GET", "/v1/costmap?bbox=0,-4,16,4&cell_m=1");
  REQUIRE(r.status == 200);
  const json j = bodyOf(r);
  CHECK(j["cols"] == 16);
  CHECK(j["rows"] == 8);
  CHECK(j["submaps"] == 2);
  CHECK(j["profile"]["name"] == "default");
  // The cell [5, 6) x [0, 1), row 4 from the south: free.
  CHECK(j["cost"][4 * 16 + 5].get<double>() < 0.05);
  // [0, 1) x [0, 1): no submap.
  CHECK(j["cost"][4 * 16 + 0].is_null());
  const auto tiff = api.call("GET", "/v1/costmap?bbox=0,-4,16,4&cell_m=1&format=tiff");
  REQUIRE(tiff.status == 200);
  CHECK(tiff.content_type == "image/tiff; application=geotiff");
  CHECK(tiff.body.substr(0, 2) == "II");
}

TEST_CASE("GET /v1/costmap refuses a missing or bad box, a bad cell size, format or profile") {
  TwoSquares api;
  CHECK(api.call("GET", "/v1/costmap").status == 400);
  CHECK(api.call("GET", "/v1/costmap?bbox=4,0,0,1").status == 400);
  CHECK(api.call("GET", "/v1/costmap?bbox=0,0,1,1&cell_m=0.15").status == 400);
  CHECK(api.call("GET", "/v1/costmap?bbox=0,0,1,1&format=png").status == 400);
  CHECK(api.call("GET", "/v1/costmap?bbox=0,0,1,1&profile=a/b").status == 400);
  const auto missing = api.call("GET", "/v1/costmap?bbox=0,0,1,1&profile=scout");
  CHECK(missing.status == 404);
  CHECK(bodyOf(missing)["field"] == "profile");
  CHECK(api.call("GET", "/v1/costmap?bbox=0,0,1000,1000").status == 413);
  CHECK(api.call("GET", "/v1/costmap?bbox=0,0,1,1&colour=red").status == 400);
}

TEST_CASE("GET /v1/route answers a GeoJSON LineString that POST /v1/route/check finds safe") {
  TwoSquares api;
  const auto r = api.call("GET", "/v1/route?from=3,0&to=12,0.5");
  REQUIRE(r.status == 200);
  const json j = bodyOf(r);
  CHECK(j["type"] == "Feature");
  CHECK(j["geometry"]["type"] == "LineString");
  REQUIRE(j["geometry"]["coordinates"].size() >= 2);
  CHECK(j["properties"]["length_m"].get<double>() == Approx(std::hypot(9.0, 0.5)));
  CHECK(j["properties"]["unknown_share"] == 0.0);
  const json check_body = {{"polyline", j["geometry"]["coordinates"]}};
  const auto check = api.call("POST", "/v1/route/check", {{"content-type", "application/json"}},
                              check_body.dump());
  REQUIRE(check.status == 200);
  CHECK(bodyOf(check)["safe"] == true);
}

TEST_CASE("GET /v1/route answers 422 naming why there is no route, and refuses bad input") {
  TwoSquares api;
  const auto outside = api.call("GET", "/v1/route?from=3,0&to=40,0");
  REQUIRE(outside.status == 422);
  CHECK(bodyOf(outside)["field"] == "route.outside");
  // Inside the squares' boxes' span, on ground none saw.
  ta::test::addSquare(*api.atlas, 3, ta::test::poseAt(0, 10), 6.0);
  const auto unknown = api.call("GET", "/v1/route?from=3,0&to=3,5");
  REQUIRE(unknown.status == 422);
  CHECK(bodyOf(unknown)["field"] == "route.unknown");
  CHECK(api.call("GET", "/v1/route?from=3,0").status == 400);
  CHECK(api.call("GET", "/v1/route?from=3&to=4,0").status == 400);
  CHECK(api.call("GET", "/v1/route?from=3,0&to=4,0&unknown=maybe").status == 400);
  CHECK(api.call("GET", "/v1/route?from=3,0&to=4,0&unknown=cost:1.5").status == 400);
  CHECK(api.call("GET", "/v1/route?from=3,0&to=4,0&unknown=cost:0.5").status == 200);
}

TEST_CASE("POST /v1/route/check names the unsafe stretch and refuses malformed bodies") {
  TwoSquares api;
  const auto r = api.call("POST", "/v1/route/check", {{"content-type", "application/json"}},
                          R"({"polyline": [[3, 0], [3, 6]], "unknown": "forbid"})");
  REQUIRE(r.status == 200);
  const json j = bodyOf(r);
  CHECK(j["safe"] == false);
  REQUIRE_FALSE(j["unsafe"].empty());
  CHECK(j["unsafe"].back()["reason"] == "unknown");
  const auto post = [&](const std::string& body) {
    return api.call("POST", "/v1/route/check", {{"content-type", "application/json"}}, body).status;
  };
  CHECK(post("[]") == 400);
  CHECK(post("{") == 400);
  CHECK(post(R"({"polyline": [[3, 0]]})") == 400);
  CHECK(post(R"({"polyline": [[3, 0], [3]]})") == 400);
  CHECK(post(R"({"polyline": [[3, 0], [4, 0]], "half_width_m": "wide"})") == 400);
  CHECK(post(R"({"polyline": [[3, 0], [4, 0]], "half_width_m": 99})") == 400);
  CHECK(post(R"({"polyline": [[3, 0], [4, 0]], "colour": 1})") == 400);
  CHECK(post(R"({"polyline": [[3, 0], [4, 0]], "profile": "scout"})") == 404);
  CHECK(api.call("POST", "/v1/route/check", {{"content-type", "text/plain"}}, "{}").status == 415);
}
