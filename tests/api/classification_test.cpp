#include "ta/api/service.hpp"

#include <array>
#include <string>

#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>

#include "api/api_fixtures.hpp"
#include "storage/fixtures.hpp"

using namespace ta;
using nlohmann::json;
using test::ApiHarness;
using test::problemOf;

namespace {

// n squares of side 1 + (i % 4) m on a line 10 m apart; classes cycle flat,
// hill, obstacles, unclassified; rovers alternate.
std::vector<storage::SubmapRecord> fill(storage::Atlas& atlas, int n) {
  std::vector<storage::SubmapRecord> out;
  for (int i = 0; i < n; ++i) {
    auto rec = test::addSquare(atlas, static_cast<std::uint64_t>(i + 1), test::poseAt(10.0 * i, 0), 1.0 + i % 4,
                               i % 2 ? "rover-2" : "rover-1");
    if (i % 4 != 3) {
      storage::SubmapClass c;
      c.terrain_class = static_cast<TerrainClass>(i % 4);
      c.probability = {0.2, 0.3, 0.5};
      auto classified = atlas.setSubmapClass(rec.id, c);
      REQUIRE(classified.ok());
      rec = *classified;
    }
    out.push_back(rec);
  }
  return out;
}

struct Expected {
  std::array<std::size_t, 4> submaps{};  // flat, hill, obstacles, unclassified
  std::array<double, 4> area_m2{};
};

// The totals worked out from the records directly.
Expected expect(const std::vector<storage::SubmapRecord>& placed, const storage::Box3& box,
                const std::string& rover = {}) {
  Expected e;
  for (const auto& s : placed) {
    if (!s.box_w.intersects(box)) continue;
    if (!rover.empty() && s.rover_id != rover) continue;
    const std::size_t k = s.classification ? static_cast<std::size_t>(s.classification->terrain_class) : 3;
    ++e.submaps[k];
    e.area_m2[k] += s.statistics.projected_area_m2;
  }
  return e;
}

void checkTotals(const json& body, const Expected& e) {
  const char* names[] = {"flat", "hill", "obstacles", "unclassified"};
  std::size_t total = 0;
  for (std::size_t k = 0; k < 4; ++k) {
    INFO(names[k]);
    CHECK(body["classes"][names[k]]["submaps"] == e.submaps[k]);
    CHECK(body["classes"][names[k]]["projected_area_m2"].get<double>() == Approx(e.area_m2[k]).epsilon(1e-12));
    total += e.submaps[k];
  }
  CHECK(body["submaps"] == total);
}

}  // namespace

TEST_CASE("classification counts the submaps meeting the region per class, with their projected areas") {
  ApiHarness api;
  const auto placed = fill(*api.atlas, 24);
  const auto body = api.getJson("/v1/classification?bbox=15,-3,125,3");
  checkTotals(body, expect(placed, storage::Box3::of2d(15, -3, 125, 3)));
  CHECK(body["bbox"] == json::array({15.0, -3.0, 125.0, 3.0}));
  // Squares of 1..4 m: the areas are not all alike, so a mix-up would show.
  CHECK(body["classes"]["hill"]["projected_area_m2"] != body["classes"]["flat"]["projected_area_m2"]);
  CHECK(body["cells"].is_null());
  CHECK(body["cells_note"].is_string());
}

TEST_CASE("classification takes the region query's filters and a 3D box") {
  ApiHarness api;
  const auto placed = fill(*api.atlas, 24);
  const auto rover = api.getJson("/v1/classification?bbox=-5,-5,300,5&rover=rover-2");
  checkTotals(rover, expect(placed, storage::Box3::of2d(-5, -5, 300, 5), "rover-2"));
  const auto hill = api.getJson("/v1/classification?bbox=-5,-5,300,5&class=hill");
  CHECK(hill["classes"]["hill"]["submaps"] == 6);
  CHECK(hill["classes"]["flat"]["submaps"] == 0);
  CHECK(hill["classes"]["unclassified"]["submaps"] == 0);
  // The squares lie at z = 0.
  const auto above = api.getJson("/v1/classification?bbox=-5,-5,300,5,1,2");
  CHECK(above["submaps"] == 0);
  CHECK(above["bbox"].size() == 6);
  const auto early = api.getJson("/v1/classification?bbox=-5,-5,300,5&to=2027-01-15T08:00:05Z");
  CHECK(early["submaps"] == 4);  // captured 08:00:01 .. 08:00:04
}

TEST_CASE("classification of an empty region answers zeros") {
  ApiHarness api;
  fill(*api.atlas, 4);
  const auto body = api.getJson("/v1/classification?bbox=1000,1000,2000,2000");
  CHECK(body["submaps"] == 0);
  for (const char* name : {"flat", "hill", "obstacles", "unclassified"}) {
    CHECK(body["classes"][name]["submaps"] == 0);
    CHECK(body["classes"][name]["projected_area_m2"] == 0.0);
  }
}

TEST_CASE("classification walks every page of a region larger than one page") {
  ApiHarness api;
  const auto placed = fill(*api.atlas, 1010);
  const auto body = api.getJson("/v1/classification?bbox=-5,-5,20000,5");
  checkTotals(body, expect(placed, storage::Box3::of2d(-5, -5, 20000, 5)));
  CHECK(body["submaps"] == 1010);
}

TEST_CASE("classification validates its parameters, naming each") {
  ApiHarness api;
  fill(*api.atlas, 4);
  CHECK(problemOf(api.get("/v1/classification"), 400)["field"] == "bbox");
  CHECK(problemOf(api.get("/v1/classification?bbox=1,2,3"), 400)["field"] == "bbox");
  CHECK(problemOf(api.get("/v1/classification?bbox=5,0,1,1"), 400)["field"] == "bbox");
  CHECK(problemOf(api.get("/v1/classification?bbox=0,0,1,nan"), 400)["field"] == "bbox");
  CHECK(problemOf(api.get("/v1/classification?bbox=0,0,1,1&class=rocky"), 400)["field"] == "class");
  CHECK(problemOf(api.get("/v1/classification?bbox=0,0,1,1&limit=5"), 400)["field"] == "limit");
  CHECK(problemOf(api.get("/v1/classification?bbox=0,0,1,1&cursor=5"), 400)["field"] == "cursor");
  CHECK(problemOf(api.get("/v1/classification?bbox=0,0,1,1&from=yesterday"), 400)["field"] == "from");
  problemOf(api.call("POST", "/v1/classification"), 405);
}
