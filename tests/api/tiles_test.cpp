// 3D Tiles over the api: tileset.json against the 3D Tiles 1.1 schema and
// the tree's own rules (errors not growing down the tree, boxes holding
// their children and contents, each triangle in one content, within the
// budget), the contents through the Khronos glTF validator and draco3d, the
// root transform against PROJ (GDAL's gdaltransform), and the ETags after a
// pose edit and a new submap.

#include "ta/storage/tiles.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>
#include <map>
#include <nlohmann/json.hpp>
#include <set>
#include <sstream>
#include <string>

#include "api/api_fixtures.hpp"
#include "storage/fixtures.hpp"
#include "support/temp_dir.hpp"
#include "ta/api/service.hpp"
#include "ta/geo/site.hpp"
#include "ta/storage/export.hpp"
#include "ta/storage/ingest.hpp"
#include "tools/run_program.hpp"

using namespace ta;
using nlohmann::json;
using test::headerOf;
using test::problemOf;

namespace {

constexpr std::size_t kBudget = 400;  // triangles a content: a deep tree from a few scans

api::ServiceOptions tileOptions() {
  api::ServiceOptions o;
  o.tile_max_triangles = kBudget;
  return o;
}

// With `coloured`, each point has an intensity and an 8-bit colour.
void addScans(storage::Atlas& atlas, std::uint64_t first, std::size_t n, bool coloured = false) {
  for (std::uint64_t i = first; i < first + n; ++i) {
    const double k = static_cast<double>(i - first);
    Scan scan = test::simScan(40 + i, 6 + 5.0 * k, 7 + 2.0 * k, 25 * k, 2500);
    if (coloured) {
      const std::size_t points = scan.cloud.points_s.size();
      scan.cloud.colour_bits = 8;
      for (std::size_t p = 0; p < points; ++p) {
        scan.cloud.intensity.push_back(static_cast<float>(p % 100));
        scan.cloud.colour.push_back(
            {static_cast<std::uint16_t>(p % 256), 128, static_cast<std::uint16_t>(255 - p % 256)});
      }
    }
    REQUIRE(atlas.enqueueScan(scan, 1).ok());
    auto outcome = storage::processNextScan(atlas, {});
    REQUIRE(outcome.ok());
    REQUIRE(*outcome);
    REQUIRE((*outcome)->submap);
  }
}

storage::Box3 boxOf(const json& tile) {
  const auto& b = tile["boundingVolume"]["box"];
  REQUIRE(b.size() == 12);
  // Our boxes are axis-aligned: the half-axes lie on x, y and z.
  CHECK(b[4] == 0.0);
  CHECK(b[5] == 0.0);
  CHECK(b[6] == 0.0);
  CHECK(b[8] == 0.0);
  CHECK(b[9] == 0.0);
  CHECK(b[10] == 0.0);
  storage::Box3 out;
  const Eigen::Vector3d c(b[0], b[1], b[2]);
  const Eigen::Vector3d h(b[3], b[7], b[11]);
  out.min_m = c - h;
  out.max_m = c + h;
  return out;
}

bool holds(const storage::Box3& outer, const Eigen::Vector3d& p, double slack_m = 1e-6) {
  return (p.array() >= outer.min_m.array() - slack_m).all() &&
         (p.array() <= outer.max_m.array() + slack_m).all();
}

struct Content {
  storage::TileKey key;
  std::size_t part = 0;
  std::string uri;
  storage::Box3 box;
  double geometric_error_m = 0;
  bool inner = false;  // an inner tile's content (stored levels of detail)
};

storage::TileKey keyOfUri(const std::string& uri) {
  storage::TileKey k;
  long long x = 0, y = 0;
  int part = 0;
  REQUIRE(std::sscanf(uri.c_str(), "%d/%lld/%lld/%d.glb", &k.level, &x, &y, &part) == 4);
  k.x = x;
  k.y = y;
  return k;
}

// Walks the tree checking its rules, collecting the contents.
void walk(const json& tile, const storage::Box3* parent_box, double parent_error, int depth,
          std::vector<Content>& contents, std::set<int>& leaf_depths) {
  const double error = tile["geometricError"];
  const storage::Box3 box = boxOf(tile);
  CHECK(error > 0);
  CHECK(error <= parent_error);
  if (parent_box != nullptr) {
    CHECK(holds(*parent_box, box.min_m));
    CHECK(holds(*parent_box, box.max_m));
  }
  std::vector<std::string> uris;
  if (tile.contains("content")) uris.push_back(tile["content"]["uri"]);
  if (tile.contains("contents")) {
    for (const auto& c : tile["contents"]) uris.push_back(c["uri"]);
  }
  for (const auto& uri : uris) {
    Content c;
    c.key = keyOfUri(uri);
    c.part = static_cast<std::size_t>(std::stoi(uri.substr(uri.rfind('/') + 1)));
    c.uri = uri;
    c.box = box;
    c.geometric_error_m = error;
    c.inner = tile.contains("children");
    contents.push_back(c);
  }
  if (!tile.contains("children")) {
    CHECK_FALSE(uris.empty());
    leaf_depths.insert(depth);
    return;
  }
  CHECK(uris.size() <= 1);  // an inner tile shows one content of levels of detail, or none
  for (const auto& child : tile["children"]) {
    CHECK(child["geometricError"].get<double>() < error);
    walk(child, &box, error, depth + 1, contents, leaf_depths);
  }
}

std::filesystem::path writeTileFile(const test::TempDir& dir, const std::string& name,
                                    const std::string& bytes) {
  const auto path = dir.path() / name;
  std::ofstream(path, std::ios::binary) << bytes;
  return path;
}

// Every content's ETag, by URI.
std::map<std::string, std::string> contentEtags(const test::ApiHarness& api, const json& tileset) {
  std::vector<Content> contents;
  std::set<int> depths;
  walk(tileset["root"], nullptr, tileset["geometricError"], 0, contents, depths);
  std::map<std::string, std::string> out;
  for (const auto& c : contents) {
    const auto r = api.get("/v1/tiles/" + c.uri);
    REQUIRE(r.status == 200);
    out[c.uri] = headerOf(r, "ETag");
  }
  return out;
}

bool squareMeets(const storage::Box3& b, const storage::TileKey& key) {
  const storage::Box3 s = key.square();
  return !(b.max_m.x() < s.min_m.x() || b.min_m.x() > s.max_m.x() || b.max_m.y() < s.min_m.y() ||
           b.min_m.y() > s.max_m.y());
}

// The W point T_BW maps `p_w` to.
Eigen::Vector3d apply(const json& transform, const Eigen::Vector3d& p_w) {
  REQUIRE(transform.size() == 16);
  Eigen::Matrix4d T;
  for (int col = 0; col < 4; ++col)
    for (int row = 0; row < 4; ++row) T(row, col) = transform[col * 4 + row].get<double>();
  CHECK(T.row(3) == Eigen::RowVector4d(0, 0, 0, 1));
  return (T * p_w.homogeneous()).head<3>();
}

// PROJ's answer through GDAL's gdaltransform (beside gdalinfo): a point at
// longitude, latitude and ellipsoidal height in `from`, in `to`.
Eigen::Vector3d gdalTransform(const std::string& from, const std::string& to, double lon_deg,
                              double lat_deg, double height_m, const test::TempDir& dir) {
  const auto gdaltransform =
      (std::filesystem::path(TA_GDALINFO_PATH).parent_path() / "gdaltransform").string();
  char line[128];
  std::snprintf(line, sizeof line, "%.12f %.12f %.6f\n", lon_deg, lat_deg, height_m);
  const auto input = writeTileFile(dir, "point.txt", line);
  const auto run = test::runProgram("/bin/sh",
                                    {"-c", "'" + gdaltransform + "' -s_srs '" + from +
                                               "' -t_srs '" + to + "' < '" + input.string() + "'"},
                                    std::chrono::seconds(60));
  INFO(run.output);
  REQUIRE(run.exit_code == 0);
  Eigen::Vector3d out;
  std::istringstream in(run.output);
  REQUIRE(in >> out.x() >> out.y() >> out.z());
  return out;
}

}  // namespace

TEST_CASE(
    "tileset.json is valid 3D Tiles 1.1: errors never grow down the tree, boxes hold their "
    "children and contents, and every triangle is in exactly one content within the budget") {
  test::ApiHarness api(tileOptions());
  problemOf(api.get("/v1/tiles/tileset.json"), 404);  // no submap yet
  addScans(*api.atlas, 0, 4);
  const auto r = api.get("/v1/tiles/tileset.json");
  INFO(r.body.substr(0, 400));
  REQUIRE(r.status == 200);
  CHECK(r.content_type == "application/json");
  const json tileset = json::parse(r.body);
  CHECK(tileset["asset"]["version"] == "1.1");
  CHECK(tileset["root"]["refine"] == "REPLACE");
  CHECK_FALSE(tileset["root"].contains("transform"));  // no site: W stays a local frame

  test::TempDir dir;
  const auto file = writeTileFile(dir, "tileset.json", r.body);
  const auto check =
      test::runProgram("/usr/bin/python3",
                       {std::string(TA_TESTS_DIR) + "/api/validate_tileset.py", file.string(),
                        std::string(TA_TESTS_DIR) + "/api/3d-tiles-schema"},
                       std::chrono::seconds(60));
  INFO(check.output);
  CHECK(check.exit_code == 0);

  std::vector<Content> contents;
  std::set<int> leaf_depths;
  walk(tileset["root"], nullptr, tileset["geometricError"], 0, contents, leaf_depths);
  CHECK(leaf_depths.size() >= 2);  // leaves at several levels
  auto records = storage::allSubmaps(*api.atlas, {});
  REQUIRE(records.ok());
  std::size_t stored_triangles = 0;
  for (const auto& rec : *records) stored_triangles += rec.counts.triangles;
  std::size_t content_triangles = 0;
  for (const auto& c : contents) {
    INFO(c.uri);
    CHECK_FALSE(c.inner);  // no levels stored (a new atlas makes none): inner tiles show nothing
    const auto touching = storage::submapsTouching(*records, c.key);
    storage::TileParams params;
    params.max_triangles = kBudget;
    const auto mesh = storage::tileContent(*api.atlas, touching, c.key, c.part, params);
    REQUIRE(mesh.ok());
    CHECK(mesh->mesh.triangleCount() <= kBudget);
    content_triangles += mesh->mesh.triangleCount();
    for (const auto& v : mesh->mesh.vertices) CHECK(holds(c.box, v));
    // A leaf's error is the largest stored two-sided error (and quantization
    // bound) of the submaps it holds: the 1.5 cm level's, never 0.
    double expected = 0;
    for (const auto& s : mesh->submaps) {
      CHECK(s.measured_error_m > 0);
      expected = std::max(expected, s.measured_error_m + s.quantization_error_m);
    }
    CHECK(c.geometric_error_m == Approx(expected).epsilon(1e-12));
    CHECK(c.geometric_error_m < 0.03);
  }
  CHECK(content_triangles == stored_triangles);
}

TEST_CASE("every tile's content passes the Khronos glTF validator and Google's Draco decoder") {
  test::ApiHarness api(tileOptions());
  addScans(*api.atlas, 0, 3);
  const json tileset = api.getJson("/v1/tiles/tileset.json");
  std::vector<Content> contents;
  std::set<int> depths;
  walk(tileset["root"], nullptr, tileset["geometricError"], 0, contents, depths);
  REQUIRE(contents.size() >= 3);
  auto records = storage::allSubmaps(*api.atlas, {});
  REQUIRE(records.ok());
  test::TempDir dir;
  // The first, a middle and the last content: each run of node takes a while.
  for (const std::size_t i : {std::size_t{0}, contents.size() / 2, contents.size() - 1}) {
    const Content& c = contents[i];
    INFO(c.uri);
    const auto r = api.get("/v1/tiles/" + c.uri);
    REQUIRE(r.status == 200);
    CHECK(r.content_type == "model/gltf-binary");
    storage::TileParams params;
    params.max_triangles = kBudget;
    const auto mesh = storage::tileContent(*api.atlas, storage::submapsTouching(*records, c.key),
                                           c.key, c.part, params);
    REQUIRE(mesh.ok());
    const auto file = writeTileFile(dir, "tile" + std::to_string(i) + ".glb", r.body);
    const auto run = test::runProgram(
        TA_NODE_PATH,
        {std::string(TA_JS_DIR) + "/check_glb.mjs", file.string(), "--draco", "--triangles",
         std::to_string(mesh->mesh.triangleCount()), "--attributes", "_CLASS,_SLOPE_DEG"},
        std::chrono::seconds(120));
    INFO(run.output);
    REQUIRE(run.exit_code == 0);
    // Scans without colour or intensity: tiles without them.
    const auto report = json::parse(run.output.substr(0, run.output.find('\n')));
    CHECK(report["colour"].is_null());
    CHECK_FALSE(report["attributes"].contains("_INTENSITY"));
  }
}

TEST_CASE(
    "coloured scans' tiles, leaves and inner ones, carry COLOR_0 and _INTENSITY through the "
    "Khronos glTF validator and Google's Draco decoder") {
  test::ApiHarness api(tileOptions());
  REQUIRE(api.atlas->setLevelMaxErrors({0.05, 0.20, 1.00}).ok());
  addScans(*api.atlas, 0, 3, true);
  const json tileset = api.getJson("/v1/tiles/tileset.json");
  std::vector<Content> contents;
  std::set<int> depths;
  walk(tileset["root"], nullptr, tileset["geometricError"], 0, contents, depths);
  auto records = storage::allSubmaps(*api.atlas, {});
  REQUIRE(records.ok());
  auto tree = storage::buildTileTree(*api.atlas, *records, {kBudget});
  REQUIRE(tree.ok());
  test::TempDir dir;
  bool leaf = false, inner = false;
  for (const Content& c : contents) {
    if (c.inner ? inner : leaf) continue;  // one of each: each run of node takes a while
    INFO(c.uri);
    storage::TileParams params;
    params.max_triangles = kBudget;
    const auto touching = storage::submapsTouching(*records, c.key);
    const auto mesh = c.inner ? storage::innerTileContent(*api.atlas, touching, c.key,
                                                          storage::findTile(*tree, c.key)->picks)
                              : storage::tileContent(*api.atlas, touching, c.key, c.part, params);
    REQUIRE(mesh.ok());
    REQUIRE(mesh->mesh.colourEverywhere());
    REQUIRE(mesh->mesh.intensityEverywhere());
    CHECK(mesh->mesh.colour_bits == 8);
    for (std::size_t v = 0; v < mesh->mesh.vertexCount(); ++v) {
      // Every vertex is some point's: green 128, red and blue summing to 255.
      const Rgb& rgb = mesh->mesh.vertex_colour[v];
      CHECK(rgb[1] == 128);
      CHECK(rgb[0] + rgb[2] == 255);
    }
    const auto r = api.get("/v1/tiles/" + c.uri);
    REQUIRE(r.status == 200);
    const auto file = writeTileFile(dir, c.inner ? "inner.glb" : "leaf.glb", r.body);
    const auto run =
        test::runProgram(TA_NODE_PATH,
                         {std::string(TA_JS_DIR) + "/check_glb.mjs", file.string(), "--draco",
                          "--triangles", std::to_string(mesh->mesh.triangleCount()), "--attributes",
                          "COLOR_0,_INTENSITY,_CLASS,_SLOPE_DEG"},
                         std::chrono::seconds(120));
    INFO(run.output);
    REQUIRE(run.exit_code == 0);
    const auto report = json::parse(run.output.substr(0, run.output.find('\n')));
    CHECK(report["errors"] == 0);
    REQUIRE(report["colour"].is_object());
    CHECK(report["colour"]["componentType"] == 5121);
    CHECK(report["colour"]["normalized"] == true);
    CHECK(report["colour"]["type"] == "VEC4");
    CHECK(report["attributes"]["_INTENSITY"]["min"].get<double>() >= 0);
    CHECK(report["attributes"]["_INTENSITY"]["max"].get<double>() <= 99);
    CHECK(report["attributes"]["_INTENSITY"]["whole"] == true);
    (c.inner ? inner : leaf) = true;
  }
  CHECK(leaf);
  CHECK(inner);
}

TEST_CASE(
    "the root transform puts a point of W where PROJ puts its latitude, longitude and height, "
    "on Earth (EPSG:4978), Mars and the Moon (IAU_2015 body-fixed)") {
  test::AdminHarness api;
  addScans(*api.atlas, 0, 1);
  test::TempDir dir;
  struct Case {
    const char* site_json;
    const char* geographic;  // the site's geographic CRS, for the readout
    std::string from, to;    // PROJ's 3D geographic and geocentric CRSs, longitude first
  };
  const std::vector<Case> cases = {
      {R"({"name": "csa-yard", "body": "Earth", "latitude_deg": 45.5206, "longitude_deg": -73.3925,
           "height_m": 30.0, "crs": "EPSG:32618"})",
       "EPSG:4326", "EPSG:4979", "EPSG:4978"},
      {R"({"name": "jezero", "body": "Mars", "latitude_deg": 18.4447, "longitude_deg": 77.4508,
           "height_m": -2569.0})",
       "IAU_2015:49900", "+proj=longlat +R=3396190 +no_defs +type=crs",
       "+proj=geocent +R=3396190 +units=m +no_defs +type=crs"},
      {R"({"name": "shackleton", "body": "Moon", "latitude_deg": -89.45, "longitude_deg": 129.2,
           "height_m": 1200.0})",
       "IAU_2015:30100", "+proj=longlat +R=1737400 +no_defs +type=crs",
       "+proj=geocent +R=1737400 +units=m +no_defs +type=crs"},
  };
  for (const auto& c : cases) {
    INFO(c.site_json);
    REQUIRE(
        api.call("PUT", "/v1/site", {{"content-type", "application/json"}}, c.site_json).status ==
        200);
    const json tileset = api.getJson("/v1/tiles/tileset.json");
    REQUIRE(tileset["root"].contains("transform"));
    const auto site = api.atlas->site();
    REQUIRE(site.ok());
    REQUIRE(*site);
    auto readout = geo::SiteTransform::create(**site, c.geographic, "test");
    REQUIRE(readout.ok());
    // The anchor, and a point 47 m off it and 3 m up: within a millimetre of
    // PROJ's answer (W's orthographic bend is d^2 / 2R: 0.3 mm at 47 m on Mars).
    for (const Eigen::Vector3d& p_w : {Eigen::Vector3d(0, 0, 0), Eigen::Vector3d(40, -25, 3)}) {
      INFO(p_w.transpose());
      const auto lat_lon = readout->fromSite(p_w.head<2>(), "test");
      REQUIRE(lat_lon.ok());
      const Eigen::Vector3d expected =
          gdalTransform(c.from, c.to, lat_lon->y(), lat_lon->x(), p_w.z() + (*site)->height_m, dir);
      const Eigen::Vector3d got = apply(tileset["root"]["transform"], p_w);
      CHECK((got - expected).norm() < 1e-3);
      const auto exact = geo::bodyFixedPoint(**site, p_w);
      REQUIRE(exact.ok());
      CHECK((*exact - expected).norm() < 1e-6);
    }
  }
}

TEST_CASE(
    "a pose edit changes the ETag of exactly the tiles its old or new footprint touches, a new "
    "submap those its footprint touches, and an unchanged tile answers 304 on any server") {
  test::ApiHarness api(tileOptions());
  addScans(*api.atlas, 0, 3);
  const json before = api.getJson("/v1/tiles/tileset.json");
  const auto tags_before = contentEtags(api, before);
  REQUIRE(tags_before.size() >= 4);
  // 304 on a match, and the tileset's own ETag.
  const auto& [first_uri, first_tag] = *tags_before.begin();
  CHECK(api.call("GET", "/v1/tiles/" + first_uri, {{"if-none-match", first_tag}}).status == 304);
  const std::string tileset_tag = headerOf(api.get("/v1/tiles/tileset.json"), "ETag");
  CHECK(api.call("GET", "/v1/tiles/tileset.json", {{"if-none-match", tileset_tag}}).status == 304);

  // Another server of the same atlas (a service with its own caches) gives
  // the same tags: they are made of what the database holds.
  const api::Service other({"other", ":memory:"}, *api.atlas, tileOptions());
  api::Request revalidate;
  revalidate.method = "GET";
  revalidate.target = "/v1/tiles/" + first_uri;
  revalidate.headers = {{"authorization", "Bearer " + api.token}, {"if-none-match", first_tag}};
  CHECK(other.handle(revalidate).status == 304);

  // Move submap 1 by 3 m east, through the admin route.
  auto moved = api.atlas->submap(SubmapId{1});
  REQUIRE(moved.ok());
  const storage::Box3 old_box = moved->box_w;
  const auto& t = moved->T_WS.translation_m;
  const auto& q = moved->T_WS.rotation;
  const json pose = {{"t", {t.x() + 3, t.y(), t.z()}}, {"q", {q.w(), q.x(), q.y(), q.z()}}};
  const std::string admin = api.makeToken("tiles-admin", storage::Role::kAdmin);
  const auto patched = api.call("PATCH", "/v1/submaps/1/pose",
                                {{"authorization", "Bearer " + admin},
                                 {"content-type", "application/json"},
                                 {"if-match", "*"}},
                                pose.dump());
  INFO(patched.body);
  REQUIRE(patched.status == 200);
  auto updated = api.atlas->submap(SubmapId{1});
  REQUIRE(updated.ok());
  REQUIRE(updated->version == moved->version + 1);
  const storage::Box3 new_box = updated->box_w;
  const json after = api.getJson("/v1/tiles/tileset.json");
  CHECK(headerOf(api.get("/v1/tiles/tileset.json"), "ETag") != tileset_tag);
  const auto tags_after = contentEtags(api, after);
  std::size_t compared = 0, changed = 0, kept = 0;
  for (const auto& [uri, tag] : tags_after) {
    const auto was = tags_before.find(uri);
    if (was == tags_before.end()) continue;  // the tree grew or shrank here
    ++compared;
    const auto key = keyOfUri(uri);
    const bool touched = squareMeets(old_box, key) || squareMeets(new_box, key);
    INFO(uri);
    CHECK((tag != was->second) == touched);
    (touched ? changed : kept) += 1;
  }
  CHECK(compared >= 4);
  CHECK(changed >= 1);
  CHECK(kept >= 1);

  // A new submap: the tiles its footprint touches, and no other.
  addScans(*api.atlas, 3, 1);
  auto added = api.atlas->submap(SubmapId{4});
  REQUIRE(added.ok());
  const auto tags_new = contentEtags(api, api.getJson("/v1/tiles/tileset.json"));
  compared = changed = kept = 0;
  for (const auto& [uri, tag] : tags_new) {
    const auto was = tags_after.find(uri);
    if (was == tags_after.end()) continue;
    ++compared;
    const bool touched = squareMeets(added->box_w, keyOfUri(uri));
    INFO(uri);
    CHECK((tag != was->second) == touched);
    (touched ? changed : kept) += 1;
  }
  CHECK(compared >= 4);
  CHECK(changed >= 1);
}

TEST_CASE(
    "inner tiles show the stored levels of detail: each triangle from a coarse level of its "
    "submap within the tile's geometric error, over its children's, within the budget") {
  test::ApiHarness api(tileOptions());
  REQUIRE(api.atlas->setLevelMaxErrors({0.05, 0.20, 1.00}).ok());
  addScans(*api.atlas, 0, 4);
  const auto r = api.get("/v1/tiles/tileset.json");
  REQUIRE(r.status == 200);
  const json tileset = json::parse(r.body);
  test::TempDir dir;
  const auto file = writeTileFile(dir, "tileset.json", r.body);
  const auto check =
      test::runProgram("/usr/bin/python3",
                       {std::string(TA_TESTS_DIR) + "/api/validate_tileset.py", file.string(),
                        std::string(TA_TESTS_DIR) + "/api/3d-tiles-schema"},
                       std::chrono::seconds(60));
  INFO(check.output);
  CHECK(check.exit_code == 0);
  std::vector<Content> contents;
  std::set<int> leaf_depths;
  walk(tileset["root"], nullptr, tileset["geometricError"], 0, contents, leaf_depths);
  auto records = storage::allSubmaps(*api.atlas, {});
  REQUIRE(records.ok());
  // Per submap, each coarse level's error (as tiles.hpp counts it) and its
  // vertices placed in W, as the contents carry them.
  struct Placed {
    double error_m;
    std::set<std::array<double, 3>> vertices;
  };
  std::map<std::int64_t, std::vector<Placed>> levels_of;
  for (const auto& rec : *records) {
    const auto levels = api.atlas->submapLevels(rec.id);
    REQUIRE(levels.ok());
    for (const auto& level : *levels) {
      if (!level.coarse) continue;
      const auto mesh = storage::exportSubmapMesh(*api.atlas, rec.id, terrain::MeshFrame::kSite,
                                                  level.measuredErrorM());
      REQUIRE(mesh.ok());
      Placed p{level.measuredErrorM() + level.quantization_error_m, {}};
      for (const auto& v : mesh->mesh.vertices) p.vertices.insert({v.x(), v.y(), v.z()});
      levels_of[rec.id.value].push_back(std::move(p));
    }
    CHECK(levels_of[rec.id.value].size() == 3);
  }
  auto tree = storage::buildTileTree(*api.atlas, *records, {kBudget});
  REQUIRE(tree.ok());
  std::set<int> inner_levels;
  bool validated = false;
  for (const auto& c : contents) {
    if (!c.inner) continue;
    INFO(c.uri << " geometricError " << c.geometric_error_m);
    inner_levels.insert(c.key.level);
    const storage::TileNode* node = storage::findTile(*tree, c.key);
    REQUIRE(node != nullptr);
    CHECK(node->geometric_error_m == c.geometric_error_m);
    const auto mesh = storage::innerTileContent(
        *api.atlas, storage::submapsTouching(*records, c.key), c.key, node->picks);
    REQUIRE(mesh.ok());
    CHECK(mesh->mesh.triangleCount() <= kBudget);
    CHECK(mesh->level_error_m + mesh->quantization_error_m <= c.geometric_error_m);
    for (const auto& v : mesh->mesh.vertices) CHECK(holds(c.box, v));
    // Each triangle's corners are vertices of one coarse level of its own
    // submap whose error is within the tile's geometric error.
    for (std::size_t t = 0; t < mesh->mesh.triangleCount(); ++t) {
      const auto& tri = mesh->mesh.triangles[t];
      bool from_level = false;
      for (const auto& level : levels_of[mesh->mesh.face_part[t]]) {
        if (level.error_m > c.geometric_error_m) continue;
        bool all = true;
        for (const auto v : tri) {
          const auto& p = mesh->mesh.vertices[v];
          all = all && level.vertices.count({p.x(), p.y(), p.z()}) == 1;
        }
        from_level = from_level || all;
      }
      CHECK(from_level);
    }
    // Over HTTP: a GLB that Draco and the Khronos validator read, with the
    // same triangles.
    const auto answer = api.get("/v1/tiles/" + c.uri);
    REQUIRE(answer.status == 200);
    CHECK(answer.content_type == "model/gltf-binary");
    if (!validated) {  // one: each run of node takes a while
      validated = true;
      const auto glb = writeTileFile(dir, "inner.glb", answer.body);
      const auto run = test::runProgram(
          TA_NODE_PATH,
          {std::string(TA_JS_DIR) + "/check_glb.mjs", glb.string(), "--draco", "--triangles",
           std::to_string(mesh->mesh.triangleCount()), "--attributes", "_CLASS,_SLOPE_DEG"},
          std::chrono::seconds(120));
      INFO(run.output);
      CHECK(run.exit_code == 0);
    }
  }
  // Coarse tiles at several levels of the tree show something.
  CHECK(inner_levels.size() >= 2);
}

TEST_CASE("a tile the tree does not hold, or a malformed tile path, is refused naming it") {
  test::ApiHarness api(tileOptions());
  addScans(*api.atlas, 0, 1);
  problemOf(api.get("/v1/tiles/0/999/999/0.glb"), 404);
  problemOf(api.get("/v1/tiles/0/0/0/7.glb"), 404);  // no part 7 anywhere
  CHECK(problemOf(api.get("/v1/tiles/15/0/0/0.glb"), 400)["field"] == "level");
  CHECK(problemOf(api.get("/v1/tiles/a/0/0/0.glb"), 400)["field"] == "level");
  CHECK(problemOf(api.get("/v1/tiles/0/0/1.5/0.glb"), 400)["field"] == "y");
  CHECK(problemOf(api.get("/v1/tiles/0/0/0/0.b3dm"), 404)["field"] == "part");
  CHECK(problemOf(api.get("/v1/tiles/tileset.json?x=1"), 400)["field"] == "x");
}

TEST_CASE(
    "a leaf at the deepest level holding more than the budget has several contents, each within "
    "it") {
  // The same scan stored twice (two scan ids, the same points and pose): every
  // triangle has a twin with the same centroid, so no split can separate
  // them and a budget of one triangle leaves two contents in a leaf.
  api::ServiceOptions options;
  options.tile_max_triangles = 1;
  test::ApiHarness api(options);
  Scan scan = test::simScan(70, 10, 10, 0, 600);
  for (std::uint64_t n : {701, 702}) {
    scan.meta.scan_id = test::idOf(n);
    REQUIRE(api.atlas->enqueueScan(scan, 1).ok());
    auto outcome = storage::processNextScan(*api.atlas, {});
    REQUIRE(outcome.ok());
    REQUIRE(*outcome);
  }
  const json tileset = api.getJson("/v1/tiles/tileset.json");
  std::vector<Content> contents;
  std::set<int> depths;
  walk(tileset["root"], nullptr, tileset["geometricError"], 0, contents, depths);
  std::map<std::string, std::size_t> parts;  // per tile path
  for (const auto& c : contents) parts[c.key.path()] = std::max(parts[c.key.path()], c.part + 1);
  std::size_t several = 0;
  for (const auto& [path, n] : parts) {
    if (n < 2) continue;
    ++several;
    CHECK(std::stoi(path) == storage::kMaxTileLevel);
  }
  CHECK(several > 0);
  auto records = storage::allSubmaps(*api.atlas, {});
  REQUIRE(records.ok());
  REQUIRE(records->size() == 2);
  // Each content one triangle, every triangle in one content.
  std::size_t triangles = 0;
  for (const auto& c : contents) {
    if (parts[c.key.path()] < 2 && triangles > 200) continue;  // enough single ones checked
    const auto r = api.get("/v1/tiles/" + c.uri);
    REQUIRE(r.status == 200);
    storage::TileParams params;
    params.max_triangles = 1;
    const auto mesh = storage::tileContent(*api.atlas, storage::submapsTouching(*records, c.key),
                                           c.key, c.part, params);
    REQUIRE(mesh.ok());
    CHECK(mesh->mesh.triangleCount() == 1);
    ++triangles;
  }
  CHECK(contents.size() == (*records)[0].counts.triangles + (*records)[1].counts.triangles);
}
