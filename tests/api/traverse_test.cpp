#include <catch2/catch.hpp>
#include <cmath>
#include <nlohmann/json.hpp>
#include <numbers>

#include "api_fixtures.hpp"

// GET /v1/costmap, GET /v1/route, POST /v1/route/check (api/src/traverse.cpp)
// on flat square submaps: a square of side 6 at poseAt(x, y) covers
// [x + 2, x + 8] x [y - 3, y + 3].

namespace {

using nlohmann::json;
using ta::test::AdminHarness;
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

namespace {

// A ridge across the way from (1, 0) to (11, 0): flat ground over [0, 12] x
// [-7, 7] of W, and over [4, 8] x [-4.5, 4.5] a gable rising 8 deg to 0.28
// m at x = 6. A rover that may climb 45 deg crosses it (its costs there
// about 0.2); one held to 6 deg goes around its ends, over 15 m against 10.
struct Ridge : AdminHarness {
  Ridge() {
    const double tan8 = std::tan(8 * std::numbers::pi / 180);
    ta::test::addMeshed(*atlas, 1, ta::test::poseAt(0, 0),
                        ta::test::heightFieldMeshed(0, 12, -7, 7, 0.25, [&](double x, double y) {
                          const bool on = x >= 4 && x <= 8 && std::abs(y) <= 4.5;
                          return (on ? tan8 * (2 - std::abs(x - 6)) : 0.0) - 0.5;
                        }));
  }
  int put(const std::string& name, const json& body) const {
    return call("PUT", "/v1/profiles/" + name, {{"content-type", "application/json"}}, body.dump())
        .status;
  }
};

json scout(double max_slope_deg) {
  return {{"max_slope_deg", max_slope_deg},
          {"max_step_m", 0.3},
          {"max_roughness_m", 0.15},
          {"radius_m", 0.5},
          {"height_m", 1.0}};
}

}  // namespace

TEST_CASE("GET /v1/profiles lists the shipped default, and PUT stores a profile GET reads back") {
  Ridge api;
  const json all = api.getJson("/v1/profiles");
  REQUIRE(all["profiles"].size() == 1);
  CHECK(all["profiles"][0]["name"] == "default");
  CHECK(all["profiles"][0]["max_slope_deg"] == 20.0);
  CHECK(all["profiles"][0]["version"] == 1);
  const auto put = api.call("PUT", "/v1/profiles/scout", {{"content-type", "application/json"}},
                            scout(12).dump());
  REQUIRE(put.status == 200);
  CHECK(bodyOf(put)["version"] == 1);
  CHECK(bodyOf(put)["wheel_m"] == 0.3);
  const json one = api.getJson("/v1/profiles/scout");
  CHECK(one["max_slope_deg"] == 12.0);
  CHECK(one["max_step_m"] == 0.3);
  json edited = scout(14);
  edited["wheel_m"] = 0.4;
  edited["name"] = "scout";
  REQUIRE(api.put("scout", edited) == 200);
  const json again = api.getJson("/v1/profiles/scout");
  CHECK(again["version"] == 2);
  CHECK(again["max_slope_deg"] == 14.0);
  CHECK(again["wheel_m"] == 0.4);
  CHECK(api.getJson("/v1/profiles")["profiles"].size() == 2);
  CHECK(api.getJson("/v1/costmap?bbox=0,0,1,1&profile=scout")["profile"]["version"] == 2);
}

TEST_CASE("PUT /v1/profiles/{name} is for admins only, operators read profiles") {
  Ridge api;
  const std::string op = api.makeToken("op", ta::storage::Role::kOperator);
  const std::string rover = api.makeToken("rover-1", ta::storage::Role::kRover);
  const auto as = [&](const std::string& bearer) {
    return api
        .callAnonymous(
            "PUT", "/v1/profiles/scout",
            {{"authorization", "Bearer " + bearer}, {"content-type", "application/json"}},
            scout(12).dump())
        .status;
  };
  CHECK(as(op) == 403);
  CHECK(as(rover) == 403);
  CHECK(api.callAnonymous("PUT", "/v1/profiles/scout", {{"content-type", "application/json"}},
                          scout(12).dump())
            .status == 401);
  CHECK(api.getAs(op, "/v1/profiles/default").status == 200);
  CHECK(api.getAs(op, "/v1/profiles").status == 200);
  CHECK(api.getAs(rover, "/v1/profiles").status == 403);
  CHECK(api.getAs(op, "/v1/profiles/scout").status == 404);
  CHECK(as(api.token) == 200);
}

TEST_CASE("PUT /v1/profiles/{name} answers 422 naming a limit out of range, 400 for bad bodies") {
  Ridge api;
  const auto problem = [&](const json& body) {
    const auto r =
        api.call("PUT", "/v1/profiles/scout", {{"content-type", "application/json"}}, body.dump());
    return std::pair{r.status, json::parse(r.body).value("field", std::string())};
  };
  for (const auto& [key, value] :
       {std::pair{"max_slope_deg", 0.0}, std::pair{"max_slope_deg", 90.0},
        std::pair{"max_slope_deg", -5.0}, std::pair{"radius_m", 0.0}, std::pair{"radius_m", -1.0},
        std::pair{"max_step_m", 0.0}, std::pair{"height_m", 11.0}, std::pair{"wheel_m", 0.01}}) {
    json body = scout(12);
    body[key] = value;
    INFO(key << " = " << value);
    CHECK(problem(body) == std::pair{422, std::string(key)});
  }
  json missing = scout(12);
  missing.erase("radius_m");
  CHECK(problem(missing) == std::pair{400, std::string("radius_m")});
  json text = scout(12);
  text["max_step_m"] = "high";
  CHECK(problem(text) == std::pair{400, std::string("max_step_m")});
  json extra = scout(12);
  extra["colour"] = "red";
  CHECK(problem(extra) == std::pair{400, std::string("colour")});
  json other = scout(12);
  other["name"] = "rover";
  CHECK(problem(other) == std::pair{400, std::string("name")});
  CHECK(api.call("PUT", "/v1/profiles/.hidden", {{"content-type", "application/json"}},
                 scout(12).dump())
            .status == 400);
  CHECK(api.call("PUT", "/v1/profiles/scout", {{"content-type", "text/plain"}}, scout(12).dump())
            .status == 415);
  CHECK(api.call("PUT", "/v1/profiles/scout", {{"content-type", "application/json"}}, "{").status ==
        400);
  // Nothing was stored.
  CHECK(api.get("/v1/profiles/scout").status == 404);
  CHECK(api.get("/v1/profiles/a%2Fb").status == 400);
}

TEST_CASE("a route changes when its profile's max_slope_deg is edited") {
  Ridge api;
  const auto route = [&] {
    const auto r = api.get("/v1/route?from=1,0&to=11,0&profile=scout");
    INFO(r.body);
    REQUIRE(r.status == 200);
    return bodyOf(r)["properties"];
  };
  REQUIRE(api.put("scout", scout(45)) == 200);
  const json over = route();
  CHECK(over["length_m"].get<double>() < 10.5);
  CHECK(over["max_slope_deg"].get<double>() > 6);
  CHECK(over["profile_version"] == 1);
  // The same name, a lower limit: the cached costs of version 1 do not answer.
  REQUIRE(api.put("scout", scout(6)) == 200);
  const json around = route();
  CHECK(around["length_m"].get<double>() > 15);
  CHECK(around["max_slope_deg"].get<double>() <= 6);
  CHECK(around["profile_version"] == 2);
  // The straight line is now unsafe for it, naming the slope.
  const auto check = api.call("POST", "/v1/route/check", {{"content-type", "application/json"}},
                              R"({"polyline": [[1, 0], [11, 0]], "profile": "scout"})");
  REQUIRE(check.status == 200);
  CHECK(bodyOf(check)["safe"] == false);
  CHECK_THAT(bodyOf(check)["unsafe"][0]["reason"].get<std::string>(), Catch::Contains("slope"));
  REQUIRE(api.put("scout", scout(45)) == 200);
  CHECK(route()["length_m"].get<double>() < 10.5);
}

TEST_CASE("DELETE /v1/profiles/{name} is for admins, refuses the default, and ends its costs") {
  Ridge api;
  const std::string op = api.makeToken("op", ta::storage::Role::kOperator);
  REQUIRE(api.put("scout", scout(45)) == 200);
  const auto route = [&] { return api.get("/v1/route?from=1,0&to=11,0&profile=scout"); };
  REQUIRE(route().status == 200);
  REQUIRE(api.atlas->cachedCostGrids() == 1);
  CHECK(api.callAnonymous("DELETE", "/v1/profiles/scout", {{"authorization", "Bearer " + op}}, "")
            .status == 403);
  CHECK(api.callAnonymous("DELETE", "/v1/profiles/scout", {}, "").status == 401);
  CHECK(api.getJson("/v1/profiles/scout")["version"] == 1);
  const auto deleted = api.call("DELETE", "/v1/profiles/scout");
  CHECK(deleted.status == 204);
  CHECK(deleted.body.empty());
  // Its cached costs are gone, and nothing naming it is answered from them.
  CHECK(api.atlas->cachedCostGrids() == 0);
  for (const auto& r :
       {route(), api.get("/v1/costmap?bbox=0,0,1,1&profile=scout"), api.get("/v1/profiles/scout"),
        api.call("POST", "/v1/route/check", {{"content-type", "application/json"}},
                 R"({"polyline": [[1, 0], [11, 0]], "profile": "scout"})")}) {
    CHECK(r.status == 404);
    CHECK(bodyOf(r)["field"] == "profile");
  }
  // The same name made again with a lower limit routes by the new limit.
  REQUIRE(api.put("scout", scout(6)) == 200);
  const auto again = route();
  REQUIRE(again.status == 200);
  CHECK(bodyOf(again)["properties"]["length_m"].get<double>() > 15);
  CHECK(bodyOf(again)["properties"]["profile_version"] == 1);
  const auto absent = api.call("DELETE", "/v1/profiles/rover");
  CHECK(absent.status == 404);
  CHECK(bodyOf(absent)["field"] == "profile");
  const auto shipped = api.call("DELETE", "/v1/profiles/default");
  CHECK(shipped.status == 409);
  CHECK(bodyOf(shipped)["field"] == "profile");
  CHECK_THAT(bodyOf(shipped)["detail"].get<std::string>(), Catch::Contains("ships with the atlas"));
  CHECK(api.call("DELETE", "/v1/profiles/a%2Fb").status == 400);
  CHECK(api.getJson("/v1/profiles")["profiles"].size() == 2);
}
