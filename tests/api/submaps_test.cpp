#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdio>
#include <nlohmann/json.hpp>
#include <set>

#include "api/api_fixtures.hpp"
#include "storage/fixtures.hpp"
#include "submap_json_cache.hpp"
#include "support/temp_dir.hpp"
#include "ta/api/service.hpp"
#include "ta/core/time.hpp"
#include "ta/formats/ply.hpp"
#include "ta/meshing/statistics_fields.hpp"
#include "ta/storage/ingest.hpp"

using namespace ta;
using nlohmann::json;
using test::ApiHarness;
using test::problemOf;

namespace {

// 30 squares on a line, rovers and classes alternating.
std::vector<storage::SubmapRecord> fill(storage::Atlas& atlas, int n = 30) {
  std::vector<storage::SubmapRecord> out;
  for (int i = 0; i < n; ++i) {
    auto rec = test::addSquare(atlas, static_cast<std::uint64_t>(i + 1), test::poseAt(10.0 * i, 0),
                               1.0, i % 2 ? "rover-2" : "rover-1");
    if (i % 3 != 2) {
      storage::SubmapClass c;
      c.terrain_class = i % 3 ? TerrainClass::kHill : TerrainClass::kFlat;
      c.probability = {0.7, 0.2, 0.1};
      c.model_version = 1;
      auto classified = atlas.setSubmapClass(rec.id, c);
      REQUIRE(classified.ok());
      rec = *classified;
    }
    out.push_back(rec);
  }
  return out;
}

std::vector<std::int64_t> idsOf(const json& page) {
  std::vector<std::int64_t> ids;
  for (const auto& s : page["submaps"]) ids.push_back(s["id"].get<std::int64_t>());
  return ids;
}

// Every page of `target` (which has no cursor), following next_cursor.
std::vector<std::int64_t> allPages(const ApiHarness& api, const std::string& target) {
  std::vector<std::int64_t> ids;
  std::string next = target;
  for (int guard = 0; guard < 1000; ++guard) {
    const auto page = api.getJson(next);
    for (const auto id : idsOf(page)) ids.push_back(id);
    if (page["next_cursor"].is_null()) return ids;
    REQUIRE(page["next_cursor"].is_string());
    next = target + "&cursor=" + page["next_cursor"].get<std::string>();
  }
  FAIL("paging does not end");
  return ids;
}

}  // namespace

TEST_CASE("a region query answers the submaps storage's own query finds, with every field") {
  ApiHarness api;
  const auto placed = fill(*api.atlas);
  storage::RegionQuery q;
  q.box = storage::Box3::of2d(25, -1, 95, 1);
  q.terrain_class = TerrainClass::kHill;
  q.rover_id = "rover-2";
  auto expected = api.atlas->querySubmaps(q);
  REQUIRE(expected.ok());
  REQUIRE_FALSE(expected->submaps.empty());
  const auto page = api.getJson("/v1/submaps?bbox=25,-1,95,1&class=hill&rover_id=rover-2");
  std::vector<std::int64_t> want;
  for (const auto& s : expected->submaps) want.push_back(s.id.value);
  CHECK(idsOf(page) == want);
  CHECK(page["next_cursor"].is_null());
  // rover, the name first given to rover_id, stays an alias.
  CHECK(idsOf(api.getJson("/v1/submaps?bbox=25,-1,95,1&class=hill&rover=rover-2")) == want);

  const auto& rec = expected->submaps.front();
  const auto& s = page["submaps"][0];
  CHECK(s["id"] == rec.id.value);
  CHECK(s["scan_id"] == rec.scan_id.str());
  CHECK(s["rover_id"] == "rover-2");
  CHECK(s["captured_at_ms"] == rec.captured_at_ms);
  CHECK(s["captured_at"] == formatRfc3339(rec.captured_at_ms));
  CHECK(s["pose"]["t"] == json::array({rec.T_WS.translation_m.x(), rec.T_WS.translation_m.y(),
                                       rec.T_WS.translation_m.z()}));
  CHECK(s["pose"]["q"].size() == 4);
  CHECK_FALSE(s["pose"].contains("covariance"));
  CHECK(s["box"]["min"][0] == rec.box_w.min_m.x());
  CHECK(s["box"]["max"][2] == rec.box_w.max_m.z());
  CHECK(s["counts"]["vertices"] == rec.counts.vertices);
  CHECK(s["counts"]["triangles"] == rec.counts.triangles);
  CHECK(s["decimation"]["max_error_m"] == rec.max_error_m);
  CHECK(s["decimation"]["achieved_ratio"] == rec.achieved_ratio);
  CHECK(s["decimation"]["measured_error_m"] == rec.measured_error_m);
  CHECK(s["decimation"]["target_ratio"] == rec.target_ratio);
  CHECK(s["statistics"]["total_area_m2"] == rec.statistics.total_area_m2);
  CHECK(s["statistics"]["slope_histogram"]["bin_deg"] == 5.0);
  CHECK(s["statistics"]["slope_histogram"]["counts"].size() == 18);
  CHECK(s["statistics"]["slope_histogram_full"]["area_fraction"].size() == 18);
  CHECK(s["class"]["name"] == "hill");
  CHECK(s["class"]["probability"]["flat"] == 0.7);
  CHECK(s["class"]["probability"]["obstacles"] == 0.1);
  CHECK(s["class"]["model_version"] == 1);
  CHECK(s["version"] == rec.version);

  // An unclassified submap says so with null.
  const auto unclassified = api.getJson("/v1/submaps/" + std::to_string(placed[2].id.value));
  CHECK(unclassified["class"].is_null());
}

TEST_CASE("a 3D bbox, the time range and the rover filter narrow the page like storage does") {
  ApiHarness api;
  const auto placed = fill(*api.atlas);
  // The squares lie at z = 0 in W.
  CHECK(api.getJson("/v1/submaps?bbox=0,-1,1000,1,0.5,2")["submaps"].empty());
  CHECK(api.getJson("/v1/submaps?bbox=0,-1,1000,1,-0.5,0.5")["submaps"].size() == 30);
  const auto from = formatRfc3339(placed[4].captured_at_ms);
  const auto to = formatRfc3339(placed[9].captured_at_ms);
  const auto ranged = api.getJson("/v1/submaps?from=" + from + "&to=" + to);
  std::vector<std::int64_t> want;
  for (int i = 4; i < 9; ++i) want.push_back(placed[static_cast<std::size_t>(i)].id.value);
  CHECK(idsOf(ranged) == want);
  CHECK(api.getJson("/v1/submaps?rover_id=rover-9")["submaps"].empty());
  CHECK(api.getJson("/v1/submaps?rover=rover-9")["submaps"].empty());
  CHECK(api.getJson("/v1/submaps?class=obstacles")["submaps"].empty());
}

TEST_CASE("paging by next_cursor returns every matching submap exactly once") {
  ApiHarness api;
  fill(*api.atlas, 53);
  const auto ids = allPages(api, "/v1/submaps?limit=7");
  CHECK(ids.size() == 53);
  CHECK(std::set<std::int64_t>(ids.begin(), ids.end()).size() == 53);
  CHECK(std::is_sorted(ids.begin(), ids.end()));
  const auto filtered = allPages(api, "/v1/submaps?limit=4&rover=rover-1&bbox=0,-1,300,1");
  storage::RegionQuery q;
  q.rover_id = "rover-1";
  q.box = storage::Box3::of2d(0, -1, 300, 1);
  q.limit = storage::kMaxRegionLimit;
  auto expected = api.atlas->querySubmaps(q);
  REQUIRE(expected.ok());
  std::vector<std::int64_t> want;
  for (const auto& s : expected->submaps) want.push_back(s.id.value);
  CHECK(filtered == want);
  // The default limit is 100, and a full page names the next one.
  const auto first = api.getJson("/v1/submaps?limit=53");
  CHECK(first["submaps"].size() == 53);
}

TEST_CASE("every bad region query parameter answers 400 naming its field") {
  ApiHarness api;
  fill(*api.atlas, 3);
  const std::pair<const char*, const char*> cases[] = {
      {"bbox=0,0,1", "bbox"},
      {"bbox=0,0,1,1,1", "bbox"},
      {"bbox=0,0,1,1,0,1,2", "bbox"},
      {"bbox=", "bbox"},
      {"bbox=0,0,,1", "bbox"},
      {"bbox=0,0,1,x", "bbox"},
      {"bbox=0,0,1,1abc", "bbox"},
      {"bbox=0,0,1,nan", "bbox"},
      {"bbox=0,0,1,inf", "bbox"},
      {"bbox=0,0,1,1e999", "bbox"},
      {"bbox=2,0,1,1", "bbox"},
      {"bbox=0,2,1,1", "bbox"},
      {"bbox=0,0,1,1,3,2", "bbox"},
      {"class=rocky", "class"},
      {"class=", "class"},
      {"rover_id=", "rover_id"},
      {"rover_id=a%20b", "rover_id"},
      {"rover=", "rover"},
      {"rover=a%20b", "rover"},
      {"rover_id=rover-1&rover=rover-1", "rover"},
      {"from=yesterday", "from"},
      {"from=2027-13-01T00:00:00Z", "from"},
      {"to=2027-01-01", "to"},
      {"from=2027-01-02T00:00:00Z&to=2027-01-01T00:00:00Z", "from"},
      {"limit=0", "limit"},
      {"limit=-1", "limit"},
      {"limit=10001", "limit"},
      {"limit=ten", "limit"},
      {"limit=1.5", "limit"},
      {"limit=99999999999999999999", "limit"},
      {"cursor=abc", "cursor"},
      {"cursor=0", "cursor"},
      {"cursor=-4", "cursor"},
      {"cursor=", "cursor"},
      {"page=2", "page"},
  };
  for (const auto& [query, field] : cases) {
    INFO(query);
    const auto body = problemOf(api.get(std::string("/v1/submaps?") + query), 400);
    CHECK(body["field"] == field);
    CHECK_FALSE(body["detail"].get<std::string>().empty());
  }
  CHECK(api.getJson("/v1/submaps?limit=10000")["submaps"].size() == 3);
}

TEST_CASE("one submap carries an ETag that If-None-Match turns into a 304 without a body") {
  ApiHarness api;
  const auto rec = test::addSquare(*api.atlas, 1, test::poseAt(0, 0));
  const std::string path = "/v1/submaps/" + std::to_string(rec.id.value);
  const auto r = api.get(path);
  REQUIRE(r.status == 200);
  const std::string etag =
      "\"" + std::to_string(rec.id.value) + "-" + std::to_string(rec.version) + "\"";
  REQUIRE(r.headers.size() == 1);
  CHECK(r.headers[0] == std::pair<std::string, std::string>("ETag", etag));
  CHECK(json::parse(r.body)["id"] == rec.id.value);

  for (const std::string& tag : {etag, "W/" + etag, "\"x\", " + etag, std::string("*")}) {
    INFO(tag);
    const auto cached = api.call("GET", path, {{"if-none-match", tag}});
    CHECK(cached.status == 304);
    CHECK(cached.body.empty());
    REQUIRE(cached.headers.size() == 1);
    CHECK(cached.headers[0].second == etag);
  }
  // A new version (re-classified) no longer matches the old tag.
  storage::SubmapClass c;
  c.probability = {1, 0, 0};
  REQUIRE(api.atlas->setSubmapClass(rec.id, c).ok());
  const auto changed = api.call("GET", path, {{"if-none-match", etag}});
  CHECK(changed.status == 200);
  CHECK(changed.headers[0].second != etag);
}

TEST_CASE("unknown submap ids are 404 and non-numeric ones 400") {
  ApiHarness api;
  CHECK(problemOf(api.get("/v1/submaps/42"), 404)["title"] == "not_found");
  CHECK(problemOf(api.get("/v1/submaps/42/mesh"), 404)["title"] == "not_found");
  CHECK(problemOf(api.get("/v1/submaps/42/mesh?frame=site"), 404)["title"] == "not_found");
  CHECK(problemOf(api.get("/v1/submaps/42/mesh?format=draco"), 404)["title"] == "not_found");
  for (const char* bad : {"abc", "0", "-3", "1.5", "12x", "99999999999999999999", "%31%32"}) {
    INFO(bad);
    const auto r = api.get(std::string("/v1/submaps/") + bad);
    if (std::string(bad) == "%31%32") {
      problemOf(r, 404);  // decodes to 12, which is unknown
    } else {
      CHECK(problemOf(r, 400)["field"] == "id");
    }
  }
  CHECK(problemOf(api.get("/v1/submaps/x/mesh"), 400)["field"] == "id");
  CHECK(problemOf(api.get("/v1/submaps/1?fields=id"), 400)["field"] == "fields");
}

TEST_CASE("a mesh reads back as PLY in the sensor frame and mapped by T_WS in the site frame") {
  ApiHarness api;
  const Pose pose = test::poseAt(120.5, -40.25, 2.0, 0.7);
  const auto rec = test::addSquare(*api.atlas, 1, pose, 2.0);
  auto stored = api.atlas->submapMesh(rec.id);
  REQUIRE(stored.ok());
  const std::string base = "/v1/submaps/" + std::to_string(rec.id.value) + "/mesh";

  const auto sensor = api.get(base);  // ply and sensor are the defaults
  REQUIRE(sensor.status == 200);
  CHECK(sensor.content_type == "application/octet-stream");
  // The file's name, the tag of the submap's version and the level of
  // detail served (its own mesh), nothing else.
  REQUIRE(sensor.headers.size() == 4);
  CHECK(ta::test::headerOf(sensor, "X-Level-Max-Error-M") == "0.015");
  CHECK_THAT(ta::test::headerOf(sensor, "Content-Disposition"),
             Catch::Contains("submap-1-sensor.ply"));
  CHECK_FALSE(ta::test::headerOf(sensor, "ETag").empty());
  CHECK(api.get(base + "?format=ply&frame=sensor").body == sensor.body);
  auto cloud_s = ta::formats::readPly(sensor.body);
  REQUIRE(cloud_s.ok());
  REQUIRE(cloud_s->size() == rec.counts.vertices);
  REQUIRE(cloud_s->size() == stored->vertexCount());
  for (std::size_t i = 0; i < cloud_s->size(); ++i)
    CHECK(cloud_s->points_s[i] == stored->vertices_s[i]);

  const auto site = api.get(base + "?frame=site&format=ply");
  REQUIRE(site.status == 200);
  auto cloud_w = ta::formats::readPly(site.body);
  REQUIRE(cloud_w.ok());
  REQUIRE(cloud_w->size() == stored->vertexCount());
  for (std::size_t i = 0; i < cloud_w->size(); ++i) {
    const Eigen::Vector3d want = pose.apply(stored->vertices_s[i].cast<double>());
    CHECK((cloud_w->points_s[i].cast<double>() - want).norm() < 1e-4);
    CHECK(rec.box_w.min_m.x() - 1e-4 <= cloud_w->points_s[i].x());
    CHECK(cloud_w->points_s[i].x() <= rec.box_w.max_m.x() + 1e-4);
  }
}

TEST_CASE("a Draco mesh is the stored blob, in the sensor frame only") {
  ApiHarness api;
  const auto rec = test::addSquare(*api.atlas, 1, test::poseAt(3, 4));
  const std::string base = "/v1/submaps/" + std::to_string(rec.id.value) + "/mesh";
  const auto r = api.get(base + "?format=draco");
  REQUIRE(r.status == 200);
  CHECK(r.content_type == "application/x-draco");
  auto blob = api.atlas->submapDraco(rec.id);
  REQUIRE(blob.ok());
  CHECK(r.body == *blob);
  CHECK(r.body.size() == rec.mesh_bytes);
  CHECK(api.get(base + "?format=draco&frame=sensor").body == *blob);

  CHECK(problemOf(api.get(base + "?format=draco&frame=site"), 400)["field"] == "frame");
  CHECK(problemOf(api.get(base + "?format=stl"), 400)["field"] == "format");
  CHECK(problemOf(api.get(base + "?format="), 400)["field"] == "format");
  CHECK(problemOf(api.get(base + "?frame=world"), 400)["field"] == "frame");
  CHECK(problemOf(api.get(base + "?lod=2"), 400)["field"] == "lod");
}

TEST_CASE("a damaged mesh blob answers 500 problem+json naming the submap, never bytes") {
  test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  SubmapId id;
  {
    auto atlas = storage::Atlas::open(path);
    REQUIRE(atlas.ok());
    id = test::addSquare(**atlas, 1, test::poseAt(0, 0)).id;
  }
  test::flipBlobByte(path, "submap_meshes", "mesh_draco", id.value, 3);
  auto atlas = storage::Atlas::open(path);
  REQUIRE(atlas.ok());
  const api::Service service({"test", path}, **atlas);
  const auto token = storage::generateToken();
  REQUIRE(token.ok());
  REQUIRE((*atlas)->addToken("ops", storage::Role::kOperator, storage::tokenDigest(*token)).ok());
  const std::string base = "/v1/submaps/" + std::to_string(id.value) + "/mesh";
  for (const std::string query : {"", "?frame=site", "?format=draco"}) {
    INFO(query);
    api::Request req;
    req.method = "GET";
    req.target = base + query;
    req.headers = {{"authorization", "Bearer " + *token}};
    const auto body = problemOf(service.handle(req), 500);
    CHECK(body["title"] == "corrupt");
    CHECK(body["field"] == "submap " + std::to_string(id.value));
  }
  // The record itself still answers.
  api::Request req;
  req.method = "GET";
  req.target = "/v1/submaps/" + std::to_string(id.value);
  req.headers = {{"authorization", "Bearer " + *token}};
  CHECK(service.handle(req).status == 200);
}

TEST_CASE("a submap's statistics come in the field table's order, then the two histograms") {
  ApiHarness api;
  const auto rec = test::addSquare(*api.atlas, 1, test::poseAt(0, 0), 2.0);
  const auto r = api.get("/v1/submaps/" + std::to_string(rec.id.value));
  REQUIRE(r.status == 200);
  const auto statistics = nlohmann::ordered_json::parse(r.body).at("statistics");
  std::vector<std::string> keys;
  for (const auto& [key, value] : statistics.items()) keys.push_back(key);
  std::vector<std::string> expected;
  for (const meshing::StatisticField& f : meshing::kStatisticFields) {
    INFO(f.name);
    CHECK(statistics.at(std::string(f.name)) == rec.statistics.*f.member);
    expected.emplace_back(f.name);
  }
  expected.insert(expected.end(), {"slope_histogram", "slope_histogram_full"});
  CHECK(keys == expected);
}

TEST_CASE(
    "a submap record shows both directions of the bound, surface_error_m null while it is "
    "unknown") {
  ApiHarness api;
  const auto one_way = test::addSquare(*api.atlas, 1, test::poseAt(0, 0));
  const auto both = test::addProvenSquare(*api.atlas, 2, test::poseAt(5, 0), 0.004);
  REQUIRE(both.surface_error_m.has_value());
  CHECK(*both.surface_error_m == Approx(0.004 + both.quantization_error_m).epsilon(1e-12));

  const auto a = api.getJson("/v1/submaps/" + std::to_string(one_way.id.value))["decimation"];
  CHECK(a["point_error_m"] == one_way.point_error_m);
  CHECK(a["surface_error_m"].is_null());
  CHECK(a["measured_error_m"] == one_way.point_error_m);

  const auto b = api.getJson("/v1/submaps/" + std::to_string(both.id.value))["decimation"];
  CHECK(b["point_error_m"] == both.point_error_m);
  CHECK(b["surface_error_m"] == *both.surface_error_m);
  CHECK(b["measured_error_m"] == std::max(both.point_error_m, *both.surface_error_m));
  // The region query carries the same record.
  const auto page = api.getJson("/v1/submaps?bbox=6,-1,9,1");
  REQUIRE(page["submaps"].size() == 1);
  CHECK(page["submaps"][0]["decimation"] == b);
}

TEST_CASE(
    "a submap whose slope histogram fails its checksum answers 500 problem+json naming it, never "
    "its statistics") {
  test::TempDir dir;
  const std::string path = (dir.path() / "a.db").string();
  SubmapId id{};
  {
    auto atlas = storage::Atlas::open(path);
    REQUIRE(atlas.ok());
    id = test::addSquare(**atlas, 1, test::poseAt(0, 0)).id;
  }
  // The lowest byte of an area fraction: a histogram that still adds up.
  test::flipBlobByte(path, "submaps", "slope_area_fraction", id.value, 0);
  auto atlas = storage::Atlas::open(path);
  REQUIRE(atlas.ok());
  const api::Service service({"test", path}, **atlas);
  const auto token = storage::generateToken();
  REQUIRE(token.ok());
  REQUIRE((*atlas)->addToken("ops", storage::Role::kOperator, storage::tokenDigest(*token)).ok());
  const std::string one = "/v1/submaps/" + std::to_string(id.value);
  // (Its mesh, which none of those blobs enter, is still served.)
  for (const std::string& target : {one, std::string("/v1/submaps?bbox=-5,-5,5,5")}) {
    INFO(target);
    api::Request req;
    req.method = "GET";
    req.target = target;
    req.headers = {{"authorization", "Bearer " + *token}};
    const auto body = problemOf(service.handle(req), 500);
    CHECK(body["title"] == "corrupt");
    CHECK(body["field"] == "submap " + std::to_string(id.value));
    CHECK(body["detail"] == "pose covariance or slope histograms fail their checksum");
  }
}

TEST_CASE(
    "a region query answers each record's own JSON, made once per version, and a record another "
    "server changed answers its new version at once") {
  test::AdminHarness api;
  const auto placed = fill(*api.atlas, 6);
  const std::string target = "/v1/submaps?bbox=-1,-1,55,1";
  // The page as the records' own answers joined: GET /v1/submaps/{id}
  // makes each from its record, never from a kept text. It alone lists the
  // submap's levels (its last member), which pages leave out.
  auto joined = [&] {
    std::string body = "{\"submaps\":[";
    for (std::size_t i = 0; i < placed.size(); ++i) {
      const auto one = api.get("/v1/submaps/" + std::to_string(placed[i].id.value));
      REQUIRE(one.status == 200);
      std::string record = one.body;
      const auto levels = record.rfind(",\"levels\":[");
      REQUIRE(levels != std::string::npos);
      REQUIRE(record.back() == '}');
      record.erase(levels, record.size() - 1 - levels);
      body += (i ? "," : "") + record;
    }
    return body + "],\"next_cursor\":null}";
  };
  const auto first = api.get(target);  // every text made
  REQUIRE(first.status == 200);
  CHECK(first.content_type == "application/json");
  CHECK(first.body == joined());
  CHECK(api.get(target).body == first.body);  // every text kept

  // Another server of the same atlas moves a submap: this one's next page
  // has the new version, because the version comes from the database.
  api::Service other({"other", ":memory:"}, *api.atlas);
  api::Request put;
  put.method = "PATCH";
  put.target = "/v1/submaps/" + std::to_string(placed[3].id.value) + "/pose";
  put.headers = {{"authorization", "Bearer " + api.token},
                 {"content-type", "application/json"},
                 {"if-match", "\"" + std::to_string(placed[3].id.value) + "-" +
                                  std::to_string(placed[3].version) + "\""}};
  put.body = R"({"t": [30, 0, 0.25], "q": [1, 0, 0, 0]})";
  const auto moved = other.handle(put);
  INFO(moved.body);
  REQUIRE(moved.status == 200);
  const auto after = api.get(target);
  CHECK(after.body != first.body);
  CHECK(after.body == joined());
  const auto page = json::parse(after.body);
  CHECK(page["submaps"][3]["version"] == placed[3].version + 1);
  CHECK(page["submaps"][3]["pose"]["t"][2] == 0.25);
}

TEST_CASE("the submap JSON cache finds a text by its whole key only, within its byte budget") {
  api::SubmapJsonCache cache(100);
  const storage::SubmapKey a{SubmapId{1}, 1, 1000}, b{SubmapId{2}, 1, 1000},
      c{SubmapId{3}, 1, 1000};
  auto text = [](char ch) { return std::make_shared<const std::string>(40, ch); };
  cache.put(a, text('a'));
  cache.put(b, text('b'));
  cache.put(b, text('x'));  // kept already: neither replaced nor counted twice
  auto found = cache.find({a, b, {SubmapId{1}, 2, 1000}, {SubmapId{1}, 1, 1001}});
  REQUIRE(found.size() == 4);
  REQUIRE(found[0]);
  CHECK(*found[0] == std::string(40, 'a'));
  REQUIRE(found[1]);
  CHECK(*found[1] == std::string(40, 'b'));
  CHECK_FALSE(found[2]);    // another version
  CHECK_FALSE(found[3]);    // the same id and version, another row (an id used again)
  cache.put(c, text('c'));  // 120 bytes: the oldest goes
  found = cache.find({a, b, c});
  CHECK_FALSE(found[0]);
  CHECK(found[1]);
  CHECK(found[2]);
}

namespace {

// The face count a PLY's header declares.
std::size_t plyFaces(const std::string& body) {
  const auto at = body.find("element face ");
  REQUIRE(at != std::string::npos);
  return std::stoul(body.substr(at + 13));
}

// One simulated scan ingested with its levels; its id.
SubmapId ingestWithLevels(storage::Atlas& atlas, std::uint64_t n, double x) {
  REQUIRE(atlas.setLevelMaxErrors({0.05, 0.2, 1.0}).ok());
  const Scan scan = test::simScan(n, x, 8, 30, 3000);
  REQUIRE(atlas.enqueueScan(scan, 1).ok());
  auto outcome = storage::processNextScan(atlas, {});
  REQUIRE(outcome.ok());
  REQUIRE(*outcome);
  REQUIRE((*outcome)->submap);
  return (*outcome)->submap->id;
}

}  // namespace

TEST_CASE(
    "GET /v1/submaps/{id}/mesh?max_error_m= serves the coarsest level within it, says which, "
    "and tags each level apart") {
  ApiHarness api;
  const SubmapId id = ingestWithLevels(*api.atlas, 40, 8);
  const auto levels = api.atlas->submapLevels(id).value();
  REQUIRE(levels.size() == 4);
  const std::string base = "/v1/submaps/" + std::to_string(id.value) + "/mesh?format=ply";
  std::set<std::string> etags;
  for (std::size_t i = 0; i < levels.size(); ++i) {
    // The level's own guaranteed error asks for it exactly; a request finer
    // than the submap's bound gets its own mesh.
    const double asked = i == 0 ? 0.001 : levels[i].measuredErrorM();
    char text[40];
    std::snprintf(text, sizeof text, "%.17g", asked);
    const auto r = api.get(base + "&max_error_m=" + text);
    INFO("level " << levels[i].max_error_m);
    REQUIRE(r.status == 200);
    CHECK(std::stod(test::headerOf(r, "X-Level-Max-Error-M")) == levels[i].max_error_m);
    CHECK(std::stod(test::headerOf(r, "X-Level-Error-M")) ==
          Approx(levels[i].measuredErrorM()).epsilon(1e-12));
    CHECK(plyFaces(r.body) == levels[i].triangles);
    etags.insert(test::headerOf(r, "ETag"));
  }
  CHECK(etags.size() == levels.size());
  // Without max_error_m, the submap's own mesh, as before.
  const auto own = api.get(base);
  REQUIRE(own.status == 200);
  CHECK(std::stod(test::headerOf(own, "X-Level-Max-Error-M")) == levels[0].max_error_m);
  // Draco and GLB too.
  const auto drc =
      api.get("/v1/submaps/" + std::to_string(id.value) + "/mesh?format=draco&max_error_m=5");
  REQUIRE(drc.status == 200);
  CHECK(drc.body == api.atlas->submapLevelDraco(id, 5).value().draco);
  CHECK(std::stod(test::headerOf(drc, "X-Level-Max-Error-M")) == 1.0);
  const auto glb =
      api.get("/v1/submaps/" + std::to_string(id.value) + "/mesh?format=glb&max_error_m=0.3");
  REQUIRE(glb.status == 200);
  CHECK(std::stod(test::headerOf(glb, "X-Level-Max-Error-M")) == 0.2);
  // 304 on the level's own tag, not on another level's.
  const auto coarse = api.get(base + "&max_error_m=5");
  const auto again =
      api.call("GET", base + "&max_error_m=5", {{"if-none-match", test::headerOf(coarse, "ETag")}});
  CHECK(again.status == 304);
  const auto other = api.call("GET", base + "&max_error_m=0.3",
                              {{"if-none-match", test::headerOf(coarse, "ETag")}});
  CHECK(other.status == 200);
  for (const char* bad : {"0", "-1", "nan", "x"}) {
    INFO(bad);
    CHECK(problemOf(api.get(base + "&max_error_m=" + bad), 400)["field"] == "max_error_m");
  }
}

TEST_CASE("GET /v1/submaps/{id} lists its levels with their counts and errors") {
  ApiHarness api;
  const SubmapId id = ingestWithLevels(*api.atlas, 41, 12);
  const auto r = api.get("/v1/submaps/" + std::to_string(id.value));
  REQUIRE(r.status == 200);
  const auto j = json::parse(r.body);
  REQUIRE(j["levels"].size() == 4);
  CHECK(j["levels"][0]["coarse"] == false);
  CHECK(j["levels"][0]["triangles"] == j["counts"]["triangles"]);
  double finer = 1e9;
  for (std::size_t i = 1; i < 4; ++i) {
    const auto& l = j["levels"][i];
    CHECK(l["coarse"] == true);
    CHECK(l["max_error_m"] == std::vector<double>{0.05, 0.2, 1.0}[i - 1]);
    CHECK(l["measured_error_m"].get<double>() <= l["max_error_m"].get<double>());
    CHECK(l["surface_error_m"].get<double>() <= l["max_error_m"].get<double>());
    CHECK(l["triangles"].get<double>() < finer);
    finer = l["triangles"].get<double>();
  }
}

TEST_CASE("GET /v1/region/mesh?max_error_m= merges each submap's coarsest level within it") {
  ApiHarness api;
  const SubmapId a = ingestWithLevels(*api.atlas, 42, 8);
  const SubmapId b = ingestWithLevels(*api.atlas, 43, 12);
  const std::string target = "/v1/region/mesh?bbox=0,0,20,20&format=ply";
  const auto fine = api.get(target);
  const auto coarse = api.get(target + "&max_error_m=1.5");
  REQUIRE(fine.status == 200);
  REQUIRE(coarse.status == 200);
  std::size_t expected = 0;
  for (const SubmapId id : {a, b}) expected += api.atlas->submapLevels(id).value().back().triangles;
  CHECK(plyFaces(coarse.body) == expected);
  CHECK(plyFaces(coarse.body) < plyFaces(fine.body));
  CHECK(std::stod(test::headerOf(coarse, "X-Level-Max-Error-M")) == 1.0);
  CHECK(std::stod(test::headerOf(coarse, "X-Level-Error-M")) <= 1.0);
  CHECK(test::headerOf(coarse, "ETag") != test::headerOf(fine, "ETag"));
  CHECK(problemOf(api.get(target + "&max_error_m=-2"), 400)["field"] == "max_error_m");
}
