// GDAL reads a PostgreSQL atlas directly, as QGIS does: the view
// submap_footprints through the PG: driver (ogrinfo, ogr2ogr of Debian's
// gdal-bin), its statistics as typed fields and its footprints in the
// site's own CRS (the spatial_ref_sys row `atlas site set` writes), equal
// to atlasd's OGC API footprints.
#include <algorithm>
#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>
#include <vector>

#include "storage/fixtures.hpp"
#include "support/atlasd_process.hpp"
#include "support/pg_cluster.hpp"
#include "support/temp_dir.hpp"
#include "support/tokens.hpp"
#include "ta/meshing/statistics_fields.hpp"
#include "ta/sim/campaign.hpp"
#include "tools/run_atlas.hpp"
#include "tools/run_program.hpp"

namespace {

using namespace std::chrono_literals;
using Json = nlohmann::json;

// The value of `key=` in the query of `url`, up to the next '&'.
std::string queryValue(const std::string& url, const std::string& key) {
  const auto at = url.find(key + "=");
  REQUIRE(at != std::string::npos);
  const auto start = at + key.size() + 1;
  return url.substr(start, url.find('&', start) - start);
}

// GDAL's "PG:" name of the libpq URL the cluster gives
// (postgresql://postgres@/NAME?host=DIR&port=PORT), as libpq keywords.
std::string gdalPgName(const std::string& url) {
  const auto slash = url.find("@/");
  REQUIRE(slash != std::string::npos);
  const std::string dbname = url.substr(slash + 2, url.find('?') - slash - 2);
  return "PG:dbname=" + dbname + " host=" + queryValue(url, "host") +
         " port=" + queryValue(url, "port") + " user=postgres";
}

ta::test::Run run(const std::string& program, const std::vector<std::string>& args) {
  auto r = ta::test::runProgram(program, args, 120s);
  INFO(program << ": " << r.output);
  REQUIRE(r.exit_code == 0);
  return r;
}

std::string readFile(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Each feature's outer ring by its submap id.
std::map<std::int64_t, Json> ringsById(const Json& collection, bool id_in_properties) {
  std::map<std::int64_t, Json> out;
  for (const auto& f : collection.at("features")) {
    const std::int64_t id = id_in_properties ? f.at("properties").at("id").get<std::int64_t>()
                                             : f.at("id").get<std::int64_t>();
    out[id] = f.at("geometry").at("coordinates").at(0);
  }
  return out;
}

std::int64_t sqlCount(const std::string& pg, const std::string& sql) {
  const auto r = run(TA_OGRINFO_PATH, {"-ro", "-q", pg, "-sql", sql});
  const auto at = r.output.find("count (Integer64) = ");
  REQUIRE(at != std::string::npos);
  return std::stoll(r.output.substr(at + 20));
}

}  // namespace

TEST_CASE(
    "GDAL reads submap_footprints from a PostgreSQL atlas: the count, the statistics as typed "
    "fields, the site's orthographic CRS and the API's footprints, and PUT /v1/site moves the "
    "CRS") {
  ta::test::TempDir dir;
  const std::string url = ta::test::sharedPgCluster().createDatabase("gis_footprints");
  const std::string pg = gdalPgName(url);
  const auto scans = dir.path() / "scans";
  ta::sim::CampaignParams params;
  params.scan_count = 4;
  params.lidar.target_points = 3000;
  REQUIRE(ta::sim::runCampaign(ta::test::site(), params, scans).ok());
  const auto ingest = ta::test::runAtlas({"ingest", scans.string(), "--db", url}, 300s);
  INFO(ingest.output);
  REQUIRE(ingest.exit_code == 0);
  const std::vector<std::string> set_site = {"site",     "set",   "--db",    url,     "--body",
                                             "Mars",     "--lat", "-4.5895", "--lon", "137.4417",
                                             "--height", "-4500", "--name",  "Gale"};
  const auto set = ta::test::runAtlas(set_site, 60s);
  INFO(set.output);
  REQUIRE(set.exit_code == 0);
  CHECK_THAT(set.output, Catch::Contains("srid: 9"));

  // The layer, its count, its fields with their types and its SRS.
  const auto info = run(TA_OGRINFO_PATH, {"-ro", "-so", pg, "submap_footprints"});
  const std::string& summary = info.output;
  INFO(summary);
  CHECK_THAT(summary, Catch::Contains("Feature Count: 4"));
  CHECK_THAT(summary, Catch::Contains("Geometry: Polygon"));
  for (const auto& field : ta::meshing::kStatisticFields) {
    CHECK_THAT(summary, Catch::Contains(std::string(field.name) + ": Real"));
  }
  CHECK_THAT(summary, Catch::Contains("triangles: Integer64"));
  CHECK_THAT(summary, Catch::Contains("captured_at: DateTime"));
  CHECK_THAT(summary, Catch::Contains("class: String"));
  CHECK_THAT(summary, Catch::Contains("Orthographic"));
  CHECK_THAT(summary, Catch::Contains("PARAMETER[\"Latitude of natural origin\",-4.5895"));
  CHECK_THAT(summary, Catch::Contains("PARAMETER[\"Longitude of natural origin\",137.4417"));
  CHECK_THAT(summary, Catch::Contains("Mars"));

  // One row of W in PostGIS's user range (which holds PostGIS's own 900913
  // too); the same site again adds none.
  const std::string in_range =
      "SELECT count(*) AS count FROM spatial_ref_sys WHERE srid BETWEEN 900000 AND 998999 AND "
      "srtext LIKE '%Gale site frame W%'";
  CHECK(sqlCount(pg, in_range) == 1);
  const auto again = ta::test::runAtlas(set_site, 60s);
  REQUIRE(again.exit_code == 0);
  CHECK(sqlCount(pg, in_range) == 1);

  // The footprints through ogr2ogr, against atlasd's OGC API in W.
  const auto geojson = dir.path() / "footprints.geojson";
  run(TA_OGR2OGR_PATH, {"-f", "GeoJSON", geojson.string(), pg, "submap_footprints"});
  const auto from_gdal = ringsById(Json::parse(readFile(geojson)), true);
  ta::test::AtlasdProcess server(ta::test::kAtlasd, url,
                                 {"--mesh-workers", "0", "--allow-anonymous-reads"});
  const auto api = run(TA_CURL_PATH, {"-sf", "--noproxy", "*",
                                      "http://127.0.0.1:" + std::to_string(server.port()) +
                                          "/v1/ogc/collections/submaps/items?limit=100&crs=urn:"
                                          "terrain-atlas:crs:site-frame-w"});
  const auto from_api = ringsById(Json::parse(api.output), false);
  REQUIRE(from_api.size() == 4);
  REQUIRE(from_gdal.size() == from_api.size());
  for (const auto& [id, ring] : from_api) {
    INFO("submap " << id << ": API " << ring.dump() << ", GDAL " << from_gdal.at(id).dump());
    // The same corners (each ring's own start and direction aside).
    std::vector<std::pair<double, double>> a, b;
    for (const auto& p : ring) a.emplace_back(p.at(0).get<double>(), p.at(1).get<double>());
    for (const auto& p : from_gdal.at(id))
      b.emplace_back(p.at(0).get<double>(), p.at(1).get<double>());
    std::sort(a.begin(), a.end());
    std::sort(b.begin(), b.end());
    REQUIRE(a.size() == b.size());
    for (std::size_t i = 0; i < a.size(); ++i) {
      CHECK(b[i].first == Approx(a[i].first).margin(1e-9));
      CHECK(b[i].second == Approx(a[i].second).margin(1e-9));
    }
  }

  // PUT /v1/site moves the site: the view's SRS follows, a second row beside the first.
  const std::string admin = ta::test::addToken(url, "gis-admin", ta::storage::Role::kAdmin);
  run(TA_CURL_PATH, {"-sf", "--noproxy", "*", "-X", "PUT", "-H", "Authorization: Bearer " + admin,
                     "-H", "Content-Type: application/json", "-d",
                     R"({"name": "Gale", "body": "Mars", "latitude_deg": -5.25, )"
                     R"("longitude_deg": 137.75, "height_m": -4400})",
                     "http://127.0.0.1:" + std::to_string(server.port()) + "/v1/site"});
  const auto moved = run(TA_OGRINFO_PATH, {"-ro", "-so", pg, "submap_footprints"});
  INFO(moved.output);
  CHECK_THAT(moved.output, Catch::Contains("PARAMETER[\"Latitude of natural origin\",-5.25"));
  CHECK_THAT(moved.output, Catch::Contains("PARAMETER[\"Longitude of natural origin\",137.75"));
  CHECK(sqlCount(pg, in_range) == 2);
  CHECK(server.stop() == 0);
}
