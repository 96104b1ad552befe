// `atlas export` and `atlas dem import` as a user runs them, on an atlas made
// from simulated scans: the files are read back by third-party readers
// (the Khronos glTF validator and Google's Draco decoder under node,
// GDAL's gdalinfo and gdal_translate) and compared with the atlas and the
// simulator's ground truth.

#include "ta/storage/export.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>

#include "storage/fixtures.hpp"
#include "support/temp_dir.hpp"
#include "ta/formats/esri_grid.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/sim/dem.hpp"
#include "tools/run_atlas.hpp"
#include "tools/run_program.hpp"

using ta::test::exitCode;
using ta::test::runAtlas;
using ta::test::runProgram;
using Json = nlohmann::json;

namespace {

constexpr std::chrono::seconds kExportTimeout{300};

// An atlas of three flat-zone scans (ingested by `atlas ingest`) and the
// site's 1 m DEM (by `atlas dem import`), in dir/.
struct SimAtlas {
  ta::test::TempDir dir;
  std::string db;
  std::filesystem::path campaign;

  SimAtlas() {
    campaign = dir.path() / "campaign";
    ta::sim::CampaignParams params;
    params.poses = {{8, 8, 0}, {14, 10, 120}, {6, 14, -60}};
    params.lidar.target_points = 5000;
    REQUIRE(ta::sim::runCampaign(ta::test::site(), params, campaign).ok());
    REQUIRE(ta::sim::writeDem(ta::test::site(), 1.0, campaign).ok());
    db = (dir.path() / "atlas.db").string();
    const auto ingest =
        runAtlas({"ingest", "--no-levels", campaign.string(), "--db", db}, kExportTimeout);
    INFO(ingest.output);
    REQUIRE(exitCode(ingest) == 0);
    const auto dem =
        runAtlas({"dem", "import", (campaign / "dem.asc").string(), "--db", db}, kExportTimeout);
    INFO(dem.output);
    REQUIRE(exitCode(dem) == 0);
  }

  // Labels the first submap `hill` with probability 0.8, whatever the
  // default model made of it at ingest.
  void classifyFirst() const {
    auto atlas = ta::storage::Atlas::open(db);
    REQUIRE(atlas.ok());
    ta::storage::SubmapClass c;
    c.terrain_class = ta::TerrainClass::kHill;
    c.probability = {0.1, 0.8, 0.1};
    c.model_version = 1;
    REQUIRE((*atlas)->setSubmapClass(submaps().front().id, c).ok());
  }

  // The class code a submap's export carries: its class, or -1 unclassified.
  static int classCode(const ta::storage::SubmapRecord& r) {
    return r.classification ? static_cast<int>(r.classification->terrain_class) : -1;
  }

  std::vector<ta::storage::SubmapRecord> submaps() const {
    auto atlas = ta::storage::Atlas::open(db, {.create = false, .read_only = true});
    REQUIRE(atlas.ok());
    auto all = ta::storage::allSubmaps(**atlas, {});
    REQUIRE(all.ok());
    return *all;
  }
};

// gdalinfo -json's JSON. GDAL 3.6 also prints two "PROJ: proj_get_ellipsoid"
// errors for an engineering CRS (it tries a WGS 84 extent); they go to
// stderr, which runProgram merges, and do not change the JSON.
Json gdalInfoJson(const std::filesystem::path& tif) {
  const auto info = runProgram(TA_GDALINFO_PATH, {"-json", tif.string()});
  INFO(info.output);
  REQUIRE(info.exit_code == 0);
  const auto first = info.output.find('{'), last = info.output.rfind('}');
  REQUIRE(first != std::string::npos);
  return Json::parse(info.output.substr(first, last - first + 1));
}

std::string readAll(const std::filesystem::path& p) {
  std::ifstream in(p, std::ios::binary);
  std::stringstream s;
  s << in.rdbuf();
  return s.str();
}

// Runs tests/js/check_glb.mjs on a GLB; returns what it printed as JSON.
Json checkGlb(const std::filesystem::path& glb, const std::vector<std::string>& extra) {
  INFO("the GLB checkers are installed by `make deps` (npm ci in " << TA_JS_DIR << ")");
  REQUIRE(std::filesystem::exists(std::filesystem::path(TA_JS_DIR) / "node_modules" /
                                  "gltf-validator"));
  REQUIRE(std::filesystem::exists(std::filesystem::path(TA_JS_DIR) / "node_modules" / "draco3d"));
  std::vector<std::string> args = {std::string(TA_JS_DIR) + "/check_glb.mjs", glb.string()};
  args.insert(args.end(), extra.begin(), extra.end());
  const auto run = runProgram(TA_NODE_PATH, args);
  INFO(run.output);
  REQUIRE(run.exit_code == 0);
  const auto line = run.output.substr(0, run.output.find('\n'));
  return Json::parse(line);
}

// The files in a directory, by name, but SQLite's own -wal and -shm beside
// an atlas: exports leave no temporary files.
std::vector<std::string> filesIn(const std::filesystem::path& dir) {
  std::vector<std::string> names;
  for (const auto& e : std::filesystem::directory_iterator(dir)) {
    const std::string name = e.path().filename().string();
    if (name.size() > 4 && (name.ends_with("-wal") || name.ends_with("-shm"))) continue;
    names.push_back(name);
  }
  std::sort(names.begin(), names.end());
  return names;
}

// A binary PLY written by writeMergedPly, read back.
struct PlyFaces {
  std::vector<Eigen::Vector3d> vertices;
  std::vector<std::array<std::uint32_t, 3>> faces;
  std::vector<std::int32_t> submap;
  std::vector<std::uint8_t> terrain_class;
  std::vector<float> slope_deg;
};

PlyFaces readMergedPly(const std::string& bytes) {
  const auto end = bytes.find("end_header\n");
  REQUIRE(end != std::string::npos);
  const std::string header = bytes.substr(0, end);
  REQUIRE_THAT(header, Catch::Contains("property double x") &&
                           Catch::Contains("property float slope_deg") &&
                           Catch::Contains("property uchar terrain_class") &&
                           Catch::Contains("property int submap_id"));
  auto countOf = [&](const std::string& element) {
    const auto at = header.find("element " + element + " ");
    REQUIRE(at != std::string::npos);
    return static_cast<std::size_t>(std::stoull(header.substr(at + element.size() + 9)));
  };
  PlyFaces ply;
  const std::size_t nv = countOf("vertex"), nf = countOf("face");
  std::size_t at = end + 11;
  REQUIRE(bytes.size() == at + nv * 24 + nf * 22);
  auto take = [&](void* out, std::size_t n) {
    std::memcpy(out, bytes.data() + at, n);
    at += n;
  };
  for (std::size_t i = 0; i < nv; ++i) {
    double v[3];
    take(v, sizeof v);
    ply.vertices.emplace_back(v[0], v[1], v[2]);
  }
  for (std::size_t i = 0; i < nf; ++i) {
    std::uint8_t n;
    take(&n, 1);
    REQUIRE(n == 3);
    std::array<std::uint32_t, 3> f;
    take(f.data(), 12);
    ply.faces.push_back(f);
    std::int32_t s;
    take(&s, 4);
    ply.submap.push_back(s);
    std::uint8_t c;
    take(&c, 1);
    ply.terrain_class.push_back(c);
    float slope;
    take(&slope, 4);
    ply.slope_deg.push_back(slope);
  }
  return ply;
}

}  // namespace

TEST_CASE(
    "atlas export region writes GLB that the Khronos validator passes and draco3d decodes to the "
    "merged counts") {
  SimAtlas sim;
  sim.classifyFirst();
  const auto records = sim.submaps();
  REQUIRE(records.size() == 3);
  std::size_t triangles = 0, vertices = 0;
  for (const auto& r : records) {
    triangles += r.counts.triangles;
    vertices += r.counts.vertices;
  }
  const auto out = sim.dir.path() / "out";
  std::filesystem::create_directory(out);

  const auto glb = runAtlas({"export", "region", "--db", sim.db, "--bbox", "0,0,60,30", "-o",
                             (out / "region.glb").string()},
                            kExportTimeout);
  INFO(glb.output);
  REQUIRE(exitCode(glb) == 0);
  CHECK_THAT(glb.output, Catch::Contains("3 submaps") &&
                             Catch::Contains(std::to_string(triangles) + " triangles"));
  const auto draco = checkGlb(
      out / "region.glb",
      {"--draco", "--triangles", std::to_string(triangles), "--attributes", "_CLASS,_SLOPE_DEG"});
  CHECK(draco["errors"] == 0);
  CHECK(draco["draco_primitives"] == 1);
  CHECK(draco["attributes"]["_SLOPE_DEG"]["max"].get<double>() > 0);
  int lo = 3, hi = -2;  // the codes the submaps carry (the first a hill)
  for (const auto& r : sim.submaps())
    lo = std::min(lo, SimAtlas::classCode(r)), hi = std::max(hi, SimAtlas::classCode(r));
  CHECK(draco["attributes"]["_CLASS"]["min"] == static_cast<double>(lo));
  CHECK(draco["attributes"]["_CLASS"]["max"] == static_cast<double>(hi));

  const auto plain = runAtlas({"export", "region", "--db", sim.db, "--bbox", "0,0,60,30",
                               "--format", "glb-plain", "-o", (out / "plain.glb").string()},
                              kExportTimeout);
  REQUIRE(exitCode(plain) == 0);
  const auto p = checkGlb(out / "plain.glb",
                          {"--plain", "--triangles", std::to_string(triangles), "--vertices",
                           std::to_string(vertices), "--attributes", "_CLASS,_SLOPE_DEG"});
  CHECK(p["errors"] == 0);
  CHECK(filesIn(out) == std::vector<std::string>{"plain.glb", "region.glb"});
}

TEST_CASE(
    "atlas export region --clip cuts the merged mesh to the box, with class and slope per face in "
    "PLY") {
  SimAtlas sim;
  const auto records = sim.submaps();
  const auto out = sim.dir.path() / "clip.ply";
  const auto run = runAtlas({"export", "region", "--db", sim.db, "--bbox", "7,7,12,11", "--clip",
                             "--format", "ply", "-o", out.string()},
                            kExportTimeout);
  INFO(run.output);
  REQUIRE(exitCode(run) == 0);
  const auto ply = readMergedPly(readAll(out));
  REQUIRE(!ply.faces.empty());
  double area = 0;
  for (std::size_t f = 0; f < ply.faces.size(); ++f) {
    const auto& a = ply.vertices[ply.faces[f][0]];
    const auto& b = ply.vertices[ply.faces[f][1]];
    const auto& c = ply.vertices[ply.faces[f][2]];
    area += 0.5 * std::abs((b - a).x() * (c - a).y() - (c - a).x() * (b - a).y());
    CHECK(ply.slope_deg[f] >= 0);
    CHECK(ply.slope_deg[f] <= 90);
    // The class of the face's submap (classified at ingest), 255 if none.
    const auto of = std::find_if(records.begin(), records.end(),
                                 [&](const auto& r) { return r.id.value == ply.submap[f]; });
    REQUIRE(of != records.end());
    const int code = SimAtlas::classCode(*of);
    CHECK(static_cast<int>(ply.terrain_class[f]) == (code < 0 ? 255 : code));
  }
  for (const auto& v : ply.vertices) {
    CHECK(v.x() >= 7 - 1e-9);
    CHECK(v.x() <= 12 + 1e-9);
    CHECK(v.y() >= 7 - 1e-9);
    CHECK(v.y() <= 11 + 1e-9);
  }
  // The box is 20 m^2 in front of the first rover; the scans overlap there,
  // so each covering submap adds up to the box's area.
  CHECK(area > 15);
  CHECK(area <= 20.0 * static_cast<double>(records.size()) + 1e-6);

  // The same box unclipped keeps whole submaps: more area, vertices outside.
  const auto whole = sim.dir.path() / "whole.ply";
  REQUIRE(exitCode(runAtlas({"export", "region", "--db", sim.db, "--bbox", "7,7,12,11", "--format",
                             "ply", "-o", whole.string()},
                            kExportTimeout)) == 0);
  const auto all = readMergedPly(readAll(whole));
  CHECK(all.faces.size() > ply.faces.size());
}

TEST_CASE(
    "atlas export submap writes GLB, PLY and OBJ in the site or sensor frame with the stored "
    "counts") {
  SimAtlas sim;
  const auto records = sim.submaps();
  const auto& r = records.front();
  const std::string id = std::to_string(r.id.value);
  const auto dir = sim.dir.path();

  REQUIRE(exitCode(runAtlas({"export", "submap", id, "--db", sim.db, "--format", "ply", "-o",
                             (dir / "s.ply").string()},
                            kExportTimeout)) == 0);
  const auto ply = readMergedPly(readAll(dir / "s.ply"));
  CHECK(ply.vertices.size() == r.counts.vertices);
  CHECK(ply.faces.size() == r.counts.triangles);
  // Per-face slope in W, the statistic's own definition: their count-weighted
  // mean is the submap's mean_slope_deg, up to Draco's quantization (the
  // statistic is of the mesh as built, the export of the stored mesh).
  double sum = 0;
  for (float s : ply.slope_deg) sum += s;
  CHECK(sum / static_cast<double>(ply.slope_deg.size()) ==
        Approx(r.statistics.mean_slope_deg).margin(0.3));
  for (auto s : ply.submap) CHECK(s == r.id.value);
  // Site frame: inside the submap's W box.
  for (const auto& v : ply.vertices) {
    CHECK(v.x() >= r.box_w.min_m.x() - 1e-3);
    CHECK(v.x() <= r.box_w.max_m.x() + 1e-3);
  }

  REQUIRE(exitCode(runAtlas({"export", "submap", id, "--db", sim.db, "--format", "obj", "--frame",
                             "sensor", "-o", (dir / "s.obj").string()},
                            kExportTimeout)) == 0);
  std::istringstream obj(readAll(dir / "s.obj"));
  std::size_t v = 0, f = 0;
  double max_abs_y = 0;
  for (std::string line; std::getline(obj, line);) {
    if (line.rfind("v ", 0) == 0) {
      ++v;
      std::istringstream xyz(line.substr(2));
      double x, y, z;
      xyz >> x >> y >> z;
      max_abs_y = std::max(max_abs_y, std::abs(y));
    }
    if (line.rfind("f ", 0) == 0) ++f;
  }
  CHECK(v == r.counts.vertices);
  CHECK(f == r.counts.triangles);
  CHECK(max_abs_y <
        r.sensor.max_range_m);  // sensor frame: around the LIDAR, not at the site's (8, 8)

  REQUIRE(
      exitCode(runAtlas({"export", "submap", id, "--db", sim.db, "-o", (dir / "s.glb").string()},
                        kExportTimeout)) == 0);
  const auto glb =
      checkGlb(dir / "s.glb", {"--draco", "--triangles", std::to_string(r.counts.triangles),
                               "--attributes", "_CLASS,_SLOPE_DEG"});
  CHECK(glb["errors"] == 0);
  REQUIRE(exitCode(runAtlas({"export", "submap", id, "--db", sim.db, "--frame", "sensor",
                             "--format", "glb-plain", "-o", (dir / "s-plain.glb").string()},
                            kExportTimeout)) == 0);
  const auto plain =
      checkGlb(dir / "s-plain.glb", {"--plain", "--triangles", std::to_string(r.counts.triangles),
                                     "--vertices", std::to_string(r.counts.vertices)});
  CHECK(plain["errors"] == 0);
}

TEST_CASE(
    "atlas export dem writes a GeoTIFF that gdalinfo reads: submap heights where they cover, the "
    "DEM elsewhere, "
    "nodata outside") {
  SimAtlas sim;
  const auto tif = sim.dir.path() / "fused.tif";
  // The box reaches 2 m past the site (and its DEM) on the west and south.
  const auto run = runAtlas(
      {"export", "dem", "--db", sim.db, "--bbox=-2,-2,30,20", "--cell", "0.25", "-o", tif.string()},
      kExportTimeout);
  INFO(run.output);
  REQUIRE(exitCode(run) == 0);
  CHECK_THAT(run.output, Catch::Contains("128 x 88 cells of 0.25 m") &&
                             Catch::Contains("terrain-atlas site frame W"));

  const Json j = gdalInfoJson(tif);
  CHECK(j["driverShortName"] == "GTiff");
  CHECK(j["size"] == Json::array({128, 88}));
  CHECK(j["geoTransform"] == Json::array({-2.0, 0.25, 0.0, 20.0, 0.0, -0.25}));
  CHECK(j["bands"].size() == 1);
  CHECK(j["bands"][0]["type"] == "Float32");
  CHECK(j["bands"][0]["noDataValue"] == -9999.0);
  CHECK_THAT(j["coordinateSystem"]["wkt"].get<std::string>(),
             Catch::Contains("terrain-atlas site frame W"));

  // Every cell back through GDAL (as an ESRI grid our parser reads).
  const auto asc = sim.dir.path() / "fused.asc";
  REQUIRE(runProgram(TA_GDAL_TRANSLATE_PATH, {"-q", "-of", "AAIGrid", tif.string(), asc.string()})
              .exit_code == 0);
  auto grid = ta::formats::parseEsriAscii(readAll(asc));
  REQUIRE(grid.ok());
  REQUIRE(grid->ncols == 128);
  REQUIRE(grid->nrows == 88);
  CHECK(grid->x0_m == -2.0);
  CHECK(grid->y0_m == -2.0);

  auto atlas = ta::storage::Atlas::open(sim.db, {.create = false, .read_only = true});
  REQUIRE(atlas.ok());
  std::size_t from_submaps = 0, flat_checked = 0, from_dem = 0;
  std::vector<double> errors_m;  // |fused - truth| over smooth flat ground
  for (std::size_t row = 0; row < grid->nrows; ++row) {
    for (std::size_t col = 0; col < grid->ncols; ++col) {
      const double x = -2 + (static_cast<double>(col) + 0.5) * 0.25,
                   y = -2 + (static_cast<double>(row) + 0.5) * 0.25;
      const float h = grid->at(col, row);
      if (x < 0 || y < 0) {
        CHECK(std::isnan(h));  // neither a submap nor the DEM reaches past the site
        continue;
      }
      const auto e = (*atlas)->elevationAt(x, y);
      REQUIRE(e.ok());
      // Where no submap covers a cell, the fused DEM and the elevation query
      // agree exactly (DEM or nothing); where submaps do, the fused DEM takes
      // the locally finest one (export.hpp), checked against the truth below.
      if (e->source == ta::storage::ElevationSource::kUnknown) {
        CHECK(std::isnan(h));
        continue;
      }
      REQUIRE_FALSE(std::isnan(h));
      if (e->source == ta::storage::ElevationSource::kDem) {
        CHECK(h == static_cast<float>(e->z_m));
        ++from_dem;
        continue;
      }
      ++from_submaps;
      // Over flat ground away from rocks, the submap's height is the truth.
      const auto& site = ta::test::site();
      bool smooth = site.zoneAt(x, y) == ta::TerrainClass::kFlat;
      for (double dx : {-0.3, 0.0, 0.3}) {
        for (double dy : {-0.3, 0.0, 0.3}) {
          smooth = smooth &&
                   std::abs(site.surfaceTopAt(x + dx, y + dy) - site.surfaceTopAt(x, y)) < 0.03;
        }
      }
      if (smooth) {
        ++flat_checked;
        errors_m.push_back(std::abs(h - site.surfaceTopAt(x, y)));
      }
    }
  }
  INFO("submap cells " << from_submaps << ", flat cells checked " << flat_checked << ", DEM cells "
                       << from_dem);
  CHECK(from_submaps > 1000);
  CHECK(flat_checked > 500);
  CHECK(from_dem > 1000);
  // Within a few cm of the truth: the median and the 95th percentile. The
  // worst cells (a few tenths of the 1 %) lie where a far scan bridges the
  // ground hidden behind a rock that a 0.3 m neighbourhood does not see.
  std::sort(errors_m.begin(), errors_m.end());
  const auto quantile = [&](double q) {
    return errors_m[static_cast<std::size_t>(q * (errors_m.size() - 1))];
  };
  INFO("errors: median " << quantile(0.5) << " m, 95 % " << quantile(0.95) << " m, 99 % "
                         << quantile(0.99) << " m");
  CHECK(quantile(0.5) < 0.01);
  CHECK(quantile(0.95) < 0.03);
  // And one cell 3 m ahead of the first rover (at (8, 8), facing east).
  const std::size_t col = static_cast<std::size_t>((11.0 + 2) / 0.25),
                    row = static_cast<std::size_t>((8.0 + 2) / 0.25);
  const double cx = -2 + (static_cast<double>(col) + 0.5) * 0.25,
               cy = -2 + (static_cast<double>(row) + 0.5) * 0.25;
  CHECK(std::abs(grid->at(col, row) - ta::test::site().surfaceTopAt(cx, cy)) < 0.03);
}

TEST_CASE(
    "atlas export costmap writes the box's costs as a GeoTIFF that gdalinfo reads, the worst of "
    "the 0.1 m cells in each") {
  SimAtlas sim;
  const auto tif = sim.dir.path() / "cost.tif";
  const auto run = runAtlas({"export", "costmap", "--db", sim.db, "--bbox=0,0,20,20", "--cell",
                             "0.5", "-o", tif.string()},
                            kExportTimeout);
  INFO(run.output);
  REQUIRE(exitCode(run) == 0);
  CHECK_THAT(run.output, Catch::Contains("40 x 40 cells of 0.5 m") &&
                             Catch::Contains("profile default") &&
                             Catch::Contains("terrain-atlas site frame W"));
  const Json j = gdalInfoJson(tif);
  CHECK(j["size"] == Json::array({40, 40}));
  CHECK(j["geoTransform"] == Json::array({0.0, 0.5, 0.0, 20.0, 0.0, -0.5}));
  CHECK(j["bands"][0]["type"] == "Float32");
  CHECK(j["bands"][0]["noDataValue"] == -9999.0);
  const auto asc = sim.dir.path() / "cost.asc";
  REQUIRE(runProgram(TA_GDAL_TRANSLATE_PATH, {"-q", "-of", "AAIGrid", tif.string(), asc.string()})
              .exit_code == 0);
  auto grid = ta::formats::parseEsriAscii(readAll(asc));
  REQUIRE(grid.ok());
  // The atlas's own cost map at 0.1 m, its worst per 0.5 m cell: the same
  // values, each a cost in [0, 1] or nodata (only where neither a submap nor
  // the DEM's bilinear surface, which ends half a DEM cell inside the site,
  // reaches).
  auto atlas = ta::storage::Atlas::open(sim.db, {.create = false, .read_only = true});
  REQUIRE(atlas.ok());
  ta::storage::CostMapQuery q;
  q.max_x_m = 19.95;
  q.max_y_m = 19.95;
  auto costs = (*atlas)->costMap(q);
  REQUIRE(costs.ok());
  const auto window = ta::traverse::GridWindow::covering(0, 0, 19.99, 19.99, 0.5);
  const std::vector<float> worst = ta::traverse::worstCosts(costs->grid, window);
  std::size_t lethal = 0, known = 0;
  for (std::size_t row = 0; row < grid->nrows; ++row)
    for (std::size_t col = 0; col < grid->ncols; ++col) {
      const float v = grid->at(col, row);
      if (std::isnan(v)) {
        CHECK(std::isnan(worst[row * 40 + col]));
        continue;
      }
      ++known;
      CHECK(v >= 0.0f);
      CHECK(v <= 1.0f);
      CHECK(v == worst[row * 40 + col]);
      lethal += v >= 1.0f ? 1 : 0;
    }
  CHECK(known > 1400);
  CHECK(lethal > 0);  // the flat zone's rocks and the pipe
  CHECK(lethal < 800);
  const auto bad = runAtlas({"export", "costmap", "--db", sim.db, "--bbox=0,0,20,20", "--profile",
                             "scout", "-o", tif.string()},
                            kExportTimeout);
  CHECK(exitCode(bad) == 3);
  CHECK_THAT(bad.output, Catch::Contains("--profile"));
  CHECK(exitCode(runAtlas({"export", "costmap", "--db", sim.db, "--bbox=0,0,20,20", "--cell",
                           "0.25", "-o", tif.string()},
                          kExportTimeout)) == 2);
}

TEST_CASE("atlas export dem georeferences on the site anchor's body when the atlas has one") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "a.db").string();
  {
    auto atlas = ta::storage::Atlas::open(db);
    REQUIRE(atlas.ok());
    ta::DemGrid g;
    g.x0_m = 0;
    g.y0_m = 0;
    g.cell_m = 1;
    g.ncols = 4;
    g.nrows = 3;
    g.heights_m = {1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12};
    REQUIRE((*atlas)->importDem(g, "hand").ok());
    ta::storage::SiteAnchor site;
    site.name = "gale";
    site.latitude_deg = -4.59;
    site.longitude_deg = 137.44;
    REQUIRE((*atlas)->setSite(site).ok());
  }
  const auto tif = dir.path() / "d.tif";
  const auto run = runAtlas(
      {"export", "dem", "--db", db, "--bbox", "0,0,4,3", "--cell", "1", "-o", tif.string()},
      kExportTimeout);
  INFO(run.output);
  REQUIRE(exitCode(run) == 0);
  const Json j = gdalInfoJson(tif);
  const std::string wkt = j["coordinateSystem"]["wkt"];
  CHECK_THAT(wkt, Catch::Contains("Orthographic") && Catch::Contains("Mars") &&
                      Catch::Contains("-4.59") && Catch::Contains("137.44"));
  // Cell centres sit on the DEM's centres: the heights come back exactly.
  const auto asc = dir.path() / "d.asc";
  REQUIRE(runProgram(TA_GDAL_TRANSLATE_PATH, {"-q", "-of", "AAIGrid", tif.string(), asc.string()})
              .exit_code == 0);
  auto grid = ta::formats::parseEsriAscii(readAll(asc));
  REQUIRE(grid.ok());
  CHECK(grid->heights_m == std::vector<float>{1, 2, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12});
}

TEST_CASE("atlas export stats writes one CSV row per submap with every statistic, pose and count") {
  SimAtlas sim;
  sim.classifyFirst();
  const auto records = sim.submaps();
  const auto csv = sim.dir.path() / "stats.csv";
  const auto run =
      runAtlas({"export", "stats", "--db", sim.db, "-o", csv.string()}, kExportTimeout);
  INFO(run.output);
  REQUIRE(exitCode(run) == 0);
  std::istringstream in(readAll(csv));
  auto split = [](const std::string& line) {
    std::vector<std::string> cells;
    std::stringstream s(line);
    for (std::string c; std::getline(s, c, ',');) cells.push_back(c);
    if (!line.empty() && line.back() == ',') cells.emplace_back();
    return cells;
  };
  std::string line;
  REQUIRE(std::getline(in, line));
  const auto header = split(line);
  for (const char* column : {"submap_id",
                             "scan_id",
                             "rover_id",
                             "captured_at",
                             "tx_m",
                             "qw",
                             "input_points",
                             "retained_points",
                             "vertices_full",
                             "triangles_full",
                             "vertices",
                             "triangles",
                             "achieved_ratio",
                             "measured_error_m",
                             "effective_range_m",
                             "total_area_m2",
                             "projected_area_m2",
                             "coverage_pct",
                             "coverage_max_range_pct",
                             "perimeter_m",
                             "max_elevation_m",
                             "relief_m",
                             "mean_slope_deg",
                             "slope_std_deg",
                             "mean_slope_area_deg",
                             "slope_std_area_deg",
                             "slope_histogram_counts",
                             "slope_histogram_full_counts",
                             "terrain_class",
                             "p_flat"}) {
    CHECK(std::count(header.begin(), header.end(), column) == 1);
  }
  auto col = [&](const char* name) {
    return static_cast<std::size_t>(std::find(header.begin(), header.end(), name) - header.begin());
  };
  std::size_t rows = 0;
  while (std::getline(in, line)) {
    const auto cells = split(line);
    REQUIRE(cells.size() == header.size());
    const auto& r = records.at(rows);
    CHECK(cells[col("submap_id")] == std::to_string(r.id.value));
    CHECK(cells[col("scan_id")] == r.scan_id.str());
    CHECK(std::stoull(cells[col("triangles")]) == r.counts.triangles);
    CHECK(std::stoull(cells[col("input_points")]) == r.counts.input_points);
    CHECK(std::stod(cells[col("mean_slope_deg")]) ==
          r.statistics.mean_slope_deg);  // round-trip digits
    CHECK(std::stod(cells[col("tx_m")]) == r.T_WS.translation_m.x());
    if (rows == 0) {
      CHECK(cells[col("terrain_class")] == "hill");
      CHECK(std::stod(cells[col("p_hill")]) == 0.8);
      CHECK(cells[col("model_version")] == "1");
    } else {
      // As the default model labelled it at ingest, or empty if it did not.
      CHECK(cells[col("terrain_class")] ==
            (r.classification ? ta::terrainClassName(r.classification->terrain_class)
                              : std::string()));
    }
    std::size_t bins = 1;
    for (char c : cells[col("slope_histogram_counts")]) bins += c == ';';
    CHECK(bins == r.statistics.slope_histogram.counts.size());
    ++rows;
  }
  CHECK(rows == records.size());
}

TEST_CASE(
    "atlas dem import reads a GeoTIFF made by gdal_translate with its georeferencing and nodata") {
  SimAtlas sim;
  auto expected = ta::formats::parseEsriAscii(readAll(sim.campaign / "dem.asc"));
  REQUIRE(expected.ok());
  // A few nodata cells, so the nodata value's round trip is tested too.
  std::string asc = ta::formats::writeEsriAscii([&] {
    auto g = *expected;
    g.heights_m[0] = g.heights_m[61] = NAN;
    return g;
  }());
  ta::test::TempDir dir;
  std::ofstream(dir.path() / "holes.asc") << asc;
  const auto tif = dir.path() / "holes.tif";
  const auto made =
      runProgram(TA_GDAL_TRANSLATE_PATH,
                 {"-q", "-of", "GTiff", (dir.path() / "holes.asc").string(), tif.string()});
  INFO(made.output);
  REQUIRE(made.exit_code == 0);
  const std::string db = (dir.path() / "a.db").string();
  const auto run = runAtlas({"dem", "import", tif.string(), "--db", db}, kExportTimeout);
  INFO(run.output);
  REQUIRE(exitCode(run) == 0);
  CHECK_THAT(run.output, Catch::Contains("GTiff") && Catch::Contains("60 x 30 cells of 1 m"));
  auto atlas = ta::storage::Atlas::open(db, {.create = false, .read_only = true});
  REQUIRE(atlas.ok());
  auto dem = (*atlas)->dem();
  REQUIRE(dem.ok());
  REQUIRE(dem->has_value());
  const auto& g = **dem;
  CHECK(g.x0_m == expected->x0_m);
  CHECK(g.y0_m == expected->y0_m);
  CHECK(g.cell_m == expected->cell_m);
  REQUIRE(g.heights_m.size() == expected->heights_m.size());
  CHECK(std::isnan(g.heights_m[0]));
  CHECK(std::isnan(g.heights_m[61]));
  std::size_t same = 0;
  for (std::size_t i = 0; i < g.heights_m.size(); ++i)
    same += g.heights_m[i] == expected->heights_m[i];
  CHECK(same == g.heights_m.size() - 2);
}

TEST_CASE(
    "a fused DEM exported as GeoTIFF imports back as the coarse DEM of another atlas, cell for "
    "cell") {
  SimAtlas sim;
  const auto tif = sim.dir.path() / "fused.tif";
  REQUIRE(exitCode(runAtlas({"export", "dem", "--db", sim.db, "--bbox=-2,-2,30,20", "--cell", "0.5",
                             "-o", tif.string()},
                            kExportTimeout)) == 0);
  const auto asc = sim.dir.path() / "fused.asc";
  REQUIRE(runProgram(TA_GDAL_TRANSLATE_PATH, {"-q", "-of", "AAIGrid", tif.string(), asc.string()})
              .exit_code == 0);
  auto via_gdal = ta::formats::parseEsriAscii(readAll(asc));
  REQUIRE(via_gdal.ok());

  const std::string db = (sim.dir.path() / "second.db").string();
  const auto run = runAtlas({"dem", "import", tif.string(), "--db", db}, kExportTimeout);
  INFO(run.output);
  REQUIRE(exitCode(run) == 0);
  CHECK_THAT(run.output, Catch::Contains("CRS terrain-atlas site frame W"));
  auto atlas = ta::storage::Atlas::open(db, {.create = false, .read_only = true});
  REQUIRE(atlas.ok());
  auto dem = (*atlas)->dem();
  REQUIRE(dem.ok());
  REQUIRE(dem->has_value());
  const auto& g = **dem;
  CHECK(g.x0_m == -2.0);
  CHECK(g.y0_m == -2.0);
  CHECK(g.cell_m == 0.5);
  REQUIRE(g.ncols == via_gdal->ncols);
  REQUIRE(g.nrows == via_gdal->nrows);
  std::size_t nodata = 0, same = 0;
  for (std::size_t i = 0; i < g.heights_m.size(); ++i) {
    const float a = g.heights_m[i], b = via_gdal->heights_m[i];
    nodata += std::isnan(a);
    same += (std::isnan(a) && std::isnan(b)) || a == b;
  }
  CHECK(nodata >= 4 * 64);  // the 2 m band west and south of the site
  CHECK(same == g.heights_m.size());
}

TEST_CASE(
    "atlas dem import refuses files that are not one-band rasters, exit 2 naming the file, DEM "
    "unchanged") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "a.db").string();
  REQUIRE(ta::sim::writeDem(ta::test::site(), 1.0, dir.path()).ok());
  const auto asc = dir.path() / "dem.asc";
  REQUIRE(exitCode(runAtlas({"dem", "import", asc.string(), "--db", db}, kExportTimeout)) == 0);

  std::ofstream(dir.path() / "notes.tif") << "these are not the heights you are looking for\n";
  const auto text =
      runAtlas({"dem", "import", (dir.path() / "notes.tif").string(), "--db", db}, kExportTimeout);
  CHECK(exitCode(text) == 2);
  CHECK_THAT(text.output, Catch::Contains("notes.tif: not a raster GDAL can read"));
  CHECK(std::count(text.output.begin(), text.output.end(), '\n') == 1);

  const auto rgb = dir.path() / "rgb.tif";
  REQUIRE(runProgram(TA_GDAL_TRANSLATE_PATH,
                     {"-q", "-b", "1", "-b", "1", "-b", "1", asc.string(), rgb.string()})
              .exit_code == 0);
  const auto bands = runAtlas({"dem", "import", rgb.string(), "--db", db}, kExportTimeout);
  CHECK(exitCode(bands) == 2);
  CHECK_THAT(bands.output, Catch::Contains("rgb.tif: has 3 bands"));

  // No geotransform: the cells' place in the site frame is unknown.
  const auto bare = dir.path() / "bare.tif";
  REQUIRE(runProgram(TA_GDAL_TRANSLATE_PATH,
                     {"-q", "-co", "PROFILE=BASELINE", asc.string(), bare.string()})
              .exit_code == 0);
  std::filesystem::remove(dir.path() / "bare.tif.aux.xml");
  const auto nogeo = runAtlas({"dem", "import", bare.string(), "--db", db}, kExportTimeout);
  CHECK(exitCode(nogeo) == 2);
  CHECK_THAT(nogeo.output, Catch::Contains("bare.tif: has no geotransform"));

  const auto degrees = dir.path() / "degrees.tif";
  REQUIRE(runProgram(TA_GDAL_TRANSLATE_PATH,
                     {"-q", "-a_srs", "EPSG:4326", asc.string(), degrees.string()})
              .exit_code == 0);
  const auto geographic = runAtlas({"dem", "import", degrees.string(), "--db", db}, kExportTimeout);
  CHECK(exitCode(geographic) == 2);
  CHECK_THAT(geographic.output, Catch::Contains("degrees.tif: is in a geographic CRS (WGS 84"));

  const auto missing =
      runAtlas({"dem", "import", (dir.path() / "none.tif").string(), "--db", db}, kExportTimeout);
  CHECK(exitCode(missing) == 3);
  CHECK_THAT(missing.output, Catch::Contains("none.tif: no such file"));

  auto atlas = ta::storage::Atlas::open(db, {.create = false, .read_only = true});
  REQUIRE(atlas.ok());
  auto info = (*atlas)->demInfo();
  REQUIRE(info.ok());
  REQUIRE(info->has_value());
  CHECK((*info)->source == "dem.asc");
}

TEST_CASE(
    "atlas export refuses bad usage and unknown submaps with its exit codes and writes nothing") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "a.db").string();
  {
    auto atlas = ta::storage::Atlas::open(db);
    REQUIRE(atlas.ok());
    ta::test::addSquare(**atlas, 1, ta::test::poseAt(0, 0));
  }
  const auto out = (dir.path() / "x.glb").string();
  struct Case {
    std::vector<std::string> args;
    int code;
    std::string says;
  };
  const std::vector<Case> cases = {
      {{"export", "submap", "999", "--db", db, "-o", out}, 3, "submap 999"},
      {{"export", "submap", "1", "--db", db, "--format", "stl", "-o", out}, 2, "--format"},
      {{"export", "submap", "1", "--db", db, "--frame", "moon", "-o", out}, 2, "--frame"},
      {{"export", "region", "--db", db, "--bbox", "0,0,1", "-o", out},
       2,
       "--bbox: expected 4 numbers"},
      {{"export", "region", "--db", db, "--bbox", "5,0,1,1", "-o", out},
       2,
       "--bbox: minx is greater"},
      {{"export", "region", "--db", db, "--bbox", "0,0,1,1", "--class", "lava", "-o", out},
       2,
       "--class"},
      {{"export", "region", "--db", db, "--bbox", "0,0,1,1", "--from", "yesterday", "-o", out},
       2,
       "--from"},
      {{"export", "region", "--db", db, "--bbox", "500,500,501,501", "-o", out},
       3,
       "region: no submap"},
      // --rover_id filters (--rover is its alias): no submap of rover-9 there.
      {{"export", "region", "--db", db, "--bbox", "0,-5,10,5", "--rover_id", "rover-9", "-o", out},
       3,
       "region: no submap"},
      {{"export", "region", "--db", db, "--bbox", "0,-5,10,5", "--rover", "rover-9", "-o", out},
       3,
       "region: no submap"},
      {{"export", "dem", "--db", db, "--bbox", "0,0,1,1", "--cell", "0", "-o", out}, 2, "--cell"},
      {{"export", "dem", "--db", db, "--bbox", "0,0,100000,100000", "--cell", "0.001", "-o", out},
       2,
       "--cell"},
      {{"export", "stats", "--db", (dir.path() / "none.db").string(), "-o", out}, 5, "none.db"},
      {{"export", "region", "--db", db, "--bbox", "0,0,1,1"}, 2, "--out"},
  };
  for (const auto& c : cases) {
    const auto run = runAtlas(c.args, kExportTimeout);
    INFO(c.args[1] << " " << c.args[2] << " -> " << run.output);
    CHECK(exitCode(run) == c.code);
    CHECK_THAT(run.output, Catch::Contains(c.says));
  }
  CHECK(filesIn(dir.path()) ==
        std::vector<std::string>{"a.db"});  // nothing written, no temporary left
  for (const char* sub : {"submap", "region", "dem", "stats"}) {
    const auto help = runAtlas({"export", sub, "--help"}, kExportTimeout);
    CHECK(exitCode(help) == 0);
    CHECK_THAT(help.output, Catch::Contains("--db") && Catch::Contains("--out"));
  }
}
