// `atlas export submap|region|dem|costmap|stats`: the atlas as files other tools read.
// Meshes (GLB with Draco, plain GLB, PLY, OBJ) in the site frame with class
// and slope; a fused DEM as GeoTIFF; the submaps' statistics as CSV. Each
// file is written whole to a temporary file beside it and renamed into
// place, so a failed or killed export leaves the old file (or none).

#include "ta/storage/export.hpp"

#include <cmath>
#include <cstdio>
#include <filesystem>
#include <map>
#include <memory>
#include <sstream>
#include <string>
#include <string_view>
#include <type_traits>
#include <vector>

#include "command.hpp"
#include "progress.hpp"
#include "ta/cli/options.hpp"
#include "ta/core/number_text.hpp"
#include "ta/core/time.hpp"
#include "ta/formats/files.hpp"
#include "ta/geo/raster_io.hpp"
#include "ta/meshing/statistics_fields.hpp"
#include "ta/storage/atlas.hpp"

namespace ta::tools {
namespace {

const std::map<std::string, storage::ExportFormat> kFormats = {
    {"glb", storage::ExportFormat::kGlb},
    {"glb-plain", storage::ExportFormat::kGlbPlain},
    {"ply", storage::ExportFormat::kPly},
    {"obj", storage::ExportFormat::kObj}};
const std::map<std::string, terrain::MeshFrame> kFrames = {{"site", terrain::MeshFrame::kSite},
                                                           {"sensor", terrain::MeshFrame::kSensor}};

struct SubmapExportOptions {
  std::int64_t id = 0;
  std::string db;
  std::filesystem::path out;
  std::string format = "glb";
  std::string frame = "site";
};

struct RegionExportOptions {
  std::string db;
  std::string bbox;
  std::string terrain_class;
  std::string rover_id;
  std::string from, to;
  bool clip = false;
  std::filesystem::path out;
  std::string format = "glb";
};

struct DemExportOptions {
  std::string db;
  std::string bbox;
  double cell_m = 0.05;
  std::filesystem::path out;
};

struct CostmapExportOptions {
  std::string db;
  std::string bbox;
  std::string profile = "default";
  double cell_m = 0.1;
  std::filesystem::path out;
};

struct StatsExportOptions {
  std::string db;
  std::filesystem::path out;
};

Result<std::unique_ptr<storage::Atlas>> openForReading(const std::string& db) {
  return storage::Atlas::open(db, {.create = false, .read_only = true});
}

// "minx,miny,maxx,maxy" -> a 2D box. Errors name --bbox.
Result<storage::Box3> parseBbox(const std::string& text) {
  std::vector<double> v;
  std::stringstream in(text);
  std::string item;
  while (std::getline(in, item, ',')) {
    if (!parsesAs<double>(item)) return Error::invalid("--bbox", "'" + item + "' is not a number");
    v.push_back(std::stod(item));
  }
  if (v.size() != 4) {
    return Error::invalid(
        "--bbox", "expected 4 numbers minx,miny,maxx,maxy, got " + std::to_string(v.size()));
  }
  for (double x : v) {
    if (!std::isfinite(x)) return Error::invalid("--bbox", "numbers must be finite");
  }
  if (v[0] > v[2]) return Error::invalid("--bbox", "minx is greater than maxx");
  if (v[1] > v[3]) return Error::invalid("--bbox", "miny is greater than maxy");
  return storage::Box3::of2d(v[0], v[1], v[2], v[3]);
}

// The storage callback that feeds a Progress bar (total known once the region is listed).
storage::ExportProgress progressOf(Progress& p) {
  return [&p](std::size_t done, std::size_t total) {
    p.setTotal(total);
    p.update(done);
  };
}

std::vector<std::string> provenance(const std::string& db, const storage::MeshExport& m) {
  return {"terrain-atlas export from " + db,
          std::string("frame ") + (m.frame == terrain::MeshFrame::kSite
                                       ? "W (site: x east, y north, z up, metres)"
                                       : "S (sensor: x forward, y left, z up, metres)"),
          std::to_string(m.submaps.size()) + " submaps"};
}

Status writeMesh(const storage::MeshExport& m, storage::ExportFormat format,
                 const std::filesystem::path& out, const std::string& db) {
  TA_ASSIGN_OR_RETURN(const std::string bytes,
                      storage::encodeExportMesh(m, format, provenance(db, m)));
  return formats::writeFileBytes(out, bytes);
}

int runSubmapExport(const SubmapExportOptions& o) {
  auto atlas = openForReading(o.db);
  if (!atlas.ok()) return reportError(atlas.error());
  auto m = storage::exportSubmapMesh(**atlas, SubmapId{o.id}, kFrames.at(o.frame));
  if (!m.ok()) return reportError(m.error());
  if (auto st = writeMesh(*m, kFormats.at(o.format), o.out, o.db); !st.ok())
    return reportError(st.error());
  std::printf("wrote %s: submap %lld, %zu vertices, %zu triangles\n", o.out.string().c_str(),
              static_cast<long long>(o.id), m->mesh.vertexCount(), m->mesh.triangleCount());
  return 0;
}

Result<storage::RegionQuery> regionQueryOf(const RegionExportOptions& o) {
  storage::RegionQuery q;
  TA_ASSIGN_OR_RETURN(q.box, parseBbox(o.bbox));
  if (!o.terrain_class.empty()) {
    TA_ASSIGN_OR_RETURN(q.terrain_class, parseTerrainClass(o.terrain_class, "--class"));
  }
  if (!o.rover_id.empty()) q.rover_id = o.rover_id;
  if (!o.from.empty()) {
    TA_ASSIGN_OR_RETURN(q.captured_from_ms, parseRfc3339(o.from, "--from"));
  }
  if (!o.to.empty()) {
    TA_ASSIGN_OR_RETURN(q.captured_to_ms, parseRfc3339(o.to, "--to"));
  }
  if (q.captured_from_ms && q.captured_to_ms && *q.captured_from_ms > *q.captured_to_ms) {
    return Error::invalid("--from", "is later than --to");
  }
  return q;
}

int runRegionExport(const RegionExportOptions& o) {
  auto q = regionQueryOf(o);
  if (!q.ok()) return reportError(q.error());
  auto atlas = openForReading(o.db);
  if (!atlas.ok()) return reportError(atlas.error());
  Progress progress("submaps", 0);
  auto m = storage::exportRegionMesh(**atlas, *q, o.clip, progressOf(progress));
  if (!m.ok()) return reportError(m.error());
  if (auto st = writeMesh(*m, kFormats.at(o.format), o.out, o.db); !st.ok())
    return reportError(st.error());
  std::printf("wrote %s: %zu submaps, %zu vertices, %zu triangles%s\n", o.out.string().c_str(),
              m->submaps.size(), m->mesh.vertexCount(), m->mesh.triangleCount(),
              o.clip ? ", clipped to the box" : "");
  return 0;
}

int runDemExport(const DemExportOptions& o) {
  auto box = parseBbox(o.bbox);
  if (!box.ok()) return reportError(box.error());
  auto atlas = openForReading(o.db);
  if (!atlas.ok()) return reportError(atlas.error());
  storage::FusedDemRequest request{box->min_m.x(), box->min_m.y(), box->max_m.x(), box->max_m.y(),
                                   o.cell_m};
  Progress progress("submaps", 0);
  auto fused = storage::fuseDem(**atlas, request, progressOf(progress));
  if (!fused.ok()) {
    Error e = fused.error();
    if (e.where == "cell_m") e.where = "--cell";
    if (e.where.rfind("bbox", 0) == 0) e.where = "--bbox";
    return reportError(e);
  }
  auto site = (*atlas)->site();
  if (!site.ok()) return reportError(site.error());
  auto written = geo::writeGeoTiff(o.out, fused->grid, *site);
  if (!written.ok()) return reportError(written.error());
  std::printf(
      "wrote %s: %zu x %zu cells of %g m from (%g, %g); %zu from %zu submaps, %zu from the DEM, "
      "%zu nodata; "
      "CRS: %s\n",
      o.out.string().c_str(), fused->grid.ncols, fused->grid.nrows, fused->grid.cell_m,
      fused->grid.x0_m, fused->grid.y0_m, fused->cells_from_submaps, fused->submaps_used,
      fused->cells_from_dem, fused->cells_nodata, written->crs.c_str());
  return 0;
}

// The traversability costs of a box as a float32 GeoTIFF in the site's CRS:
// 0 free .. 1 lethal, nodata where unknown; a cell coarser than 0.1 m holds
// the worst of its 0.1 m cells (as GET /v1/costmap).
int runCostmapExport(const CostmapExportOptions& o) {
  auto box = parseBbox(o.bbox);
  if (!box.ok()) return reportError(box.error());
  const double k_real = o.cell_m / traverse::kCellM;
  const long k = std::lround(k_real);
  if (!(k >= 1 && k <= 1000 && std::abs(k_real - static_cast<double>(k)) < 1e-6))
    return reportError(Error::invalid("--cell", "must be a whole multiple of 0.1 m, at most 100"));
  if (!(box->min_m.x() < box->max_m.x() && box->min_m.y() < box->max_m.y()))
    return reportError(Error::invalid("--bbox", "min must be below max on both axes"));
  const double coarse = static_cast<double>(k) * traverse::kCellM;
  const traverse::GridWindow out = traverse::GridWindow::covering(
      box->min_m.x(), box->min_m.y(), std::nextafter(box->max_m.x(), box->min_m.x()),
      std::nextafter(box->max_m.y(), box->min_m.y()), coarse);
  auto atlas = openForReading(o.db);
  if (!atlas.ok()) return reportError(atlas.error());
  auto profile = (*atlas)->profile(o.profile);
  if (!profile.ok()) {
    Error e = profile.error();
    e.where = "--profile";
    return reportError(e);
  }
  storage::CostMapQuery q;
  q.min_x_m = out.minXM();
  q.min_y_m = out.minYM();
  q.max_x_m = out.maxXM() - traverse::kCellM / 2;
  q.max_y_m = out.maxYM() - traverse::kCellM / 2;
  q.profile = profile->profile;
  q.max_cells = std::size_t{16} << 20;  // ~1 GB merged: an offline tool's budget
  auto costs = (*atlas)->costMap(q);
  if (!costs.ok()) {
    Error e = costs.error();
    if (e.where.rfind("bbox", 0) == 0) e.where = "--bbox";
    return reportError(e);
  }
  DemGrid grid;
  grid.x0_m = out.minXM();
  grid.y0_m = out.minYM();
  grid.cell_m = coarse;
  grid.ncols = static_cast<std::size_t>(out.cols);
  grid.nrows = static_cast<std::size_t>(out.rows);
  grid.heights_m = traverse::worstCosts(costs->grid, out);
  auto site = (*atlas)->site();
  if (!site.ok()) return reportError(site.error());
  auto written = geo::writeGeoTiff(o.out, grid, *site);
  if (!written.ok()) return reportError(written.error());
  std::size_t known = 0, lethal = 0;
  for (const float v : grid.heights_m) {
    known += std::isnan(v) ? 0 : 1;
    lethal += v >= 1.0f ? 1 : 0;
  }
  std::printf(
      "wrote %s: %zu x %zu cells of %g m from (%g, %g), profile %s; %zu known, %zu lethal, "
      "%zu submaps, %zu 0.1 m cells from the DEM; CRS: %s\n",
      o.out.string().c_str(), grid.ncols, grid.nrows, grid.cell_m, grid.x0_m, grid.y0_m,
      o.profile.c_str(), known, lethal, costs->submaps, costs->dem_cells, written->crs.c_str());
  return 0;
}

// ---- CSV -----------------------------------------------------------------------

std::string csvText(const std::string& s) {
  if (s.find_first_of(",\"\n\r") == std::string::npos) return s;
  std::string out = "\"";
  for (char c : s) {
    if (c == '"') out += '"';
    out += c;
  }
  return out + "\"";
}

template <typename T>
std::string joined(const std::vector<T>& values) {
  std::string out;
  for (std::size_t i = 0; i < values.size(); ++i) {
    if (i > 0) out += ';';
    if constexpr (std::is_floating_point_v<T>)
      out += ta::exactNumber(values[i]);
    else
      out += std::to_string(values[i]);
  }
  return out;
}

// Every column of a stats row, in header order: one place for both.
std::vector<std::pair<std::string_view, std::string>> statsRow(const storage::SubmapRecord& s) {
  const auto& st = s.statistics;
  const auto& c = s.counts;
  std::vector<std::pair<std::string_view, std::string>> r = {
      {"submap_id", std::to_string(s.id.value)},
      {"scan_id", s.scan_id.str()},
      {"rover_id", csvText(s.rover_id)},
      {"captured_at", formatRfc3339(s.captured_at_ms)},
      {"captured_at_ms", std::to_string(s.captured_at_ms)},
      {"version", std::to_string(s.version)},
      {"created_at_ms", std::to_string(s.created_at_ms)},
      {"updated_at_ms", std::to_string(s.updated_at_ms)},
      {"software", csvText(s.software)},
      {"tx_m", ta::exactNumber(s.T_WS.translation_m.x())},
      {"ty_m", ta::exactNumber(s.T_WS.translation_m.y())},
      {"tz_m", ta::exactNumber(s.T_WS.translation_m.z())},
      {"qw", ta::exactNumber(s.T_WS.rotation.w())},
      {"qx", ta::exactNumber(s.T_WS.rotation.x())},
      {"qy", ta::exactNumber(s.T_WS.rotation.y())},
      {"qz", ta::exactNumber(s.T_WS.rotation.z())},
      {"sensor_model", csvText(s.sensor.model)},
      {"mast_height_m", ta::exactNumber(s.sensor.mast_height_m)},
      {"hfov_deg", ta::exactNumber(s.sensor.hfov_deg)},
      {"vfov_deg", ta::exactNumber(s.sensor.vfov_deg)},
      {"max_range_m", ta::exactNumber(s.sensor.max_range_m)},
      {"min_x_m", ta::exactNumber(s.box_w.min_m.x())},
      {"min_y_m", ta::exactNumber(s.box_w.min_m.y())},
      {"min_z_m", ta::exactNumber(s.box_w.min_m.z())},
      {"max_x_m", ta::exactNumber(s.box_w.max_m.x())},
      {"max_y_m", ta::exactNumber(s.box_w.max_m.y())},
      {"max_z_m", ta::exactNumber(s.box_w.max_m.z())},
      {"input_points", std::to_string(c.input_points)},
      {"retained_points", std::to_string(c.retained_points)},
      {"vertices_full", std::to_string(c.vertices_full)},
      {"triangles_full", std::to_string(c.triangles_full)},
      {"vertices", std::to_string(c.vertices)},
      {"triangles", std::to_string(c.triangles)},
      {"target_ratio", ta::exactNumber(s.target_ratio)},
      {"max_error_m", ta::exactNumber(s.max_error_m)},
      {"achieved_ratio", ta::exactNumber(s.achieved_ratio)},
      {"measured_error_m", ta::exactNumber(s.measured_error_m)},
      {"point_error_m", ta::exactNumber(s.point_error_m)},
      // Empty when unknown ("one-way only"), as a class never given.
      {"surface_error_m", s.surface_error_m ? ta::exactNumber(*s.surface_error_m) : ""},
      {"mesh_bytes", std::to_string(s.mesh_bytes)},
      {"position_bits", std::to_string(s.position_bits)},
      {"quantization_error_m", ta::exactNumber(s.quantization_error_m)},
  };
  for (const meshing::StatisticField& f : meshing::kStatisticFields) {
    r.push_back({f.name, ta::exactNumber(st.*f.member)});
  }
  r.push_back({"slope_bin_deg", ta::exactNumber(st.slope_histogram.bin_deg)});
  r.push_back({"slope_histogram_counts", joined(st.slope_histogram.counts)});
  r.push_back({"slope_histogram_area_fraction", joined(st.slope_histogram.area_fraction)});
  r.push_back({"slope_histogram_full_counts", joined(st.slope_histogram_full.counts)});
  r.push_back(
      {"slope_histogram_full_area_fraction", joined(st.slope_histogram_full.area_fraction)});
  const auto& k = s.classification;
  r.push_back({"terrain_class", k ? terrainClassName(k->terrain_class) : ""});
  r.push_back({"p_flat", k ? ta::exactNumber(k->probability[0]) : ""});
  r.push_back({"p_hill", k ? ta::exactNumber(k->probability[1]) : ""});
  r.push_back({"p_obstacles", k ? ta::exactNumber(k->probability[2]) : ""});
  r.push_back({"model_version", k ? std::to_string(k->model_version) : ""});
  return r;
}

int runStatsExport(const StatsExportOptions& o) {
  auto atlas = openForReading(o.db);
  if (!atlas.ok()) return reportError(atlas.error());
  auto all = storage::allSubmaps(**atlas, {});
  if (!all.ok()) return reportError(all.error());
  std::string csv;
  {
    const auto header = statsRow(storage::SubmapRecord{});
    for (std::size_t i = 0; i < header.size(); ++i)
      csv += (i ? "," : "") + std::string(header[i].first);
    csv += "\n";
  }
  for (const auto& s : *all) {
    const auto row = statsRow(s);
    for (std::size_t i = 0; i < row.size(); ++i) csv += (i ? "," : "") + row[i].second;
    csv += "\n";
  }
  if (auto st = formats::writeFileBytes(o.out, csv); !st.ok()) return reportError(st.error());
  std::printf("wrote %s: %zu submaps\n", o.out.string().c_str(), all->size());
  return 0;
}

}  // namespace

void addExportCommand(CLI::App& root, CommandRunner& runner) {
  CLI::App* app =
      root.add_subcommand("export",
                          "The atlas as files: meshes (GLB, PLY, OBJ), a fused DEM (GeoTIFF), "
                          "statistics (CSV)");
  app->require_subcommand(1);
  const std::string formats = "glb (Draco-compressed glTF, the default), glb-plain, ply, obj";

  {
    auto o = std::make_shared<SubmapExportOptions>();
    CLI::App* sub =
        app->add_subcommand("submap", "One submap's mesh, with class and slope per triangle");
    sub->add_option("id", o->id, "The submap id")
        ->type_name("ID")
        ->required()
        ->check(CLI::PositiveNumber);
    sub->add_option("--db", o->db, "The atlas file")->type_name("ATLAS")->required();
    sub->add_option("-o,--out", o->out, "The file to write")->type_name("FILE")->required();
    sub->add_option("--format", o->format, formats)
        ->check(CLI::IsMember(kFormats))
        ->capture_default_str();
    sub->add_option("--frame", o->frame,
                    "site (W, at the submap's current pose; the default) or sensor (S)")
        ->check(CLI::IsMember(kFrames))
        ->capture_default_str();
    sub->callback([o, &runner] { runner = [o] { return runSubmapExport(*o); }; });
  }
  {
    auto o = std::make_shared<RegionExportOptions>();
    CLI::App* sub =
        app->add_subcommand("region",
                            "The submaps in a box, merged into one site-frame mesh at their "
                            "current poses");
    sub->add_option("--db", o->db, "The atlas file")->type_name("ATLAS")->required();
    sub->add_option("--bbox", o->bbox, "The region in W, metres")
        ->type_name("MINX,MINY,MAXX,MAXY")
        ->required();
    sub->add_option("--class", o->terrain_class,
                    "Only submaps of this class (flat, hill, obstacles)");
    // --rover, the name this flag had first, stays an alias.
    sub->add_option("--rover_id,--rover", o->rover_id, "Only submaps from this rover")
        ->type_name("ID");
    sub->add_option("--from", o->from, "Only submaps captured at or after (RFC 3339)")
        ->type_name("TIME");
    sub->add_option("--to", o->to, "Only submaps captured before (RFC 3339)")->type_name("TIME");
    sub->add_flag("--clip", o->clip, "Cut the mesh to the box (else whole submaps that meet it)");
    sub->add_option("--format", o->format, formats)
        ->check(CLI::IsMember(kFormats))
        ->capture_default_str();
    sub->add_option("-o,--out", o->out, "The file to write")->type_name("FILE")->required();
    sub->callback([o, &runner] { runner = [o] { return runRegionExport(*o); }; });
  }
  {
    auto o = std::make_shared<DemExportOptions>();
    CLI::App* sub = app->add_subcommand("dem",
                                        "A fused DEM of a box as GeoTIFF: the finest submap "
                                        "covering each cell's centre, else the coarse DEM, "
                                        "else nodata (-9999)");
    sub->add_option("--db", o->db, "The atlas file")->type_name("ATLAS")->required();
    sub->add_option("--bbox", o->bbox, "The region in W, metres")
        ->type_name("MINX,MINY,MAXX,MAXY")
        ->required();
    FlagTable flags;
    addNumber(*sub, flags, "--cell", "cell_m", o->cell_m, "Cell size, metres");
    sub->add_option("-o,--out", o->out, "The GeoTIFF to write")->type_name("FILE.tif")->required();
    sub->callback([o, &runner] { runner = [o] { return runDemExport(*o); }; });
  }
  {
    auto o = std::make_shared<CostmapExportOptions>();
    CLI::App* sub = app->add_subcommand("costmap",
                                        "Traversability costs of a box for a rover profile as "
                                        "GeoTIFF: 0 free .. 1 lethal, nodata (-9999) unknown");
    sub->add_option("--db", o->db, "The atlas file")->type_name("ATLAS")->required();
    sub->add_option("--bbox", o->bbox, "The region in W, metres")
        ->type_name("MINX,MINY,MAXX,MAXY")
        ->required();
    sub->add_option("--profile", o->profile, "The rover profile")
        ->type_name("NAME")
        ->capture_default_str();
    FlagTable flags;
    addNumber(
        *sub, flags, "--cell", "cell_m", o->cell_m,
        "Cell size, metres: a whole multiple of 0.1; a cell holds the worst of its 0.1 m cells");
    sub->add_option("-o,--out", o->out, "The GeoTIFF to write")->type_name("FILE.tif")->required();
    sub->callback([o, &runner] { runner = [o] { return runCostmapExport(*o); }; });
  }
  {
    auto o = std::make_shared<StatsExportOptions>();
    CLI::App* sub =
        app->add_subcommand("stats",
                            "Every submap's statistics, pose, counts and class as CSV, one row "
                            "per submap");
    sub->add_option("--db", o->db, "The atlas file")->type_name("ATLAS")->required();
    sub->add_option("-o,--out", o->out, "The CSV file to write")->type_name("FILE.csv")->required();
    sub->callback([o, &runner] { runner = [o] { return runStatsExport(*o); }; });
  }
}

}  // namespace ta::tools
