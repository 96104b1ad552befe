#include <algorithm>
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>
#include <random>
#include <set>

#include "api/api_fixtures.hpp"
#include "storage/fixtures.hpp"
#include "ta/api/service.hpp"
#include "ta/core/time.hpp"

using namespace ta;
using nlohmann::json;
using test::ApiHarness;
using test::problemOf;

namespace {

const std::string kItems = "/v1/ogc/collections/submaps/items";
const std::string kSiteCrs = "urn:terrain-atlas:crs:site-frame-w";

// A GET that must answer 200 with GeoJSON.
json getGeo(const ApiHarness& api, const std::string& target,
            std::vector<std::pair<std::string, std::string>> headers = {}) {
  const auto r = api.call("GET", target, std::move(headers));
  INFO(target << " -> " << r.status << " " << r.body);
  REQUIRE(r.status == 200);
  REQUIRE(r.content_type == "application/geo+json");
  return json::parse(r.body);
}

// `n` squares of varied size and heading scattered over 200 x 100 m, every
// third one classified, rovers alternating, captured a second apart.
std::vector<storage::SubmapRecord> scatter(storage::Atlas& atlas, int n) {
  std::mt19937 rng(7);
  std::uniform_real_distribution<double> x(0, 200), y(0, 100), yaw(0, 6.28), side(0.5, 6);
  std::vector<storage::SubmapRecord> out;
  for (int i = 0; i < n; ++i) {
    auto rec = test::addSquare(atlas, static_cast<std::uint64_t>(i + 1),
                               test::poseAt(x(rng), y(rng), 0.5, yaw(rng)), side(rng),
                               i % 2 ? "rover-2" : "rover-1");
    if (i % 3 == 0) {
      storage::SubmapClass c;
      c.terrain_class = TerrainClass::kHill;
      c.probability = {0.1, 0.8, 0.1};
      c.model_version = 3;
      auto classified = atlas.setSubmapClass(rec.id, c);
      REQUIRE(classified.ok());
      rec = *classified;
    }
    out.push_back(rec);
  }
  return out;
}

std::vector<std::int64_t> idsOf(const json& collection) {
  std::vector<std::int64_t> ids;
  for (const auto& f : collection["features"]) ids.push_back(f["id"].get<std::int64_t>());
  return ids;
}

// The href of the one link with `rel`, or "" when there is none.
std::string hrefOf(const json& doc, const std::string& rel) {
  std::string href;
  for (const auto& l : doc["links"]) {
    if (l["rel"] == rel) {
      REQUIRE(href.empty());
      href = l["href"].get<std::string>();
    }
  }
  return href;
}

// Every page from `target`, following next links; each page is checked to
// hold at most `limit` features and to say how many it returned.
std::vector<std::int64_t> allPages(const ApiHarness& api, const std::string& target,
                                   std::size_t limit) {
  std::vector<std::int64_t> ids;
  std::string next = target;
  for (int guard = 0; guard < 1000; ++guard) {
    const auto page = getGeo(api, next);
    CHECK(page["features"].size() <= limit);
    CHECK(page["numberReturned"] == page["features"].size());
    for (const auto id : idsOf(page)) ids.push_back(id);
    next = hrefOf(page, "next");
    if (next.empty()) return ids;
    CHECK_FALSE(page.contains("numberMatched"));  // not known without a count
  }
  FAIL("paging does not end");
  return ids;
}

}  // namespace

TEST_CASE(
    "the OGC landing page links the API definition, the conformance classes and the collections") {
  const ApiHarness api;
  const auto landing = api.getJson("/v1/ogc");
  CHECK(hrefOf(landing, "self") == "/v1/ogc");
  CHECK(hrefOf(landing, "service-desc") == "/openapi.json");
  CHECK(hrefOf(landing, "conformance") == "/v1/ogc/conformance");
  CHECK(hrefOf(landing, "data") == "/v1/ogc/collections");
  for (const auto& l : landing["links"]) {
    INFO(l.dump());
    CHECK(api.get(l["href"].get<std::string>()).status == 200);
    CHECK(l.contains("type"));
  }
}

TEST_CASE(
    "links are absolute when the request names its host, and root-relative when the host looks "
    "wrong") {
  const ApiHarness api;
  auto r = api.call("GET", "/v1/ogc", {{"host", "atlas.local:8080"}});
  REQUIRE(r.status == 200);
  CHECK(hrefOf(json::parse(r.body), "data") == "http://atlas.local:8080/v1/ogc/collections");
  r = api.call("GET", "/v1/ogc", {{"host", "[::1]:9"}, {"x-forwarded-proto", "https"}});
  CHECK(hrefOf(json::parse(r.body), "self") == "https://[::1]:9/v1/ogc");
  r = api.call("GET", "/v1/ogc", {{"host", "evil.example/\"><x"}});
  CHECK(hrefOf(json::parse(r.body), "self") == "/v1/ogc");
}

TEST_CASE("the conformance declaration names core and geojson, and not OpenAPI 3.0") {
  const ApiHarness api;
  const auto conformance = api.getJson("/v1/ogc/conformance");
  const auto classes = conformance["conformsTo"].get<std::set<std::string>>();
  CHECK(classes.count("http://www.opengis.net/spec/ogcapi-features-1/1.0/conf/core") == 1);
  CHECK(classes.count("http://www.opengis.net/spec/ogcapi-features-1/1.0/conf/geojson") == 1);
  CHECK(classes.count("http://www.opengis.net/spec/ogcapi-features-1/1.0/conf/oas30") == 0);
}

TEST_CASE(
    "the submaps collection has the atlas extent in the site frame and says it is not WGS 84") {
  ApiHarness api;
  const auto empty = api.getJson("/v1/ogc/collections/submaps");
  CHECK_FALSE(empty.contains("extent"));  // no submaps, no extent

  scatter(*api.atlas, 12);
  auto summary = api.atlas->summary();
  REQUIRE(summary.ok());
  const auto& e = summary->extent_w;
  const auto listed = api.getJson("/v1/ogc/collections");
  REQUIRE(listed["collections"].size() == 1);
  const auto collection = api.getJson("/v1/ogc/collections/submaps");
  CHECK(listed["collections"][0] == collection);
  CHECK(collection["id"] == "submaps");
  CHECK(collection["itemType"] == "feature");
  CHECK(collection["crs"] == json::array({kSiteCrs}));
  CHECK(collection["storageCrs"] == kSiteCrs);
  CHECK_THAT(collection["description"].get<std::string>(), Catch::Contains("NOT WGS 84"));
  CHECK(collection["extent"]["spatial"]["crs"] == kSiteCrs);
  CHECK(
      collection["extent"]["spatial"]["bbox"][0] ==
      json::array({e.min_m.x(), e.min_m.y(), e.min_m.z(), e.max_m.x(), e.max_m.y(), e.max_m.z()}));
  CHECK(hrefOf(collection, "items") == kItems);
  CHECK(hrefOf(collection, "self") == "/v1/ogc/collections/submaps");
}

TEST_CASE(
    "items are GeoJSON footprints whose bbox filtering matches a brute-force test of every box") {
  ApiHarness api;
  const auto placed = scatter(*api.atlas, 60);
  std::mt19937 rng(11);
  std::uniform_real_distribution<double> x(-20, 220), y(-20, 120), w(0.1, 60);
  for (int q = 0; q < 40; ++q) {
    const double x0 = x(rng), y0 = y(rng);
    const double x1 = x0 + w(rng), y1 = y0 + w(rng);
    const auto query = storage::Box3::of2d(x0, y0, x1, y1);
    std::vector<std::int64_t> want;
    for (const auto& s : placed) {
      if (s.box_w.intersects(query)) want.push_back(s.id.value);
    }
    char bbox[160];
    std::snprintf(bbox, sizeof bbox, "%.17g,%.17g,%.17g,%.17g", x0, y0, x1, y1);
    INFO(bbox);
    const auto page = getGeo(api, kItems + "?limit=10000&bbox=" + bbox);
    CHECK(idsOf(page) == want);
    CHECK(page["numberMatched"] == want.size());
    CHECK(page["numberReturned"] == want.size());
  }

  // Every feature's polygon is its box's xy rectangle, counter-clockwise.
  const auto all = getGeo(api, kItems + "?limit=100");
  CHECK(all["type"] == "FeatureCollection");
  CHECK(parseRfc3339(all["timeStamp"].get<std::string>(), "timeStamp").ok());
  REQUIRE(all["features"].size() == placed.size());
  for (std::size_t i = 0; i < placed.size(); ++i) {
    const auto& f = all["features"][i];
    const auto& b = placed[i].box_w;
    CHECK(f["type"] == "Feature");
    CHECK(f["id"] == placed[i].id.value);
    CHECK(f["geometry"]["type"] == "Polygon");
    CHECK(f["geometry"]["coordinates"] ==
          json::array({json::array(
              {json::array({b.min_m.x(), b.min_m.y()}), json::array({b.max_m.x(), b.min_m.y()}),
               json::array({b.max_m.x(), b.max_m.y()}), json::array({b.min_m.x(), b.max_m.y()}),
               json::array({b.min_m.x(), b.min_m.y()})})}));
    CHECK(f["bbox"] == json::array({b.min_m.x(), b.min_m.y(), b.max_m.x(), b.max_m.y()}));
    CHECK_FALSE(f.contains("links"));  // only a single feature carries links
  }
}

TEST_CASE("limit and next links page through every submap exactly once") {
  ApiHarness api;
  const auto placed = scatter(*api.atlas, 53);
  for (const std::size_t limit : {1u, 7u, 10u, 53u, 60u}) {
    INFO("limit " << limit);
    const auto ids = allPages(api, kItems + "?limit=" + std::to_string(limit), limit);
    REQUIRE(ids.size() == placed.size());
    CHECK(std::set<std::int64_t>(ids.begin(), ids.end()).size() == placed.size());
    CHECK(std::is_sorted(ids.begin(), ids.end()));
  }
  // The default page is Part 1's 10, and filters ride along in next links.
  CHECK(getGeo(api, kItems)["features"].size() == 10);
  const auto first = getGeo(api, kItems + "?limit=4&rover_id=rover-2&bbox=0,0,200,100");
  const std::string next = hrefOf(first, "next");
  CHECK_THAT(next, Catch::Contains("rover_id=rover-2") && Catch::Contains("bbox=0,0,200,100") &&
                       Catch::Contains("limit=4") && Catch::Contains("cursor="));
  const auto ids = allPages(api, kItems + "?limit=4&rover_id=rover-2&bbox=0,0,200,100", 4);
  std::vector<std::int64_t> want;
  for (const auto& s : placed) {
    if (s.rover_id == "rover-2" && s.box_w.intersects(storage::Box3::of2d(0, 0, 200, 100))) {
      want.push_back(s.id.value);
    }
  }
  CHECK(ids == want);
  CHECK(hrefOf(first, "self") == kItems + "?bbox=0,0,200,100&rover_id=rover-2&limit=4");
}

TEST_CASE("a 3D bbox is read in OGC order: minx,miny,minz,maxx,maxy,maxz") {
  ApiHarness api;
  for (int i = 0; i < 5; ++i)
    test::addSquare(*api.atlas, static_cast<std::uint64_t>(i + 1), test::poseAt(10.0 * i, 0));
  // The squares lie at z = 0 in W.
  CHECK(getGeo(api, kItems + "?bbox=0,-1,-0.5,1000,1,0.5")["features"].size() == 5);
  CHECK(getGeo(api, kItems + "?bbox=0,-1,0.5,1000,1,2")["features"].empty());
  CHECK(getGeo(api, kItems + "?bbox=0,-1,-2,1000,1,-0.5")["features"].empty());
  // /v1/submaps' order (z last) read as OGC's has minz 1000 > maxz 0.5.
  CHECK(problemOf(api.get(kItems + "?bbox=0,-1,1000,1,-0.5,0.5"), 400)["field"] == "bbox");
  CHECK(getGeo(api, kItems + "?bbox=0,-1,20,1&bbox-crs=" + kSiteCrs)["features"].size() == 2);
}

TEST_CASE("datetime selects captured_at by instant, closed interval and half-open intervals") {
  ApiHarness api;
  const auto placed = scatter(*api.atlas, 12);
  const auto at = [&](std::size_t i) { return formatRfc3339(placed[i].captured_at_ms); };
  const auto range = [&](std::size_t from, std::size_t to) {  // inclusive
    std::vector<std::int64_t> ids;
    for (std::size_t i = from; i <= to; ++i) ids.push_back(placed[i].id.value);
    return ids;
  };
  const std::string base = kItems + "?limit=100&datetime=";
  CHECK(idsOf(getGeo(api, base + at(4))) == range(4, 4));
  CHECK(idsOf(getGeo(api, base + at(4) + "/" + at(9))) == range(4, 9));  // both ends included
  CHECK(idsOf(getGeo(api, base + at(4) + "/" + at(4))) == range(4, 4));
  CHECK(idsOf(getGeo(api, base + "../" + at(2))) == range(0, 2));
  CHECK(idsOf(getGeo(api, base + "/" + at(2))) == range(0, 2));
  CHECK(idsOf(getGeo(api, base + at(9) + "/..")) == range(9, 11));
  CHECK(idsOf(getGeo(api, base + at(9) + "/")) == range(9, 11));
  // An offset is honoured: the same instant two hours east.
  const std::int64_t t = placed[3].captured_at_ms;
  const std::string utc = formatRfc3339(t);
  std::string local = formatRfc3339(t + 2 * 3600 * 1000);
  local = local.substr(0, local.size() - 1) + "+02:00";
  CHECK(idsOf(getGeo(api, base + local)) == range(3, 3));
  CHECK(getGeo(api, base + "2000-01-01T00:00:00Z/2000-01-02T00:00:00Z")["features"].empty());
}

TEST_CASE("bad items parameters answer 400 problem+json naming the field") {
  ApiHarness api;
  scatter(*api.atlas, 3);
  const std::pair<const char*, const char*> cases[] = {
      {"bbox=0,0,1", "bbox"},
      {"bbox=0,0,1,1,1", "bbox"},
      {"bbox=0,0,0,1,1,1,1", "bbox"},
      {"bbox=", "bbox"},
      {"bbox=0,0,x,1", "bbox"},
      {"bbox=0,0,1,nan", "bbox"},
      {"bbox=0,0,1,inf", "bbox"},
      {"bbox=2,0,1,1", "bbox"},  // no antimeridian in the site frame
      {"bbox=0,2,1,1", "bbox"},
      {"bbox=0,0,3,1,1,2", "bbox"},
      {"bbox-crs=http://www.opengis.net/def/crs/OGC/1.3/CRS84", "bbox-crs"},
      {"limit=0", "limit"},
      {"limit=10001", "limit"},
      {"limit=ten", "limit"},
      {"limit=", "limit"},
      {"datetime=yesterday", "datetime"},
      {"datetime=", "datetime"},
      {"datetime=2027-13-01T00:00:00Z", "datetime"},
      {"datetime=../..", "datetime"},
      {"datetime=/", "datetime"},
      {"datetime=..", "datetime"},
      {"datetime=2027-01-02T00:00:00Z/2027-01-01T00:00:00Z", "datetime"},
      {"datetime=2027-01-01T00:00:00Z/2027-01-02T00:00:00Z/..", "datetime"},
      {"datetime=2027-01-01", "datetime"},
      {"class=rocky", "class"},
      {"rover_id=", "rover_id"},
      {"rover_id=a%20b", "rover_id"},
      {"cursor=abc", "cursor"},
      {"cursor=0", "cursor"},
      {"rover=rover-1", "rover"},  // rover_id's alias elsewhere, not here
      {"colour=red", "colour"},
  };
  for (const auto& [query, field] : cases) {
    INFO(query);
    const auto body = problemOf(api.get(kItems + "?" + query), 400);
    CHECK(body["field"] == field);
    CHECK_FALSE(body["detail"].get<std::string>().empty());
  }
  CHECK(problemOf(api.get("/v1/ogc?f=json"), 400)["field"] == "f");
}

TEST_CASE("unknown collections and features answer 404 naming which") {
  ApiHarness api;
  const auto rec = test::addSquare(*api.atlas, 1, test::poseAt(0, 0));
  for (const std::string path : {"/v1/ogc/collections/scans", "/v1/ogc/collections/scans/items",
                                 "/v1/ogc/collections/scans/items/1"}) {
    INFO(path);
    CHECK(problemOf(api.get(path), 404)["field"] == "collectionId");
  }
  for (const std::string id : {"2", "0", "abc", "-1", "99999999999999999999"}) {
    INFO(id);
    CHECK(problemOf(api.get(kItems + "/" + id), 404)["field"] == "featureId");
  }
  CHECK(getGeo(api, kItems + "/" + std::to_string(rec.id.value))["id"] == rec.id.value);
  CHECK(problemOf(api.call("POST", kItems), 405)["title"] == "method_not_allowed");
}

TEST_CASE(
    "one feature carries the submap record's highlights and links to the full record and mesh") {
  ApiHarness api;
  const auto placed = scatter(*api.atlas, 3);
  const auto& hill = placed[0];  // classified
  const auto& plain = placed[1];
  const std::string path = kItems + "/" + std::to_string(hill.id.value);
  const auto f = getGeo(api, path);
  CHECK(f["type"] == "Feature");
  CHECK(f["id"] == hill.id.value);
  const auto& p = f["properties"];
  CHECK(p["scan_id"] == hill.scan_id.str());
  CHECK(p["rover_id"] == hill.rover_id);
  CHECK(p["captured_at"] == formatRfc3339(hill.captured_at_ms));
  CHECK(p["captured_at_ms"] == hill.captured_at_ms);
  CHECK(p["class"] == "hill");
  CHECK(p["class_probability"] == 0.8);
  CHECK(p["class_model_version"] == 3);
  CHECK(p["total_area_m2"] == hill.statistics.total_area_m2);
  CHECK(p["projected_area_m2"] == hill.statistics.projected_area_m2);
  CHECK(p["vertices"] == hill.counts.vertices);
  CHECK(p["measured_error_m"] == hill.measured_error_m);
  CHECK(p["point_error_m"] == hill.point_error_m);
  CHECK(p["surface_error_m"].is_null());  // one-way only: never proven
  CHECK(p["min_z_m"] == hill.box_w.min_m.z());
  CHECK(p["max_z_m"] == hill.box_w.max_m.z());
  CHECK(p["version"] == hill.version);
  CHECK(hrefOf(f, "self") == path);
  CHECK(hrefOf(f, "collection") == "/v1/ogc/collections/submaps");
  CHECK(api.get(hrefOf(f, "alternate")).status == 200);
  CHECK(api.get(hrefOf(f, "enclosure")).status == 200);

  const auto unclassified =
      getGeo(api, kItems + "/" + std::to_string(plain.id.value))["properties"];
  CHECK(unclassified["class"].is_null());
  CHECK(unclassified["class_probability"].is_null());

  // The same feature as in the collection, less the links.
  auto listed = getGeo(api, kItems + "?limit=1")["features"][0];
  auto single = f;
  single.erase("links");
  CHECK(listed == single);
}
