#include <algorithm>
#include <catch2/catch.hpp>
#include <cctype>
#include <nlohmann/json.hpp>

#include "api/api_fixtures.hpp"
#include "storage/fixtures.hpp"
#include "ta/api/service.hpp"
#include "ta/core/dem_grid.hpp"
#include "ta/core/time.hpp"

using namespace ta;
using nlohmann::json;
using test::ApiHarness;
using test::problemOf;

TEST_CASE("the atlas summary of an empty atlas has no extent and no DEM") {
  const ApiHarness api;
  const auto s = api.getJson("/v1/atlas");
  CHECK(s["submaps"] == 0);
  CHECK(s["scans_queued"] == 0);
  CHECK(s["extent"].is_null());
  CHECK(s["updated_at"].is_null());
  CHECK(s["updated_at_ms"].is_null());
  CHECK(s["dem"].is_null());
  CHECK(s["class_counts"] == json({{"flat", 0}, {"hill", 0}, {"obstacles", 0}}));
}

TEST_CASE(
    "the atlas summary counts submaps, scans by status and classes, with its extent and DEM") {
  ApiHarness api;
  const auto a = test::addSquare(*api.atlas, 1, test::poseAt(0, 0));
  const auto b = test::addSquare(*api.atlas, 2, test::poseAt(20, 5));
  REQUIRE(api.atlas->enqueueScan(test::tinyScan(3, test::poseAt(1, 1)), 5).ok());
  storage::SubmapClass c;
  c.terrain_class = TerrainClass::kObstacles;
  c.probability = {0, 0, 1};
  REQUIRE(api.atlas->setSubmapClass(b.id, c).ok());
  ta::DemGrid g;
  g.ncols = 2;
  g.nrows = 3;
  g.cell_m = 4;
  g.x0_m = -1;
  g.heights_m.assign(6, 0.f);
  REQUIRE(api.atlas->importDem(g, "orbital.asc").ok());

  auto expected = api.atlas->summary();
  REQUIRE(expected.ok());
  const auto s = api.getJson("/v1/atlas");
  CHECK(s["submaps"] == 2);
  CHECK(s["scans_queued"] == 1);
  CHECK(s["scans_done"] == 2);
  CHECK(s["scans_processing"] == 0);
  CHECK(s["scans_failed"] == 0);
  CHECK(s["class_counts"]["obstacles"] == 1);
  CHECK(s["unclassified"] == 1);
  CHECK(s["extent"]["min"][0] == expected->extent_w.min_m.x());
  CHECK(s["extent"]["max"][1] == expected->extent_w.max_m.y());
  CHECK(s["extent"]["min"][0] == std::min(a.box_w.min_m.x(), b.box_w.min_m.x()));
  CHECK(s["dem"]["ncols"] == 2);
  CHECK(s["dem"]["nrows"] == 3);
  CHECK(s["dem"]["cell_m"] == 4.0);
  CHECK(s["dem"]["x0_m"] == -1.0);
  CHECK(s["dem"]["source"] == "orbital.asc");
  CHECK(s["dem"]["imported_at"] == formatRfc3339(s["dem"]["imported_at_ms"].get<std::int64_t>()));
}

TEST_CASE("the atlas summary's updated_at moves on a pose edit, so a poller notices it") {
  ApiHarness api;
  const auto a = test::addSquare(*api.atlas, 1, test::poseAt(0, 0));
  const auto b = test::addSquare(*api.atlas, 2, test::poseAt(20, 5));
  const auto before = api.getJson("/v1/atlas");
  REQUIRE(before["updated_at_ms"] == std::max(a.updated_at_ms, b.updated_at_ms));
  CHECK(before["updated_at"] == formatRfc3339(before["updated_at_ms"].get<std::int64_t>()));
  // The clock has to have moved on for the edit to be later.
  while (nowMs() <= before["updated_at_ms"].get<std::int64_t>()) {
  }
  const auto moved = api.atlas->updateSubmapPose(a.id, test::poseAt(1, 0));
  REQUIRE(moved.ok());
  const auto after = api.getJson("/v1/atlas");
  CHECK(after["submaps"] == before["submaps"]);
  CHECK(after["updated_at_ms"] == moved->updated_at_ms);
  CHECK(after["updated_at_ms"].get<std::int64_t>() > before["updated_at_ms"].get<std::int64_t>());
}

TEST_CASE("a scan's record shows its status, attempts, error and submap") {
  ApiHarness api;
  const Scan queued = test::tinyScan(7, test::poseAt(0, 0));
  REQUIRE(api.atlas->enqueueScan(queued, 1'800'000'123'456).ok());
  const auto q = api.getJson("/v1/scans/" + queued.meta.scan_id.str());
  CHECK(q["scan_id"] == queued.meta.scan_id.str());
  CHECK(q["status"] == "queued");
  CHECK(q["error"].is_null());
  CHECK(q["attempts"] == 0);
  CHECK(q["received_at_ms"] == 1'800'000'123'456);
  CHECK(q["received_at"] == "2027-01-15T08:02:03.456Z");
  CHECK(q["submap_id"].is_null());
  CHECK(q["point_count"] == 3);

  auto claimed = api.atlas->claimNextScan();
  REQUIRE(claimed.ok());
  REQUIRE(claimed->has_value());
  REQUIRE(api.atlas->failScan(queued.meta.scan_id, "too few points").ok());
  const auto f = api.getJson("/v1/scans/" + queued.meta.scan_id.str());
  CHECK(f["status"] == "failed");
  CHECK(f["error"] == "too few points");
  CHECK(f["attempts"] == 1);

  const auto rec = test::addSquare(*api.atlas, 8, test::poseAt(0, 0));
  // Upper-case UUIDs are the same id.
  std::string upper = rec.scan_id.str();
  for (auto& ch : upper) ch = static_cast<char>(std::toupper(static_cast<unsigned char>(ch)));
  const auto d = api.getJson("/v1/scans/" + upper);
  CHECK(d["status"] == "done");
  CHECK(d["submap_id"] == rec.id.value);
}

TEST_CASE("unknown scans are 404 and malformed scan ids 400") {
  const ApiHarness api;
  CHECK(problemOf(api.get("/v1/scans/" + test::idOf(99).str()), 404)["title"] == "not_found");
  for (const char* bad :
       {"not-a-uuid", "a7000000-0000-4000-8000-00000000000", "a7000000000040008000000000000001",
        "a7000000-0000-4000-8000-00000000000g"}) {
    INFO(bad);
    CHECK(problemOf(api.get(std::string("/v1/scans/") + bad), 400)["field"] == "scan_id");
  }
  CHECK(problemOf(api.get("/v1/scans/" + test::idOf(1).str() + "?wait=1"), 400)["field"] == "wait");
}

TEST_CASE("graph edges of a submap come with their relative transform") {
  ApiHarness api;
  const auto a = test::addSquare(*api.atlas, 1, test::poseAt(0, 0));
  const auto b = test::addSquare(*api.atlas, 2, test::poseAt(1, 0));
  const auto c = test::addSquare(*api.atlas, 3, test::poseAt(50, 0));
  storage::GraphEdge e;
  e.from = a.id;
  e.to = b.id;
  e.T_from_to = test::poseAt(1, 0, 0);
  e.T_from_to.covariance = Eigen::Matrix<double, 6, 6>::Identity() * 0.01;
  e.source = "icp";
  auto id = api.atlas->addGraphEdge(e);
  REQUIRE(id.ok());

  const auto g = api.getJson("/v1/graph?submap=" + std::to_string(b.id.value));
  CHECK(g["submap"] == b.id.value);
  REQUIRE(g["edges"].size() == 1);
  const auto& edge = g["edges"][0];
  CHECK(edge["id"] == *id);
  CHECK(edge["from"] == a.id.value);
  CHECK(edge["to"] == b.id.value);
  CHECK(edge["source"] == "icp");
  CHECK(edge["T_from_to"]["t"] == json::array({1.0, 0.0, 0.0}));
  REQUIRE(edge["T_from_to"]["covariance"].size() == 36);
  CHECK(edge["T_from_to"]["covariance"][0] == 0.01);
  CHECK(edge["T_from_to"]["covariance"][1] == 0.0);
  CHECK(api.getJson("/v1/graph?submap=" + std::to_string(c.id.value))["edges"].empty());

  CHECK(problemOf(api.get("/v1/graph"), 400)["field"] == "submap");
  CHECK(problemOf(api.get("/v1/graph?submap=x"), 400)["field"] == "submap");
  CHECK(problemOf(api.get("/v1/graph?submap=999"), 404)["title"] == "not_found");
}
