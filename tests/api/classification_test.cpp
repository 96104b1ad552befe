#include <algorithm>
#include <array>
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>
#include <string>

#include "api/api_fixtures.hpp"
#include "storage/fixtures.hpp"
#include "ta/api/service.hpp"
#include "ta/terrain/classify.hpp"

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
    auto rec = test::addSquare(atlas, static_cast<std::uint64_t>(i + 1), test::poseAt(10.0 * i, 0),
                               1.0 + i % 4, i % 2 ? "rover-2" : "rover-1");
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
};

// The submap counts worked out from the records directly.
Expected expect(const std::vector<storage::SubmapRecord>& placed, const storage::Box3& box,
                const std::string& rover = {}) {
  Expected e;
  for (const auto& s : placed) {
    if (!s.box_w.intersects(box)) continue;
    if (!rover.empty() && s.rover_id != rover) continue;
    const std::size_t k =
        s.classification ? static_cast<std::size_t>(s.classification->terrain_class) : 3;
    ++e.submaps[k];
  }
  return e;
}

// Counts per class from the records; areas per class the class map's sums,
// exactly (each cell once by the per-cell rule), so none for unclassified
// where the cell classifier labels every cell.
void checkTotals(const json& body, const Expected& e) {
  const char* names[] = {"flat", "hill", "obstacles", "unclassified"};
  REQUIRE(body["cells"].is_object());
  std::size_t total = 0;
  for (std::size_t k = 0; k < 4; ++k) {
    INFO(names[k]);
    CHECK(body["classes"][names[k]]["submaps"] == e.submaps[k]);
    const double area = body["classes"][names[k]]["projected_area_m2"].get<double>();
    CHECK(area == (k < 3 ? body["cells"]["areas_m2"][names[k]].get<double>() : 0.0));
    total += e.submaps[k];
  }
  CHECK(body["submaps"] == total);
  CHECK(body["unclassified"] == e.submaps[3]);
}

}  // namespace

TEST_CASE(
    "classification counts the submaps meeting the region per class, with the area of its cells") {
  ApiHarness api;
  const auto placed = fill(*api.atlas, 24);
  const auto body = api.getJson("/v1/classification?bbox=15,-3,125,3");
  checkTotals(body, expect(placed, storage::Box3::of2d(15, -3, 125, 3)));
  CHECK(body["bbox"] == json::array({15.0, -3.0, 125.0, 3.0}));
  double area = 0;
  for (const char* name : {"flat", "hill", "obstacles"})
    area += body["classes"][name]["projected_area_m2"].get<double>();
  CHECK(area == 4.0 * body["cells"]["observed_cells"].get<double>());
  CHECK(area > 0);
  CHECK_FALSE(body.contains("cells_note"));
}

TEST_CASE("classification counts ground that overlapping submaps share once") {
  ApiHarness api;
  // Five 4 m squares on the same ground, the same class: summing whole
  // submaps would give 80 m2 of a 16 m2 patch.
  for (std::uint64_t n = 1; n <= 5; ++n) {
    auto rec = test::addSquare(*api.atlas, n, test::poseAt(0, 0), 4.0);
    storage::SubmapClass c;
    c.terrain_class = TerrainClass::kFlat;
    c.probability = {0.8, 0.1, 0.1};
    REQUIRE(api.atlas->setSubmapClass(rec.id, c).ok());
  }
  const auto body = api.getJson("/v1/classification?bbox=0,-4,8,4");
  CHECK(body["classes"]["flat"]["submaps"] == 5);
  double area = 0;
  for (const char* name : {"flat", "hill", "obstacles", "unclassified"})
    area += body["classes"][name]["projected_area_m2"].get<double>();
  // The square spans x 2..6, y -2..2: at most the 3 x 2 cells of 2 m it touches, 6 x 4 m2.
  CHECK(area > 0);
  CHECK(area <= 24.0);
  CHECK(area == 4.0 * body["cells"]["observed_cells"].get<double>());
  // Without the class map in the answer the areas stay the same.
  const auto totals = api.getJson("/v1/classification?bbox=0,-4,8,4&cells=false");
  CHECK(totals["cells"].is_null());
  CHECK(totals["classes"] == body["classes"]);
}

TEST_CASE(
    "classification returns the class map of the region's ground cells with per-class areas") {
  ApiHarness api;
  fill(*api.atlas, 24);
  const auto body = api.getJson("/v1/classification?bbox=15,-3,125,3");
  const json& cells = body["cells"];
  REQUIRE(cells.is_object());
  CHECK(cells["model_version"] == 1);  // the default model of a fresh atlas
  CHECK(cells["cell_m"] == 2.0);
  // Aligned on whole cells: x 14..126, y -4..4.
  CHECK(cells["origin_m"] == json::array({14.0, -4.0}));
  CHECK(cells["width"] == 56);
  CHECK(cells["height"] == 4);
  CHECK(cells["legend"] == json::array({"flat", "hill", "obstacles"}));
  REQUIRE(cells["classes"].size() == 56 * 4);
  REQUIRE(cells["probabilities"].size() == 56 * 4);
  std::size_t observed = 0;
  std::array<double, 3> area{};
  for (std::size_t i = 0; i < cells["classes"].size(); ++i) {
    const json& c = cells["classes"][i];
    const json& p = cells["probabilities"][i];
    CHECK(c.is_null() == p.is_null());
    if (c.is_null()) continue;
    ++observed;
    const int k = c.get<int>();
    REQUIRE((k >= 0 && k < 3));
    area[static_cast<std::size_t>(k)] += 4.0;
    CHECK(p[0].get<double>() + p[1].get<double>() + p[2].get<double>() == Approx(1.0).margin(2e-4));
  }
  // The squares (1 to 4 m, 2 m ahead of their sensors at x = 10 i) cover some cells, not all.
  CHECK(observed > 5);
  CHECK(observed < 56 * 4);
  CHECK(cells["observed_cells"] == observed);
  CHECK(cells["areas_m2"]["flat"].get<double>() == Approx(area[0]));
  CHECK(cells["areas_m2"]["hill"].get<double>() == Approx(area[1]));
  CHECK(cells["areas_m2"]["obstacles"].get<double>() == Approx(area[2]));
  CHECK(cells["submaps"] == body["submaps"]);

  const auto coarse = api.getJson("/v1/classification?bbox=15,-3,125,3&cell_m=4");
  CHECK(coarse["cells"]["cell_m"] == 4.0);
  CHECK(coarse["cells"]["width"] == 29);  // x 12..128
  const auto totals = api.getJson("/v1/classification?bbox=15,-3,125,3&cells=false");
  CHECK(totals["cells"].is_null());
  CHECK(totals["submaps"] == body["submaps"]);
}

TEST_CASE("classification checks its class-map parameters, naming each") {
  ApiHarness api;
  fill(*api.atlas, 4);
  CHECK(problemOf(api.get("/v1/classification?bbox=0,0,10,10&cell_m=0.1"), 400)["field"] ==
        "cell_m");
  CHECK(problemOf(api.get("/v1/classification?bbox=0,0,10,10&cell_m=two"), 400)["field"] ==
        "cell_m");
  CHECK(problemOf(api.get("/v1/classification?bbox=0,0,10,10&cells=yes"), 400)["field"] == "cells");
  CHECK(problemOf(api.get("/v1/classification?bbox=0,0,10,10&cellz=1"), 400)["field"] == "cellz");
  // A map too large for one answer names the box.
  CHECK(problemOf(api.get("/v1/classification?bbox=0,0,5000,5000&cell_m=0.25"), 400)["field"] ==
        "bbox");
  // Its totals alone need the cells too (their areas are the map's): at a
  // larger cell_m they fit.
  CHECK(problemOf(api.get("/v1/classification?bbox=0,0,5000,5000&cells=false"), 400)["field"] ==
        "bbox");
  CHECK(api.getJson("/v1/classification?bbox=0,0,5000,5000&cells=false&cell_m=20")["submaps"] == 4);
}

TEST_CASE("classification takes the region query's filters and a 3D box") {
  ApiHarness api;
  const auto placed = fill(*api.atlas, 24);
  const auto rover = api.getJson("/v1/classification?bbox=-5,-5,300,5&rover_id=rover-2");
  checkTotals(rover, expect(placed, storage::Box3::of2d(-5, -5, 300, 5), "rover-2"));
  // rover stays an alias of rover_id; both at once is refused, naming the alias.
  const auto alias = api.getJson("/v1/classification?bbox=-5,-5,300,5&rover=rover-2");
  checkTotals(alias, expect(placed, storage::Box3::of2d(-5, -5, 300, 5), "rover-2"));
  const auto both = api.get("/v1/classification?bbox=-5,-5,300,5&rover_id=rover-2&rover=rover-2");
  CHECK(both.status == 400);
  CHECK(nlohmann::json::parse(both.body)["field"] == "rover");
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
  CHECK(problemOf(api.get("/v1/classification?bbox=0,0,1,1&from=yesterday"), 400)["field"] ==
        "from");
  problemOf(api.call("POST", "/v1/classification"), 405);
}

TEST_CASE("a pose edit over PATCH re-labels the submap from its statistics at the new pose") {
  ApiHarness api;
  // A hand-made model: hill when the area-weighted mean slope passes 30 degrees, else flat.
  ta::terrain::TerrainModel model = *ta::terrain::defaultTerrainModel();
  const auto& names = ta::terrain::scanFeatureNames();
  const auto f = static_cast<Eigen::Index>(names.size());
  model.scan.kind = ta::terrain::ClassifierKind::kLogistic;
  model.scan.mean = Eigen::VectorXd::Zero(f);
  model.scan.scale = Eigen::VectorXd::Ones(f);
  model.scan.weights = Eigen::MatrixXd::Zero(3, f + 1);
  model.scan.weights(
      1, std::find(names.begin(), names.end(), "mean_slope_area_deg") - names.begin()) = 1.0;
  model.scan.weights(1, f) = -30.0;
  model.scan.weights(2, f) = -1000.0;
  REQUIRE(api.atlas->addTerrainModel(ta::terrain::writeTerrainModel(model), "slope").ok());
  const auto placed = test::addSquare(*api.atlas, 1, test::poseAt(0, 0), 3.0);
  const std::string admin = api.makeToken("admin", storage::Role::kAdmin);
  auto patch = [&](double roll_deg, std::int64_t version) {
    const Eigen::Quaterniond q(
        Eigen::AngleAxisd(roll_deg * 3.14159265358979 / 180, Eigen::Vector3d::UnitX()));
    const std::string body =
        json({{"t", {0.0, 0.0, 0.75}}, {"q", {q.w(), q.x(), q.y(), q.z()}}}).dump();
    const auto r =
        api.callAnonymous("PATCH", "/v1/submaps/" + std::to_string(placed.id.value) + "/pose",
                          {{"authorization", "Bearer " + admin},
                           {"content-type", "application/json"},
                           {"if-match", "\"" + std::to_string(placed.id.value) + "-" +
                                            std::to_string(version) + "\""}},
                          body);
    INFO(r.body);
    REQUIRE(r.status == 200);
    return json::parse(r.body);
  };
  // Raised 0.25 m (the pose it has already would change nothing, its class neither).
  const auto level = patch(0, placed.version);
  CHECK(level["class"]["name"] == "flat");
  CHECK(level["class"]["model_version"] == 2);
  const auto steep = patch(70, level["version"].get<std::int64_t>());
  CHECK(steep["class"]["name"] == "hill");
  CHECK(steep["statistics"]["mean_slope_area_deg"].get<double>() == Approx(70).margin(0.01));
  // The pose it has, sent again: nothing changes, not the version, not a statistic.
  const auto again = patch(70, steep["version"].get<std::int64_t>());
  CHECK(again == steep);
}
