// The region products and the site over the api: GET/PUT /v1/site, the
// region mesh and fused DEM, their bounds and ETags, and the OGC answers in
// the site's CRS, read back by GDAL (gdalinfo, ogrinfo) and the Khronos glTF
// validator as the export tests read the CLI's files.

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "api/api_fixtures.hpp"
#include "storage/fixtures.hpp"
#include "support/temp_dir.hpp"
#include "ta/api/service.hpp"
#include "ta/formats/esri_grid.hpp"
#include "ta/storage/export.hpp"
#include "ta/storage/ingest.hpp"
#include "tools/run_program.hpp"

using namespace ta;
using nlohmann::json;
using test::AdminHarness;
using test::headerOf;
using test::problemOf;

namespace {

using Headers = std::vector<std::pair<std::string, std::string>>;
const Headers kJson = {{"content-type", "application/json"}};

const char* kMarsSite =
    R"({"name": "jezero", "body": "Mars", "latitude_deg": 18.4447, "longitude_deg": 77.4508,
        "height_m": -2569.0})";
const char* kEarthSite =
    R"({"name": "csa-yard", "body": "Earth", "latitude_deg": 45.5206, "longitude_deg": -73.3925,
        "height_m": 30.0, "crs": "EPSG:32618"})";

// Two simulated scans meshed into the harness's atlas, the site's 1 m DEM
// beside them.
void addSimulatedSubmaps(storage::Atlas& atlas) {
  for (std::uint64_t i = 0; i < 2; ++i) {
    const Scan scan = test::simScan(10 + i, 8 + 4.0 * static_cast<double>(i), 8, 30, 2500);
    REQUIRE(atlas.enqueueScan(scan, 1).ok());
    auto outcome = storage::processNextScan(atlas, {});
    REQUIRE(outcome.ok());
    REQUIRE(*outcome);
    REQUIRE((*outcome)->submap);
  }
  DemGrid g;
  g.x0_m = -2;
  g.y0_m = -2;
  g.cell_m = 1;
  g.ncols = 30;
  g.nrows = 25;
  g.heights_m.assign(g.ncols * g.nrows, 0.25f);
  REQUIRE(atlas.importDem(g, "flat.asc").ok());
}

std::filesystem::path writeFile(const test::TempDir& dir, const std::string& name,
                                const std::string& bytes) {
  const auto path = dir.path() / name;
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

std::string gdal(const char* program, const std::vector<std::string>& args) {
  const auto run = test::runProgram(program, args, std::chrono::seconds(60));
  INFO(run.output);
  REQUIRE(run.exit_code == 0);
  return run.output;
}

}  // namespace

TEST_CASE("PUT /v1/site stores the anchor that GET /v1/site and GET /v1/atlas show") {
  AdminHarness api;
  problemOf(api.get("/v1/site"), 404);
  CHECK(api.getJson("/v1/atlas")["site"].is_null());
  const auto put = api.call("PUT", "/v1/site", kJson, kMarsSite);
  INFO(put.body);
  REQUIRE(put.status == 200);
  const json site = api.getJson("/v1/site");
  CHECK(site["body"] == "Mars");
  CHECK(site["crs"] == "IAU_2015:49900");
  CHECK(site["geographic_crs"] == "IAU_2015:49900");
  CHECK(site["latitude_deg"] == 18.4447);
  CHECK_THAT(site["site_frame_wkt"].get<std::string>(), Catch::Contains("Orthographic") &&
                                                            Catch::Contains("Mars (2015)") &&
                                                            Catch::Contains("18.4447"));
  // The viewer's readout: latitude first, and 1 m north is 1/R radians on Mars's sphere.
  const json& readout = site["readout"];
  CHECK(readout["axes"] == json::array({"Lat", "Lon"}));
  CHECK(std::abs(readout["origin"][0].get<double>() - 18.4447) < 1e-9);
  CHECK(std::abs(readout["origin"][1].get<double>() - 77.4508) < 1e-9);
  CHECK(std::abs(readout["d_dy"][0].get<double>() - 180 / (M_PI * 3396190)) < 1e-12);
  CHECK(std::abs(readout["d_dx"][0].get<double>()) < 1e-12);
  const json atlas = api.getJson("/v1/atlas");
  CHECK(atlas["site"]["crs"] == "IAU_2015:49900");
  CHECK(atlas["site"]["name"] == "jezero");
  // ETag and 304 as every read answer with one.
  const auto again =
      api.call("GET", "/v1/site", {{"if-none-match", headerOf(api.get("/v1/site"), "ETag")}});
  CHECK(again.status == 304);
}

TEST_CASE(
    "a site whose CRS is not of its body, or is not a CRS, is refused naming the field and changes "
    "nothing") {
  AdminHarness api;
  REQUIRE(api.call("PUT", "/v1/site", kJson, kMarsSite).status == 200);
  const auto before = api.getJson("/v1/site");
  const auto earth_crs_on_mars = problemOf(
      api.call(
          "PUT", "/v1/site", kJson,
          R"({"body": "Mars", "latitude_deg": 1, "longitude_deg": 2, "height_m": 0, "crs": "EPSG:4326"})"),
      400);
  CHECK(earth_crs_on_mars["field"] == "crs");
  CHECK_THAT(earth_crs_on_mars["detail"].get<std::string>(), Catch::Contains("Earth") &&
                                                                 Catch::Contains("Mars") &&
                                                                 Catch::Contains("IAU_2015:49900"));
  CHECK(
      problemOf(
          api.call(
              "PUT", "/v1/site", kJson,
              R"({"body": "Moon", "latitude_deg": 1, "longitude_deg": 2, "height_m": 0, "crs": "IAU_2015:49900"})"),
          400)["field"] == "crs");
  CHECK(
      problemOf(
          api.call(
              "PUT", "/v1/site", kJson,
              R"({"body": "Earth", "latitude_deg": 1, "longitude_deg": 2, "height_m": 0, "crs": "EPSG:999999"})"),
          400)["field"] == "crs");
  CHECK(problemOf(
            api.call("PUT", "/v1/site", kJson,
                     R"({"body": "Venus", "latitude_deg": 1, "longitude_deg": 2, "height_m": 0})"),
            400)["field"] == "body");
  CHECK(problemOf(
            api.call("PUT", "/v1/site", kJson,
                     R"({"body": "Mars", "latitude_deg": 91, "longitude_deg": 2, "height_m": 0})"),
            400)["field"] == "latitude_deg");
  CHECK(problemOf(api.call("PUT", "/v1/site", kJson,
                           R"({"body": "Mars", "latitude_deg": 1, "longitude_deg": 2})"),
                  400)["field"] == "height_m");
  CHECK(
      problemOf(
          api.call(
              "PUT", "/v1/site", kJson,
              R"({"body": "Mars", "latitude_deg": 1, "longitude_deg": 2, "height_m": 0, "colour": 1})"),
          400)["field"] == "colour");
  // The storage layer holds the same line for a caller that skips the api.
  storage::SiteAnchor wrong;
  wrong.body = "Moon";
  wrong.crs = "IAU_2015:49900";
  const auto st = api.atlas->setSite(wrong);
  REQUIRE_FALSE(st.ok());
  CHECK(st.error().where == "site.crs");
  CHECK(api.getJson("/v1/site") == before);
}

TEST_CASE(
    "an operator reads the site and the region products, a rover may not, and only an admin sets "
    "the site") {
  AdminHarness api;
  addSimulatedSubmaps(*api.atlas);
  REQUIRE(api.call("PUT", "/v1/site", kJson, kMarsSite).status == 200);
  const std::string op = api.makeToken("ops-1", storage::Role::kOperator);
  const std::string rover = api.makeToken("rover-1", storage::Role::kRover);
  for (const std::string target : {"/v1/site", "/v1/region/mesh?bbox=0,0,20,20&format=ply",
                                   "/v1/region/dem?bbox=0,0,4,4&cell_m=1&format=asc"}) {
    INFO(target);
    CHECK(api.getAs(op, target).status == 200);
    CHECK(problemOf(api.getAs(rover, target), 403)["field"] == "authorization");
    CHECK(problemOf(api.callAnonymous("GET", target), 401)["field"] == "authorization");
  }
  const auto by_operator = api.callAnonymous(
      "PUT", "/v1/site", {{"authorization", "Bearer " + op}, kJson[0]}, kEarthSite);
  CHECK(problemOf(by_operator, 403)["field"] == "authorization");
  CHECK(api.getJson("/v1/site")["body"] == "Mars");
}

TEST_CASE("each cell of GET /v1/region/dem is GET /v1/elevation at its centre") {
  AdminHarness api;
  addSimulatedSubmaps(*api.atlas);
  const double x0 = 6, y0 = 6, cell = 0.5;
  const auto r = api.get("/v1/region/dem?bbox=6,6,12,10&cell_m=0.5&format=asc");
  INFO(r.body.substr(0, 300));
  REQUIRE(r.status == 200);
  CHECK(r.content_type == "text/plain; charset=utf-8");
  auto grid = formats::parseEsriAscii(r.body);
  REQUIRE(grid.ok());
  REQUIRE(grid->ncols == 12);
  REQUIRE(grid->nrows == 8);
  std::size_t from_submaps = 0;
  for (std::size_t row = 0; row < grid->nrows; ++row) {
    for (std::size_t col = 0; col < grid->ncols; ++col) {
      const double x = x0 + (static_cast<double>(col) + 0.5) * cell;
      const double y = y0 + (static_cast<double>(row) + 0.5) * cell;
      const json e =
          api.getJson("/v1/elevation?x=" + std::to_string(x) + "&y=" + std::to_string(y));
      INFO(col << ", " << row << ": " << e.dump());
      const float h = grid->at(col, row);
      if (e["z_m"].is_null()) {
        CHECK(std::isnan(h));
      } else {
        // The ASCII grid carries float32 decimals exactly.
        CHECK(h == static_cast<float>(e["z_m"].get<double>()));
        if (e["source"] == "submap") ++from_submaps;
      }
    }
  }
  CHECK(from_submaps > 10);
}

TEST_CASE(
    "the region DEM as GeoTIFF carries the Mars site's IAU_2015 orthographic CRS for gdalinfo") {
  AdminHarness api;
  addSimulatedSubmaps(*api.atlas);
  REQUIRE(api.call("PUT", "/v1/site", kJson, kMarsSite).status == 200);
  const auto r = api.get("/v1/region/dem?bbox=6,6,12,10&cell_m=0.5");
  REQUIRE(r.status == 200);
  CHECK(r.content_type == "image/tiff; application=geotiff");
  test::TempDir dir;
  const auto tif = writeFile(dir, "mars.tif", r.body);
  const auto info = json::parse(gdal(TA_GDALINFO_PATH, {"-json", tif.string()}));
  const std::string wkt = info["coordinateSystem"]["wkt"];
  CHECK_THAT(wkt, Catch::Contains("Orthographic") && Catch::Contains("Mars (2015) - Sphere") &&
                      Catch::Contains("18.4447") && Catch::Contains("77.4508"));
  CHECK(info["size"] == json::array({12, 8}));
  // W's own coordinates, not resampled: the upper-left corner is (6, 10).
  CHECK(info["geoTransform"][0] == 6.0);
  CHECK(info["geoTransform"][3] == 10.0);
  CHECK(info["geoTransform"][1] == 0.5);
}

TEST_CASE(
    "the region DEM as GeoTIFF carries the Earth site's orthographic CRS on WGS 84 for gdalinfo") {
  AdminHarness api;
  addSimulatedSubmaps(*api.atlas);
  REQUIRE(api.call("PUT", "/v1/site", kJson, kEarthSite).status == 200);
  const auto r = api.get("/v1/region/dem?bbox=6,6,12,10&cell_m=1");
  REQUIRE(r.status == 200);
  test::TempDir dir;
  const auto tif = writeFile(dir, "earth.tif", r.body);
  const std::string text = gdal(TA_GDALINFO_PATH, {tif.string()});
  CHECK_THAT(text, Catch::Contains("Orthographic") && Catch::Contains("WGS 84") &&
                       Catch::Contains("45.5206") && Catch::Contains("-73.3925"));
}

TEST_CASE(
    "ogrinfo reads the items in the Mars site's IAU_2015 CRS, and crs picks W or the site CRS") {
  AdminHarness api;
  addSimulatedSubmaps(*api.atlas);
  REQUIRE(api.call("PUT", "/v1/site", kJson, kMarsSite).status == 200);
  const json collection = api.getJson("/v1/ogc/collections/submaps");
  const std::string iau = "http://www.opengis.net/def/crs/IAU_2015/0/49900";
  CHECK(collection["crs"] == json::array({iau, "urn:terrain-atlas:crs:site-frame-w"}));
  CHECK(collection["storageCrs"] == iau);
  const auto items = api.get("/v1/ogc/collections/submaps/items");
  REQUIRE(items.status == 200);
  CHECK(headerOf(items, "Content-Crs") == "<" + iau + ">");
  const json fc = json::parse(items.body);
  REQUIRE(fc["features"].size() == 2);
  // Latitude first (the CRS's axis order), a few metres from the anchor.
  const auto& corner = fc["features"][0]["geometry"]["coordinates"][0][0];
  CHECK(std::abs(corner[0].get<double>() - 18.4447) < 0.01);
  CHECK(std::abs(corner[1].get<double>() - 77.4508) < 0.01);
  test::TempDir dir;
  const auto file = writeFile(dir, "items.json", items.body);
  const std::string summary = gdal(TA_OGRINFO_PATH, {"-ro", "-al", "-so", file.string()});
  CHECK_THAT(summary, Catch::Contains("Mars (2015) - Sphere / Ocentric") &&
                          Catch::Contains("Feature Count: 2"));

  // The same feature in W, and its bbox in either CRS selects it.
  auto geoJson = [&](const std::string& target) {
    const auto r = api.get(target);
    INFO(target << " -> " << r.status << " " << r.body.substr(0, 300));
    REQUIRE(r.status == 200);
    CHECK(r.content_type == "application/geo+json");
    return json::parse(r.body);
  };
  const json in_w =
      geoJson("/v1/ogc/collections/submaps/items?crs=urn:terrain-atlas:crs:site-frame-w");
  CHECK_FALSE(in_w.contains("crs"));
  const auto& w = in_w["features"][0]["bbox"];
  CHECK(w[0].get<double>() > 0);
  CHECK(w[2].get<double>() < 40);
  auto joined = [](const json& b) {
    return std::to_string(b[0].get<double>()) + "," + std::to_string(b[1].get<double>()) + "," +
           std::to_string(b[2].get<double>()) + "," + std::to_string(b[3].get<double>());
  };
  const json by_iau =
      geoJson("/v1/ogc/collections/submaps/items?bbox=" + joined(fc["features"][0]["bbox"]));
  const json by_w = geoJson(
      "/v1/ogc/collections/submaps/items?bbox-crs=urn:terrain-atlas:crs:site-frame-w&bbox=" +
      joined(w));
  CHECK(by_iau["numberReturned"].get<int>() >= 1);
  CHECK(by_iau["numberReturned"] == by_w["numberReturned"]);
  CHECK(by_iau["features"][0]["id"] == fc["features"][0]["id"]);
}

TEST_CASE(
    "on an Earth site the collection offers CRS84, EPSG:4326 and the site's UTM zone, and ogrinfo "
    "reads UTM") {
  AdminHarness api;
  addSimulatedSubmaps(*api.atlas);
  REQUIRE(api.call("PUT", "/v1/site", kJson, kEarthSite).status == 200);
  const json collection = api.getJson("/v1/ogc/collections/submaps");
  const std::string utm = "http://www.opengis.net/def/crs/EPSG/0/32618";
  CHECK(collection["crs"] == json::array({"http://www.opengis.net/def/crs/OGC/1.3/CRS84",
                                          "http://www.opengis.net/def/crs/EPSG/0/4326", utm,
                                          "urn:terrain-atlas:crs:site-frame-w"}));
  CHECK(collection["storageCrs"] == "http://www.opengis.net/def/crs/OGC/1.3/CRS84");
  const auto items = api.get("/v1/ogc/collections/submaps/items?crs=" + utm);
  REQUIRE(items.status == 200);
  CHECK(headerOf(items, "Content-Crs") == "<" + utm + ">");
  const json fc = json::parse(items.body);
  const auto& corner = fc["features"][0]["geometry"]["coordinates"][0][0];
  // Easting and northing near the anchor's (UTM 18N: about 626 km, 5042 km).
  CHECK(std::abs(corner[0].get<double>() - 626200) < 2000);
  CHECK(std::abs(corner[1].get<double>() - 5042000) < 10000);
  test::TempDir dir;
  const auto file = writeFile(dir, "utm.json", items.body);
  const std::string summary = gdal(TA_OGRINFO_PATH, {"-ro", "-al", "-so", file.string()});
  CHECK_THAT(summary, Catch::Contains("WGS 84 / UTM zone 18N"));
}

TEST_CASE("OGC crs and bbox-crs outside the offered list are refused naming the parameter") {
  AdminHarness api;
  addSimulatedSubmaps(*api.atlas);
  REQUIRE(api.call("PUT", "/v1/site", kJson, kMarsSite).status == 200);
  // CRS84 is a CRS of Earth: not offered on Mars.
  const auto crs84 = problemOf(
      api.get("/v1/ogc/collections/submaps/items?crs=http://www.opengis.net/def/crs/OGC/1.3/CRS84"),
      400);
  CHECK(crs84["field"] == "crs");
  CHECK(problemOf(api.get("/v1/ogc/collections/submaps/items?bbox=0,0,1,1&bbox-crs=EPSG:4326"),
                  400)["field"] == "bbox-crs");
  CHECK(problemOf(api.get("/v1/ogc/collections/submaps/items/1?crs=nonsense"), 400)["field"] ==
        "crs");
}

TEST_CASE(
    "GET /v1/region/mesh merges the box's submaps as atlas export region does, GLB through the "
    "Khronos validator") {
  INFO("the GLB checkers are installed by `make deps` (npm ci in " << TA_JS_DIR << ")");
  AdminHarness api;
  addSimulatedSubmaps(*api.atlas);
  storage::RegionQuery q;
  q.box = storage::Box3::of2d(0, 0, 20, 20);
  auto expected = storage::exportRegionMesh(*api.atlas, q, false);
  REQUIRE(expected.ok());
  const auto ply = api.get("/v1/region/mesh?bbox=0,0,20,20&format=ply");
  REQUIRE(ply.status == 200);
  auto same =
      storage::encodeExportMesh(*expected, storage::ExportFormat::kPly,
                                {"terrain-atlas region 0,0,20,20",
                                 "frame W (site: x east, y north, z up, metres)", "2 submaps"});
  REQUIRE(same.ok());
  CHECK(ply.body == *same);
  test::TempDir dir;
  for (const std::string format : {"glb", "glb-plain"}) {
    INFO(format);
    const auto r = api.get("/v1/region/mesh?bbox=0,0,20,20&format=" + format);
    REQUIRE(r.status == 200);
    CHECK(r.content_type == "model/gltf-binary");
    const auto file = writeFile(dir, format + ".glb", r.body);
    const auto run = test::runProgram(
        TA_NODE_PATH,
        {std::string(TA_JS_DIR) + "/check_glb.mjs", file.string(),
         format == "glb" ? "--draco" : "--plain", "--triangles",
         std::to_string(expected->mesh.triangleCount()), "--attributes", "_CLASS,_SLOPE_DEG"},
        std::chrono::seconds(120));
    INFO(run.output);
    REQUIRE(run.exit_code == 0);
    const auto report = json::parse(run.output.substr(0, run.output.find('\n')));
    CHECK(report["errors"] == 0);
  }
  // Clipped: no vertex outside the box.
  const auto clipped = api.get("/v1/region/mesh?bbox=9,6,13,10&format=obj&clip=true");
  REQUIRE(clipped.status == 200);
  std::istringstream lines(clipped.body);
  std::size_t vertices = 0;
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("v ", 0) != 0) continue;
    double x = 0, y = 0, z = 0;
    REQUIRE(std::sscanf(line.c_str(), "v %lf %lf %lf", &x, &y, &z) == 3);
    CHECK(x >= 9 - 1e-6);
    CHECK(x <= 13 + 1e-6);
    CHECK(y >= 6 - 1e-6);
    CHECK(y <= 10 + 1e-6);
    ++vertices;
  }
  CHECK(vertices > 0);
}

TEST_CASE(
    "region answers carry an ETag from the database: 304 on a match, a new tag after a pose edit "
    "or a site change") {
  AdminHarness api;
  addSimulatedSubmaps(*api.atlas);
  const std::string mesh = "/v1/region/mesh?bbox=0,0,20,20&format=ply";
  const std::string dem = "/v1/region/dem?bbox=6,6,12,10&cell_m=1";
  const std::string mesh_tag = headerOf(api.get(mesh), "ETag");
  const std::string dem_tag = headerOf(api.get(dem), "ETag");
  REQUIRE_FALSE(mesh_tag.empty());
  REQUIRE_FALSE(dem_tag.empty());
  // Another service over the same atlas gives the same tags: nothing of the process is in them.
  const api::Service other({"test", ":memory:"}, *api.atlas);
  api::Request req;
  req.method = "GET";
  req.target = mesh;
  req.headers = {{"authorization", "Bearer " + api.token}};
  CHECK(headerOf(other.handle(req), "ETag") == mesh_tag);

  const auto not_modified = api.call("GET", mesh, {{"if-none-match", mesh_tag}});
  CHECK(not_modified.status == 304);
  CHECK(not_modified.body.empty());
  CHECK(api.call("GET", dem, {{"if-none-match", dem_tag}}).status == 304);

  // Moving a submap in the box changes both.
  const auto first = api.getJson("/v1/submaps/1");
  const auto moved = api.call("PATCH", "/v1/submaps/1/pose", {kJson[0], {"if-match", "*"}},
                              json({{"t",
                                     {first["pose"]["t"][0].get<double>() + 0.5,
                                      first["pose"]["t"][1], first["pose"]["t"][2]}},
                                    {"q", first["pose"]["q"]}})
                                  .dump());
  INFO(moved.body);
  REQUIRE(moved.status == 200);
  CHECK(api.call("GET", mesh, {{"if-none-match", mesh_tag}}).status == 200);
  CHECK(headerOf(api.get(mesh), "ETag") != mesh_tag);
  const std::string dem_moved = headerOf(api.get(dem), "ETag");
  CHECK(dem_moved != dem_tag);
  // The GeoTIFF's CRS is the site's: a new site is a new DEM answer.
  REQUIRE(api.call("PUT", "/v1/site", kJson, kMarsSite).status == 200);
  CHECK(headerOf(api.get(dem), "ETag") != dem_moved);
}

TEST_CASE("region requests past their bounds answer 413 naming the parameter, bad ones 400") {
  AdminHarness api;
  addSimulatedSubmaps(*api.atlas);
  CHECK(problemOf(api.get("/v1/region/mesh?bbox=0,0,1000,1000"), 413)["field"] == "bbox");
  CHECK(problemOf(api.get("/v1/region/dem?bbox=0,0,1000,1000&cell_m=1"), 413)["field"] == "bbox");
  CHECK(problemOf(api.get("/v1/region/dem?bbox=0,0,400,400&cell_m=0.1"), 413)["field"] == "cell_m");
  CHECK(problemOf(api.get("/v1/region/mesh"), 400)["field"] == "bbox");
  CHECK(problemOf(api.get("/v1/region/mesh?bbox=1,2,3"), 400)["field"] == "bbox");
  CHECK(problemOf(api.get("/v1/region/mesh?bbox=5,0,1,1"), 400)["field"] == "bbox");
  CHECK(problemOf(api.get("/v1/region/mesh?bbox=0,0,1,nan"), 400)["field"] == "bbox");
  CHECK(problemOf(api.get("/v1/region/mesh?bbox=0,0,20,20&format=stl"), 400)["field"] == "format");
  CHECK(problemOf(api.get("/v1/region/mesh?bbox=0,0,20,20&clip=yes"), 400)["field"] == "clip");
  CHECK(problemOf(api.get("/v1/region/mesh?bbox=100,100,101,101"), 404)["field"] == "region");
  CHECK(problemOf(api.get("/v1/region/dem?bbox=0,0,2,2"), 400)["field"] == "cell_m");
  CHECK(problemOf(api.get("/v1/region/dem?bbox=0,0,2,2&cell_m=0"), 400)["field"] == "cell_m");
  CHECK(problemOf(api.get("/v1/region/dem?bbox=0,0,2,2&cell_m=1&format=png"), 400)["field"] ==
        "format");
  CHECK(problemOf(api.get("/v1/region/dem?bbox=0,0,0,2&cell_m=1"), 400)["field"] == "bbox");
}

TEST_CASE(
    "a submap's mesh answer carries an ETag of its version: 304 on a match, a new tag after a pose "
    "edit") {
  AdminHarness api;
  test::addSquare(*api.atlas, 1, test::poseAt(10, 20), 2.0);
  for (const std::string format : {"ply", "draco", "glb", "glb-plain", "obj"}) {
    INFO(format);
    const std::string target = "/v1/submaps/1/mesh?format=" + format;
    const auto first = api.get(target);
    REQUIRE(first.status == 200);
    const std::string tag = headerOf(first, "ETag");
    REQUIRE_FALSE(tag.empty());
    const auto again = api.call("GET", target, {{"if-none-match", tag}});
    CHECK(again.status == 304);
    CHECK(again.body.empty());
  }
  const std::string before = headerOf(api.get("/v1/submaps/1/mesh?format=ply&frame=site"), "ETag");
  CHECK(before != headerOf(api.get("/v1/submaps/1/mesh?format=ply"), "ETag"));
  REQUIRE(api.call("PATCH", "/v1/submaps/1/pose", {kJson[0], {"if-match", "*"}},
                   R"({"t": [11, 20, 0.5], "q": [1, 0, 0, 0]})")
              .status == 200);
  const auto moved =
      api.call("GET", "/v1/submaps/1/mesh?format=ply&frame=site", {{"if-none-match", before}});
  CHECK(moved.status == 200);
  CHECK(headerOf(moved, "ETag") != before);
}
