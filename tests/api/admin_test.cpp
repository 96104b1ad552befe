#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "api/api_fixtures.hpp"
#include "storage/fixtures.hpp"
#include "ta/api/service.hpp"
#include "ta/formats/esri_grid.hpp"

using namespace ta;
using nlohmann::json;
using test::ApiHarness;
using test::problemOf;

namespace {

using Headers = std::vector<std::pair<std::string, std::string>>;

const Headers kJson = {{"content-type", "application/json"}};

Headers jsonIfMatch(const std::string& etag) {
  return {{"content-type", "application/json"}, {"if-match", etag}};
}

std::string poseBody(double x, double y, double z, double yaw_rad = 0) {
  const Eigen::Quaterniond q(Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()));
  return json({{"t", {x, y, z}}, {"q", {q.w(), q.x(), q.y(), q.z()}}}).dump();
}

// Everything the API shows of the atlas that a failed write must not change.
struct Snapshot {
  std::string atlas;
  std::vector<std::string> submaps;
  std::vector<std::string> graphs;

  bool operator==(const Snapshot&) const = default;
};

Snapshot snapshot(const ApiHarness& api, const std::vector<storage::SubmapRecord>& placed) {
  Snapshot s;
  s.atlas = api.get("/v1/atlas").body;
  for (const auto& r : placed) {
    const std::string id = std::to_string(r.id.value);
    s.submaps.push_back(api.get("/v1/submaps/" + id).body);
    s.graphs.push_back(api.get("/v1/graph?submap=" + id).body);
  }
  return s;
}

// Two squares 10 m apart and an edge between them.
std::vector<storage::SubmapRecord> twoSquares(ApiHarness& api) {
  std::vector<storage::SubmapRecord> out = {test::addSquare(*api.atlas, 1, test::poseAt(0, 0)),
                                            test::addSquare(*api.atlas, 2, test::poseAt(10, 0))};
  storage::GraphEdge e;
  e.from = out[0].id;
  e.to = out[1].id;
  e.T_from_to = test::poseAt(10, 0, 0);
  e.source = "icp";
  REQUIRE(api.atlas->addGraphEdge(e).ok());
  return out;
}

std::string etag(std::int64_t id, std::int64_t version) {
  return "\"" + std::to_string(id) + "-" + std::to_string(version) + "\"";
}

using ta::test::headerOf;

ta::DemGrid smallGrid(float base) {
  ta::DemGrid g;
  g.x0_m = -10;
  g.y0_m = -20;
  g.cell_m = 5;
  g.ncols = 4;
  g.nrows = 3;
  for (std::size_t i = 0; i < 12; ++i) g.heights_m.push_back(base + static_cast<float>(i));
  return g;
}

}  // namespace

// ---- PATCH /v1/submaps/{id}/pose ---------------------------------------------

TEST_CASE("a pose edit with the current ETag moves the submap and answers it with the next ETag") {
  test::AdminHarness api;
  const auto placed = twoSquares(api);
  const std::string path = "/v1/submaps/" + std::to_string(placed[0].id.value);
  const auto r = api.call("PATCH", path + "/pose", jsonIfMatch(etag(placed[0].id.value, 1)),
                          poseBody(50, 60, 1.5));
  INFO(r.body);
  REQUIRE(r.status == 200);
  CHECK(headerOf(r, "ETag") == etag(placed[0].id.value, 2));
  const auto body = json::parse(r.body);
  CHECK(body["version"] == 2);
  CHECK(body["pose"]["t"] == json::array({50.0, 60.0, 1.5}));
  // The box follows the pose: the square lies 2..3 m ahead, 1 m below.
  CHECK(body["box"]["min"][0].get<double>() == Approx(52.0).margin(1e-3));
  CHECK(body["box"]["min"][2].get<double>() == Approx(1.0).margin(1e-3));
  // What GET and the region index say agrees.
  CHECK(api.getJson(path) == body);
  CHECK(api.getJson("/v1/submaps?bbox=51,59,54,61")["submaps"].size() == 1);
  CHECK(api.getJson("/v1/submaps?bbox=-1,-1,4,1")["submaps"].empty());
}

TEST_CASE("a pose edit keeps a covariance and normalizes a quaternion rounded to a few digits") {
  test::AdminHarness api;
  const auto placed = twoSquares(api);
  json cov = json::array();
  for (int r = 0; r < 6; ++r) {
    for (int c = 0; c < 6; ++c) cov.push_back(r == c ? 0.01 * (r + 1) : 0.0);
  }
  // 45 degrees of yaw, 6 digits: |q| = 1.0000002.
  const json body = {{"t", {1, 2, 0.5}}, {"q", {0.92388, 0.0, 0.0, 0.382683}}, {"covariance", cov}};
  const auto r = api.call("PATCH", "/v1/submaps/1/pose", jsonIfMatch("\"1-1\""), body.dump());
  INFO(r.body);
  REQUIRE(r.status == 200);
  const auto got = api.getJson("/v1/submaps/1");
  CHECK(got["pose"]["covariance"] == cov);
  const auto& q = got["pose"]["q"];
  double norm2 = 0;
  for (const auto& v : q) norm2 += v.get<double>() * v.get<double>();
  CHECK(norm2 == Approx(1.0).margin(1e-12));
}

TEST_CASE("a pose edit without If-Match is 428 and changes nothing") {
  test::AdminHarness api;
  const auto placed = twoSquares(api);
  const auto before = snapshot(api, placed);
  const auto r = api.call("PATCH", "/v1/submaps/1/pose", kJson, poseBody(5, 5, 0.5));
  CHECK(problemOf(r, 428)["field"] == "if-match");
  CHECK(snapshot(api, placed) == before);
}

TEST_CASE("a pose edit with a stale or foreign ETag is 412 and changes nothing") {
  test::AdminHarness api;
  const auto placed = twoSquares(api);
  REQUIRE(
      api.call("PATCH", "/v1/submaps/1/pose", jsonIfMatch("\"1-1\""), poseBody(5, 5, 0.5)).status ==
      200);
  const auto before = snapshot(api, placed);
  for (const std::string tag :
       {"\"1-1\"", "\"2-2\"", "W/\"1-2\"", "\"1-1\", \"1-3\"", "\"opaque\""}) {
    INFO(tag);
    const auto r = api.call("PATCH", "/v1/submaps/1/pose", jsonIfMatch(tag), poseBody(7, 7, 0.5));
    CHECK(problemOf(r, 412)["field"] == "if-match");
  }
  CHECK(snapshot(api, placed) == before);
  // A list that names the current version, and "*", pass.
  CHECK(
      api.call("PATCH", "/v1/submaps/1/pose", jsonIfMatch("\"1-1\", \"1-2\""), poseBody(7, 7, 0.5))
          .status == 200);
  CHECK(api.call("PATCH", "/v1/submaps/1/pose", jsonIfMatch("*"), poseBody(8, 8, 0.5)).status ==
        200);
  CHECK(api.getJson("/v1/submaps/1")["version"] == 4);
}

TEST_CASE("a malformed If-Match is 400 naming it") {
  test::AdminHarness api;
  const auto placed = twoSquares(api);
  const auto before = snapshot(api, placed);
  for (const std::string tag : {"1-1", "\"1-1", "\"1\"-1\""}) {
    INFO(tag);
    CHECK(problemOf(api.call("PATCH", "/v1/submaps/1/pose", jsonIfMatch(tag), poseBody(7, 7, 0.5)),
                    400)["field"] == "if-match");
  }
  CHECK(snapshot(api, placed) == before);
}

TEST_CASE("a pose edit of an unknown submap is 404 and of a bad id 400") {
  test::AdminHarness api;
  twoSquares(api);
  CHECK(
      problemOf(
          api.call("PATCH", "/v1/submaps/99/pose", jsonIfMatch("\"99-1\""), poseBody(1, 1, 1)), 404)
          .contains("field"));
  CHECK(
      problemOf(api.call("PATCH", "/v1/submaps/x/pose", jsonIfMatch("\"1-1\""), poseBody(1, 1, 1)),
                400)["field"] == "id");
}

TEST_CASE("a pose edit that is not application/json is 415 and changes nothing") {
  test::AdminHarness api;
  const auto placed = twoSquares(api);
  const auto before = snapshot(api, placed);
  for (const std::string type :
       {"", "text/plain", "application/jsonx", "application/x-www-form-urlencoded"}) {
    INFO(type);
    Headers h = {{"if-match", "\"1-1\""}};
    if (!type.empty()) h.emplace_back("content-type", type);
    CHECK(problemOf(api.call("PATCH", "/v1/submaps/1/pose", h, poseBody(5, 5, 0.5)),
                    415)["field"] == "content-type");
  }
  // Parameters and case do not matter.
  CHECK(api.call("PATCH", "/v1/submaps/1/pose",
                 {{"content-type", "Application/JSON; charset=utf-8"}, {"if-match", "\"1-1\""}},
                 poseBody(5, 5, 0.5))
            .status == 200);
  CHECK(snapshot(api, placed) != before);
}

TEST_CASE("every bad pose body is a 400 naming its field and changes nothing") {
  test::AdminHarness api;
  const auto placed = twoSquares(api);
  const auto before = snapshot(api, placed);
  std::string deep;
  for (int i = 0; i < 40; ++i) deep += "[";
  for (int i = 0; i < 40; ++i) deep += "]";
  std::string cov35 = "[";
  for (int i = 0; i < 35; ++i) cov35 += std::string(i ? "," : "") + "0";
  cov35 += "]";
  std::string asym = "[";
  for (int i = 0; i < 36; ++i) asym += std::string(i ? "," : "") + (i == 1 ? "0.5" : "0");
  asym += "]";
  const struct {
    std::string body;
    std::string field;
  } cases[] = {
      {"not json", "body"},
      {"", "body"},
      {deep, "body"},
      {"{\"t\": {\"x\": {\"y\": " + deep + "}}}", "body"},
      {"[1, 2, 3]", "body"},
      {"{\"t\": \"0,0,0\", \"q\": [1, 0, 0, 0]}", "t"},
      {"{\"t\": [1, 2], \"q\": [1, 0, 0, 0]}", "t"},
      {"{\"t\": [1, \"2\", 3], \"q\": [1, 0, 0, 0]}", "t[1]"},
      {"{\"t\": [1, 2, 1e400], \"q\": [1, 0, 0, 0]}", "t[2]"},
      {"{\"t\": [NaN, 2, 3], \"q\": [1, 0, 0, 0]}", "t[0]"},
      {"{\"t\": [1, 2, 3], \"q\": [1, 0, 0, -Infinity]}", "q[3]"},
      {"{\"t\": [1, 2, 3], \"q\": [1, 1, 0, 0]}", "q"},
      {"{\"t\": [1, 2, 3], \"q\": [0, 0, 0, 0]}", "q"},
      {"{\"t\": [1, 2, 3], \"q\": [1, 0, 0]}", "q"},
      {"{\"t\": [1, 2, 3], \"q\": [true, 0, 0, 0]}", "q[0]"},
      {"{\"t\": [1, 2, 3]}", "q"},
      {"{\"q\": [1, 0, 0, 0]}", "t"},
      {"{\"t\": [1, 2, 3], \"q\": [1, 0, 0, 0], \"scale\": 2}", "scale"},
      {"{\"t\": [1, 2, 3], \"q\": [1, 0, 0, 0], \"covariance\": " + cov35 + "}", "covariance"},
      {"{\"t\": [1, 2, 3], \"q\": [1, 0, 0, 0], \"covariance\": " + asym + "}", "covariance"},
      {"{\"t\": [1, 2, 3], \"q\": [1, 0, 0, 0], \"covariance\": \"diag\"}", "covariance"},
      {"{\"t\": [1, 2, 3], \"q\": [1, 0, 0, 0]", "body"},
  };
  for (const auto& c : cases) {
    INFO(c.body.substr(0, 120));
    const auto r = api.call("PATCH", "/v1/submaps/1/pose", jsonIfMatch("\"1-1\""), c.body);
    const auto problem = problemOf(r, 400);
    CHECK(problem["field"] == c.field);
    CHECK_FALSE(problem["detail"].get<std::string>().empty());
  }
  CHECK(snapshot(api, placed) == before);
}

TEST_CASE("a pose body past 64 KiB is 413") {
  test::AdminHarness api;
  twoSquares(api);
  const std::string body = "{\"t\": [1, 2, 3], \"q\": [1, 0, 0, 0]}" + std::string(70000, ' ');
  CHECK(problemOf(api.call("PATCH", "/v1/submaps/1/pose", jsonIfMatch("\"1-1\""), body),
                  413)["field"] == "body");
}

// ---- DELETE /v1/submaps/{id} -------------------------------------------------

TEST_CASE("deleting a submap answers 204, and it is gone with its edges") {
  test::AdminHarness api;
  const auto placed = twoSquares(api);
  const auto r = api.call("DELETE", "/v1/submaps/1");
  CHECK(r.status == 204);
  CHECK(r.body.empty());
  problemOf(api.get("/v1/submaps/1"), 404);
  CHECK(api.getJson("/v1/graph?submap=2")["edges"].empty());
  CHECK(api.getJson("/v1/atlas")["submaps"] == 1);
  // Again: nothing to delete.
  problemOf(api.call("DELETE", "/v1/submaps/1"), 404);
}

TEST_CASE("deleting a submap honours If-Match: stale is 412 and changes nothing, current deletes") {
  test::AdminHarness api;
  const auto placed = twoSquares(api);
  const auto before = snapshot(api, placed);
  CHECK(problemOf(api.call("DELETE", "/v1/submaps/2", {{"if-match", "\"2-7\""}}), 412)["field"] ==
        "if-match");
  CHECK(problemOf(api.call("DELETE", "/v1/submaps/2", {{"if-match", "2-1"}}), 400)["field"] ==
        "if-match");
  CHECK(snapshot(api, placed) == before);
  CHECK(api.call("DELETE", "/v1/submaps/2", {{"if-match", "\"2-1\""}}).status == 204);
  problemOf(api.get("/v1/submaps/2"), 404);
}

TEST_CASE("a submap answers GET, HEAD and DELETE, and 405 for other methods with Allow") {
  test::AdminHarness api;
  twoSquares(api);
  const auto r = api.call("PUT", "/v1/submaps/1", kJson, "{}");
  problemOf(r, 405);
  CHECK(headerOf(r, "Allow") == "GET, HEAD, DELETE");
  problemOf(api.call("POST", "/v1/submaps/1/pose", kJson, "{}"), 405);
}

// ---- PUT /v1/dem -------------------------------------------------------------

TEST_CASE("a DEM put as an ESRI ASCII grid replaces the coarse DEM and answers its info") {
  test::AdminHarness api;
  const auto grid = smallGrid(100);
  const auto r =
      api.call("PUT", "/v1/dem?source=orbital-2026.asc",
               {{"content-type", "text/plain; charset=us-ascii"}}, formats::writeEsriAscii(grid));
  INFO(r.body);
  REQUIRE(r.status == 200);
  const auto info = json::parse(r.body);
  CHECK(info["ncols"] == 4);
  CHECK(info["nrows"] == 3);
  CHECK(info["cell_m"] == 5.0);
  CHECK(info["x0_m"] == -10.0);
  CHECK(info["y0_m"] == -20.0);
  CHECK(info["source"] == "orbital-2026.asc");
  CHECK(api.getJson("/v1/atlas")["dem"] == info);
  auto stored = api.atlas->dem();
  REQUIRE(stored.ok());
  REQUIRE(stored->has_value());
  CHECK((*stored)->heights_m == grid.heights_m);
  // Elevation falls back to it.
  const auto e = api.getJson("/v1/elevation?x=-7.5&y=-17.5");
  CHECK(e["source"] == "dem");
  CHECK(e["z_m"] == 100.0);
}

TEST_CASE("every bad DEM put is a 4xx naming the problem and leaves the DEM as it was") {
  test::AdminHarness api;
  const auto placed = twoSquares(api);
  REQUIRE(api.call("PUT", "/v1/dem", {{"content-type", "text/plain"}},
                   formats::writeEsriAscii(smallGrid(7)))
              .status == 200);
  const auto before = snapshot(api, placed);
  const std::string good = formats::writeEsriAscii(smallGrid(100));
  CHECK(problemOf(api.call("PUT", "/v1/dem", {{"content-type", "application/json"}}, good),
                  415)["field"] == "content-type");
  CHECK(problemOf(api.call("PUT", "/v1/dem", {}, good), 415)["field"] == "content-type");
  CHECK(problemOf(api.call("PUT", "/v1/dem?source=", {{"content-type", "text/plain"}}, good),
                  400)["field"] == "source");
  CHECK(problemOf(api.call("PUT", "/v1/dem?cell=2", {{"content-type", "text/plain"}}, good),
                  400)["field"] == "cell");
  const std::string bad_grids[] = {
      "",
      "not a grid",
      "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\n1 2\n3 4\n",                     // no cellsize
      "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2\n3\n",           // a short row
      "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2\n3 x\n",         // not a number
      "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2\n",              // a row missing
      "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize -1\n1 2\n3 4\n",        // negative cell
      "ncols 0\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n",                   // no columns
      "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\nfoo 3\n1 2\n3 4\n",  // unknown key
      "ncols 2\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2\n3 1e999\n",     // past float
  };
  for (const auto& text : bad_grids) {
    INFO(text);
    const auto r = api.call("PUT", "/v1/dem", {{"content-type", "text/plain"}}, text);
    REQUIRE(r.status >= 400);
    REQUIRE(r.status < 500);
    const auto problem = problemOf(r, r.status);
    CHECK(problem["field"].get<std::string>().substr(0, 3) == "dem");
  }
  CHECK(snapshot(api, placed) == before);
}

// ---- POST /v1/graph, DELETE /v1/graph/{edge_id} -------------------------------

TEST_CASE("an edge posted in GET's shape is stored and answered 201 as GET shows it") {
  test::AdminHarness api;
  const auto placed = twoSquares(api);
  json cov = json::array();
  for (int i = 0; i < 36; ++i) cov.push_back(i % 7 == 0 ? 0.04 : 0.0);
  const json edge = {
      {"from", 2},
      {"to", 1},
      {"T_from_to", {{"t", {-10, 0.1, 0}}, {"q", {1, 0, 0, 0}}, {"covariance", cov}}},
      {"source", "operator"}};
  const auto r = api.call("POST", "/v1/graph", kJson, edge.dump());
  INFO(r.body);
  REQUIRE(r.status == 201);
  const auto made = json::parse(r.body);
  CHECK(made["id"].is_number_integer());
  CHECK(made["from"] == 2);
  CHECK(made["to"] == 1);
  CHECK(made["source"] == "operator");
  CHECK(made["T_from_to"]["covariance"] == cov);
  const auto listed = api.getJson("/v1/graph?submap=2")["edges"];
  REQUIRE(listed.size() == 2);
  CHECK(listed[1] == made);

  // What GET shows, without the atlas's own fields, posts again.
  json again = listed[0];
  again.erase("id");
  again.erase("created_at");
  again.erase("created_at_ms");
  CHECK(api.call("POST", "/v1/graph", kJson, again.dump()).status == 201);
  CHECK(api.getJson("/v1/graph?submap=1")["edges"].size() == 3);
}

TEST_CASE("every bad edge body is a 4xx naming its field and changes nothing") {
  test::AdminHarness api;
  const auto placed = twoSquares(api);
  const auto before = snapshot(api, placed);
  const std::string pose = R"("T_from_to": {"t": [1, 0, 0], "q": [1, 0, 0, 0]})";
  const struct {
    std::string body;
    int status;
    std::string field;
  } cases[] = {
      {"{\"from\": 1, \"to\": 99, " + pose + ", \"source\": \"icp\"}", 400, "to"},
      {"{\"from\": 98, \"to\": 2, " + pose + ", \"source\": \"icp\"}", 400, "from"},
      {"{\"from\": 1, \"to\": 1, " + pose + ", \"source\": \"icp\"}", 400, "to"},
      {"{\"from\": \"1\", \"to\": 2, " + pose + ", \"source\": \"icp\"}", 400, "from"},
      {"{\"from\": 1.5, \"to\": 2, " + pose + ", \"source\": \"icp\"}", 400, "from"},
      {"{\"from\": -1, \"to\": 2, " + pose + ", \"source\": \"icp\"}", 400, "from"},
      {"{\"to\": 2, " + pose + ", \"source\": \"icp\"}", 400, "from"},
      {"{\"from\": 1, \"to\": 2, \"source\": \"icp\"}", 400, "T_from_to"},
      {"{\"from\": 1, \"to\": 2, \"T_from_to\": [1, 0, 0], \"source\": \"icp\"}", 400, "T_from_to"},
      {"{\"from\": 1, \"to\": 2, \"T_from_to\": {\"t\": [1, 0], \"q\": [1, 0, 0, 0]}, \"source\": "
       "\"icp\"}",
       400, "T_from_to.t"},
      {"{\"from\": 1, \"to\": 2, \"T_from_to\": {\"t\": [1, 0, 0], \"q\": [0.5, 0, 0, 0]}, "
       "\"source\": \"icp\"}",
       400, "T_from_to.q"},
      {"{\"from\": 1, \"to\": 2, \"T_from_to\": {\"t\": [1, 0, 1e999], \"q\": [1, 0, 0, 0]}, "
       "\"source\": \"icp\"}",
       400, "T_from_to.t[2]"},
      {"{\"from\": 1, \"to\": 2, " + pose + "}", 400, "source"},
      {"{\"from\": 1, \"to\": 2, " + pose + ", \"source\": 7}", 400, "source"},
      {"{\"from\": 1, \"to\": 2, " + pose + ", \"source\": \"\"}", 400, "source"},
      {"{\"from\": 1, \"to\": 2, " + pose + ", \"source\": \"" + std::string(65, 's') + "\"}", 400,
       "source"},
      {"{\"id\": 5, \"from\": 1, \"to\": 2, " + pose + ", \"source\": \"icp\"}", 400, "id"},
      {"[]", 400, "body"},
      {"{\"from\": 1,", 400, "body"},
  };
  for (const auto& c : cases) {
    INFO(c.body.substr(0, 160));
    CHECK(problemOf(api.call("POST", "/v1/graph", kJson, c.body), c.status)["field"] == c.field);
  }
  CHECK(problemOf(api.call("POST", "/v1/graph", {{"content-type", "text/json"}},
                           "{\"from\": 1, \"to\": 2, " + pose + ", \"source\": \"icp\"}"),
                  415)["field"] == "content-type");
  CHECK(snapshot(api, placed) == before);
}

TEST_CASE("deleting an edge answers 204, then 404, a bad edge id is 400") {
  test::AdminHarness api;
  const auto placed = twoSquares(api);
  const auto edges = api.getJson("/v1/graph?submap=1")["edges"];
  REQUIRE(edges.size() == 1);
  const std::string path = "/v1/graph/" + std::to_string(edges[0]["id"].get<std::int64_t>());
  const auto before = snapshot(api, placed);
  CHECK(problemOf(api.call("DELETE", "/v1/graph/0"), 400)["field"] == "edge_id");
  CHECK(problemOf(api.call("DELETE", "/v1/graph/e1"), 400)["field"] == "edge_id");
  CHECK(problemOf(api.call("DELETE", "/v1/graph/999"), 404)["field"] == "edge_id");
  CHECK(snapshot(api, placed) == before);
  CHECK(api.call("DELETE", path).status == 204);
  CHECK(api.getJson("/v1/graph?submap=1")["edges"].empty());
  problemOf(api.call("DELETE", path), 404);
  // The submaps stay.
  CHECK(api.getJson("/v1/atlas")["submaps"] == 2);
}

TEST_CASE(
    "every write route answers 401 without a token and 403 to an operator or a rover, changing "
    "nothing") {
  test::AdminHarness api;
  const auto placed = twoSquares(api);
  const auto before = snapshot(api, placed);
  const std::string operator_token = api.makeToken("ops", storage::Role::kOperator);
  const std::string rover_token = api.makeToken("rover-1", storage::Role::kRover);
  const std::string id = std::to_string(placed[0].id.value);
  const std::vector<std::pair<std::string, std::string>> routes = {
      {"PATCH", "/v1/submaps/" + id + "/pose"},
      {"DELETE", "/v1/submaps/" + id},
      {"PUT", "/v1/dem"},
      {"POST", "/v1/graph"},
      {"DELETE", "/v1/graph/1"},
  };
  for (const auto& [method, target] : routes) {
    INFO(method << " " << target);
    problemOf(api.callAnonymous(method, target), 401);
    for (const auto& bearer : {operator_token, rover_token}) {
      CHECK(problemOf(api.callAnonymous(method, target, {{"authorization", "Bearer " + bearer}}),
                      403)["field"] == "authorization");
    }
  }
  CHECK(snapshot(api, placed) == before);
}

TEST_CASE(
    "a pose edit with t = [1e308, 0, 0] or |q| = 1.01 is a 400 naming it and changes nothing") {
  test::AdminHarness api;
  const auto placed = twoSquares(api);
  const auto before = snapshot(api, placed);
  const struct {
    std::string body;
    std::string field;
  } cases[] = {
      {"{\"t\": [1e308, 0, 0], \"q\": [1, 0, 0, 0]}", "t"},
      {"{\"t\": [0, -2e7, 0], \"q\": [1, 0, 0, 0]}", "t"},
      {"{\"t\": [1, 2, 3], \"q\": [1.01, 0, 0, 0]}", "q"},
  };
  for (const auto& c : cases) {
    INFO(c.body);
    CHECK(problemOf(api.call("PATCH", "/v1/submaps/1/pose", jsonIfMatch("\"1-1\""), c.body),
                    400)["field"] == c.field);
  }
  CHECK(snapshot(api, placed) == before);
}

TEST_CASE("a pose edit with |q| = 1.0005 is accepted and stored renormalised") {
  test::AdminHarness api;
  twoSquares(api);
  const auto r = api.call("PATCH", "/v1/submaps/1/pose", jsonIfMatch("\"1-1\""),
                          "{\"t\": [1, 2, 3], \"q\": [1.0005, 0, 0, 0]}");
  INFO(r.body);
  REQUIRE(r.status == 200);
  const auto stored = api.atlas->submap(SubmapId{1});
  REQUIRE(stored.ok());
  CHECK(stored->T_WS.rotation.w() == 1.0);
  CHECK(stored->T_WS.rotation.norm() == 1.0);
}

TEST_CASE("a graph edge past the relative bound is a 400 naming T_from_to.t") {
  test::AdminHarness api;
  twoSquares(api);
  const json edge = {{"from", 1},
                     {"to", 2},
                     {"T_from_to", {{"t", {3e7, 0, 0}}, {"q", {1, 0, 0, 0}}}},
                     {"source", "icp"}};
  CHECK(problemOf(api.call("POST", "/v1/graph", kJson, edge.dump()), 400)["field"] ==
        "T_from_to.t");
}
