// `atlas report (--db ATLAS | --campaign DIR) --out DIR`: the source work's
// tables and figures for an atlas or a simulated campaign, beside the
// published values (../shared/paper-figures.md, Rekleitis et al. 2007):
//   report.md                   Table 1, Table 2, Fig. 6 shares, Fig. 7 notes
//   fig6_slopes_<target>.svg    slope histogram, full resolution vs each target
//   fig7_<y>_vs_<x>.svg         the three scatter plots, one colour per class,
//                               over the decision regions of the class model
//   class_map.svg               (--db) the per-cell class map over the DEM
//
// Decision regions: the class the model (--model, else the atlas's active
// model for --db, else the shipped default) gives each point of the plot's
// plane, with every other feature at its training mean: a slice through the
// model's 16-dimensional space, so a scan may sit in a region of another
// colour and still be classified right by its other features.
//
// Table 1 re-meshes every scan at 75/80/90/95 % under 1.5 cm (for an atlas:
// every submap whose raw scan is still kept; the others are counted and left
// out). Table 2 and Fig. 7 use the statistics as built: at 90 % for a
// campaign, as stored for an atlas. A submap's class is its stored class when
// it has one, else its scan's campaign label (the simulator's truth).
//
// Representative scan of a class (Table 2): the scan nearest the class's
// median over the seven statistics of the table, each measured in units of
// the class's median absolute deviation (1 where that is 0), summed; ties go
// to the first scan. A median scan, not a mean one, so one outlier (a scan
// that saw two zones) cannot drag the choice.

#include <algorithm>
#include <array>
#include <atomic>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <fstream>
#include <functional>
#include <memory>
#include <mutex>
#include <optional>
#include <string>
#include <thread>
#include <vector>

#include "command.hpp"
#include "progress.hpp"
#include "scan_files.hpp"
#include "svg_plot.hpp"
#include "ta/cli/options.hpp"
#include "ta/meshing/pipeline.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/report_data.hpp"
#include "ta/terrain/classify.hpp"
#include "ta/terrain/decimation_table.hpp"

namespace ta::tools {
namespace {

namespace fs = std::filesystem;

struct ReportOptions {
  std::string db;
  fs::path campaign;
  fs::path out;
  fs::path model;  // for the decision regions; empty: the atlas's or the default
  unsigned threads = 0;
};

struct ReportCommand {
  ReportOptions options;
  FlagTable flags;
  CLI::App* app = nullptr;
};

// Table 1's targets and error bound, as in the source work.
const std::vector<double> kTargets = {0.75, 0.80, 0.90, 0.95};
constexpr double kMaxErrorM = 0.015;

// The source work's published values (paper-figures.md).
struct PaperColumn {
  double points, triangles, ratio_pct, std_pct;
};
constexpr double kPaperPointsFull = 31233.6, kPaperTrianglesFull = 61646.0;
const PaperColumn kPaperTable1[4] = {{8072.3, 15410.6, 74.06, 0.70},
                                     {6527.9, 12328.3, 79.00, 0.74},
                                     {3435.8, 6191.5, 88.86, 1.15},
                                     {2083.7, 3584.1, 93.01, 2.30}};
// Table 2 rows in the order of kFeatures, per class flat, hill, obstacles.
const double kPaperTable2[7][3] = {{171.3, 94.7, 742.9}, {0.9, 2.2, 3.5},    {28.6, 8.6, 26.5},
                                   {228.6, 26.6, 101.4}, {83.1, 85.8, 34.7}, {22.3, 38.9, 24.6},
                                   {8.6, 8.5, 10.8}};

struct Feature {
  const char* name;  // the paper's row name
  const char* unit;
  double (*get)(const meshing::ScanStatistics&);
};
const Feature kFeatures[7] = {
    {"perimeter", "m", [](const meshing::ScanStatistics& s) { return s.perimeter_m; }},
    {"elevation", "m", [](const meshing::ScanStatistics& s) { return s.max_elevation_m; }},
    {"depth of field", "m", [](const meshing::ScanStatistics& s) { return s.effective_range_m; }},
    {"total area", "m²", [](const meshing::ScanStatistics& s) { return s.total_area_m2; }},
    {"effective area", "%", [](const meshing::ScanStatistics& s) { return s.coverage_pct; }},
    {"mean slope", "°", [](const meshing::ScanStatistics& s) { return s.mean_slope_deg; }},
    {"slope std", "°", [](const meshing::ScanStatistics& s) { return s.slope_std_deg; }},
};

// One scan or submap as the report sees it.
struct Entry {
  std::string name;                    // scan id (and submap id)
  meshing::ScanStatistics statistics;  // as built (Table 2, Fig. 7)
  std::optional<TerrainClass> terrain_class;
};

struct ReportData {
  std::string source;  // what was read, for the heading
  std::vector<Entry> entries;
  terrain::DecimationTable table1;
  std::size_t table1_missing = 0;  // submaps left out of Table 1 (raw scan dropped)
  std::size_t failed = 0;          // scans the pipeline refused
  // For an atlas: the bound both ways as its submaps record it.
  struct StoredBounds {
    std::size_t submaps = 0;
    std::size_t one_way = 0;         // surface_error_m unknown
    std::size_t over = 0;            // either direction over the submap's max_error_m
    double max_point_error_m = 0;    // largest point_error_m
    double max_surface_error_m = 0;  // largest known surface_error_m
  };
  std::optional<StoredBounds> stored;
};

// Meshes each scan at every target, `threads` at a time; results are added
// in scan order, so the table does not depend on the thread count.
// `load(i)` gives scan i (or an error: counted as failed).
void meshTable1(std::size_t count, const std::function<Result<Scan>(std::size_t)>& load,
                unsigned threads, ReportData& data,
                std::vector<std::optional<meshing::MeshedScan>>* at90) {
  std::vector<std::vector<std::optional<meshing::MeshedScan>>> results(count);
  std::atomic<std::size_t> next{0}, done{0};
  std::mutex load_mu;
  Progress progress("scans meshed at 4 targets", count);
  auto work = [&] {
    while (true) {
      const std::size_t i = next++;
      if (i >= count) return;
      std::optional<Scan> scan;
      {
        // Loading reads one atlas connection or file at a time.
        std::lock_guard lock(load_mu);
        auto loaded = load(i);
        if (loaded.ok()) scan = std::move(loaded).value();
      }
      results[i].resize(kTargets.size());
      if (scan) {
        for (std::size_t t = 0; t < kTargets.size(); ++t) {
          meshing::MeshingParams params;
          params.decimation.target_ratio = kTargets[t];
          params.decimation.max_error_m = kMaxErrorM;
          auto meshed = meshing::meshScan(*scan, params);
          if (meshed.ok()) results[i][t] = std::move(meshed).value();
        }
      }
      progress.update(++done);
    }
  };
  const unsigned n = std::max(1u, threads ? threads : std::thread::hardware_concurrency());
  std::vector<std::thread> pool;
  for (unsigned k = 0; k < n; ++k) pool.emplace_back(work);
  for (auto& t : pool) t.join();
  terrain::DecimationTableBuilder builder;
  for (std::size_t i = 0; i < count; ++i) {
    bool all = true;
    for (const auto& r : results[i]) all = all && r.has_value();
    if (!all) {
      ++data.failed;
      if (at90) at90->emplace_back();
      continue;
    }
    for (std::size_t t = 0; t < kTargets.size(); ++t) builder.add(kTargets[t], *results[i][t]);
    if (at90) at90->push_back(std::move(results[i][2]));
  }
  data.table1 = builder.table();
}

Result<ReportData> fromCampaign(const fs::path& dir, unsigned threads) {
  TA_ASSIGN_OR_RETURN(const auto files, collectScanFiles({dir}));
  ReportData data;
  data.source =
      "simulated campaign " + dir.string() + " (" + std::to_string(files.size()) + " scans)";
  std::vector<std::optional<TerrainClass>> labels(files.size());
  std::vector<std::string> names(files.size());
  std::vector<std::optional<meshing::MeshedScan>> at90;
  std::optional<Error> unreadable;
  meshTable1(
      files.size(),
      [&](std::size_t i) -> Result<Scan> {
        auto scan = loadScanFiles(files[i], sidecarPathFor(files[i]));
        if (!scan.ok()) {
          if (!unreadable) unreadable = scan.error();
          return scan;
        }
        names[i] = files[i].filename().string();
        if (scan->meta.truth) labels[i] = scan->meta.truth->terrain_class;
        return scan;
      },
      threads, data, &at90);
  if (unreadable) return *unreadable;
  for (std::size_t i = 0; i < files.size(); ++i) {
    if (!at90[i]) continue;
    data.entries.push_back({names[i], at90[i]->statistics, labels[i]});
  }
  return data;
}

Result<ReportData> fromAtlas(const std::string& db, unsigned threads) {
  TA_ASSIGN_OR_RETURN(auto atlas, storage::Atlas::open(db, {.create = false, .read_only = true}));
  TA_ASSIGN_OR_RETURN(const auto submaps, storage::reportSubmaps(*atlas));
  ReportData data;
  data.source = "atlas " + db + " (" + std::to_string(submaps.size()) + " submaps)";
  std::vector<ScanId> raw;
  ReportData::StoredBounds bounds;
  for (const auto& s : submaps) {
    const storage::SubmapRecord& r = s.record;
    ++bounds.submaps;
    bounds.max_point_error_m = std::max(bounds.max_point_error_m, r.point_error_m);
    if (r.surface_error_m) {
      bounds.max_surface_error_m = std::max(bounds.max_surface_error_m, *r.surface_error_m);
    } else {
      ++bounds.one_way;
    }
    bounds.over += r.measured_error_m > r.max_error_m;

    Entry e;
    e.name = s.record.scan_id.str() + " (submap " + std::to_string(s.record.id.value) + ")";
    e.statistics = s.record.statistics;
    if (s.record.classification)
      e.terrain_class = s.record.classification->terrain_class;
    else if (s.truth)
      e.terrain_class = s.truth->terrain_class;
    data.entries.push_back(std::move(e));
    if (s.raw_kept)
      raw.push_back(s.record.scan_id);
    else
      ++data.table1_missing;
  }
  data.stored = bounds;
  std::optional<Error> atlas_error;
  meshTable1(
      raw.size(),
      [&](std::size_t i) -> Result<Scan> {
        auto scan = atlas->loadScan(raw[i]);
        if (!scan.ok() && !atlas_error) atlas_error = scan.error();
        return scan;
      },
      threads, data, nullptr);
  if (atlas_error) return *atlas_error;
  return data;
}

// ---- Figures ---------------------------------------------------------------------

std::string pct(double v) {
  char s[32];
  std::snprintf(s, sizeof s, "%.2f %%", 100 * v);
  return s;
}

std::string fmt(double v, int decimals = 1) {
  char s[32];
  std::snprintf(s, sizeof s, "%.*f", decimals, v);
  return s;
}

std::string targetName(double target) {
  return std::to_string(static_cast<int>(std::lround(100 * target)));
}

Status writeFile(const fs::path& path, const std::string& text) {
  const fs::path tmp = path.string() + ".tmp";
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    out << text;
    if (!out) return Error::io(path.string(), "cannot write");
  }
  std::error_code ec;
  fs::rename(tmp, path, ec);
  if (ec) return Error::io(path.string(), ec.message());
  return {};
}

// Fig. 6: the share of triangles per slope bin, full resolution beside one
// target. Returns the file name.
Result<std::string> writeSlopeFigure(const fs::path& out, const terrain::DecimationTable& t,
                                     const terrain::DecimationColumn& c) {
  const std::string file = "fig6_slopes_" + targetName(c.target_ratio) + ".svg";
  SvgPlot plot(
      "Slope histogram, target " + targetName(c.target_ratio) + " % (cf. the source work's Fig. 6)",
      "slope (deg)", "share of triangles (%)");
  const auto full = terrain::shares(t.slope_counts_full), dec = terrain::shares(c.slope_counts);
  std::vector<SvgPlot::Bar> a, b;
  const double w = t.slope_bin_deg;
  for (std::size_t i = 0; i < full.size(); ++i) {
    a.push_back({i * w + 0.1 * w, i * w + 0.5 * w, 100 * full[i]});
  }
  for (std::size_t i = 0; i < dec.size(); ++i)
    b.push_back({i * w + 0.5 * w, i * w + 0.9 * w, 100 * dec[i]});
  plot.setXRange(0, 90);
  plot.addBars("full resolution", "#999999", a);
  plot.addBars("target " + targetName(c.target_ratio) + " %", "#D55E00", b);
  plot.setNote(std::to_string(t.scans) + " scans, max error " + fmt(1e3 * kMaxErrorM) + " mm, " +
               fmt(w, 0) + " deg bins");
  TA_RETURN_IF_ERROR(writeFile(out / file, plot.svg()));
  return file;
}

struct ScatterSpec {
  const char* file;
  const char* title;
  const char* x_label;
  const char* y_label;
  double (*x)(const meshing::ScanStatistics&);
  double (*y)(const meshing::ScanStatistics&);
  int x_feature, y_feature;  // the same two, as indices into scanFeatureNames()
};
const ScatterSpec kScatters[3] = {
    {"fig7_coverage_vs_mean_slope.svg", "Effective area vs mean slope (cf. Fig. 7)",
     "mean slope (deg)", "effective area: coverage (%)",
     [](const meshing::ScanStatistics& s) { return s.mean_slope_deg; },
     [](const meshing::ScanStatistics& s) { return s.coverage_pct; }, 5, 4},
    {"fig7_total_vs_effective_area.svg", "Total area vs effective area (cf. Fig. 7)",
     "effective area: coverage (%)", "total area (m²)",
     [](const meshing::ScanStatistics& s) { return s.coverage_pct; },
     [](const meshing::ScanStatistics& s) { return s.total_area_m2; }, 4, 3},
    {"fig7_depth_of_field_vs_perimeter.svg", "Depth of field vs perimeter (cf. Fig. 7)",
     "perimeter (m)", "depth of field (m)",
     [](const meshing::ScanStatistics& s) { return s.perimeter_m; },
     [](const meshing::ScanStatistics& s) { return s.effective_range_m; }, 0, 2},
};

// One scatter plot, a series per class (and one for unlabelled entries).
// `regions` may give a background grid of class colours for the plot's axis
// ranges (a classifier's decision regions); none without a model.
using RegionsFor = std::function<std::optional<ColourGrid>(
    const ScatterSpec&, std::pair<double, double> x_range, std::pair<double, double> y_range)>;

Status writeScatter(const fs::path& out, const ScatterSpec& spec, const std::vector<Entry>& entries,
                    const RegionsFor& regions) {
  SvgPlot plot(spec.title, spec.x_label, spec.y_label);
  double x0 = 1e300, x1 = -1e300, y0 = 1e300, y1 = -1e300;
  for (int c = 0; c <= kTerrainClassCount; ++c) {
    std::vector<std::pair<double, double>> xy;
    for (const auto& e : entries) {
      const int k = e.terrain_class ? static_cast<int>(*e.terrain_class) : kTerrainClassCount;
      if (k != c) continue;
      xy.emplace_back(spec.x(e.statistics), spec.y(e.statistics));
      x0 = std::min(x0, xy.back().first), x1 = std::max(x1, xy.back().first);
      y0 = std::min(y0, xy.back().second), y1 = std::max(y1, xy.back().second);
    }
    if (xy.empty()) continue;
    const bool unlabelled = c == kTerrainClassCount;
    plot.addPoints(unlabelled ? "unlabelled" : terrainClassName(static_cast<TerrainClass>(c)),
                   unlabelled ? unclassifiedColour() : classColours()[static_cast<std::size_t>(c)],
                   xy);
  }
  if (regions && x0 <= x1) {
    const double px = 0.05 * std::max(x1 - x0, 1e-9), py = 0.05 * std::max(y1 - y0, 1e-9);
    const std::pair<double, double> xr{x0 - px, x1 + px}, yr{y0 - py, y1 + py};
    if (auto grid = regions(spec, xr, yr)) {
      plot.setXRange(xr.first, xr.second);
      plot.setYRange(yr.first, yr.second);
      plot.addBackground(std::move(*grid));
    }
  }
  plot.setNote(std::to_string(entries.size()) +
               " scans, coloured by stored class, else campaign label" +
               (regions ? "; behind: the model's class (rest at training means)" : ""));
  return writeFile(out / spec.file, plot.svg());
}

// The decision regions of `model` on a scatter plot's plane: a 64 x 48 grid
// of the most probable class, the other features at their training means.
RegionsFor decisionRegions(const terrain::TerrainModel& model) {
  return [&model](const ScatterSpec& spec, std::pair<double, double> xr,
                  std::pair<double, double> yr) -> std::optional<ColourGrid> {
    const terrain::Classifier& c = model.scan;
    const auto f = static_cast<Eigen::Index>(c.features.size());
    if (spec.x_feature >= f || spec.y_feature >= f || c.mean.size() != f) return std::nullopt;
    ColourGrid g;
    g.nx = 64, g.ny = 48;
    g.x0 = xr.first, g.y0 = yr.first;
    g.dx = (xr.second - xr.first) / static_cast<double>(g.nx);
    g.dy = (yr.second - yr.first) / static_cast<double>(g.ny);
    g.colours = classColours();
    g.cells.resize(g.nx * g.ny);
    Eigen::VectorXd x = c.mean;
    for (std::size_t j = 0; j < g.ny; ++j) {
      for (std::size_t i = 0; i < g.nx; ++i) {
        x[spec.x_feature] = g.x0 + (static_cast<double>(i) + 0.5) * g.dx;
        x[spec.y_feature] = g.y0 + (static_cast<double>(j) + 0.5) * g.dy;
        g.cells[j * g.nx + i] =
            static_cast<int>(terrain::mostProbable(terrain::classProbabilities(c, x)));
      }
    }
    return g;
  };
}

// The model the decision regions are drawn for: --model, else the atlas's
// active model (none: no regions), else the shipped default.
Result<std::optional<terrain::TerrainModel>> reportModel(const ReportOptions& o,
                                                         storage::Atlas* atlas) {
  if (!o.model.empty()) {
    std::ifstream in(o.model, std::ios::binary);
    if (!in) return Error::notFound(o.model.string(), "cannot open the model file");
    const std::string text{std::istreambuf_iterator<char>(in), {}};
    auto model = terrain::parseTerrainModel(text);
    if (!model.ok())
      return Error::invalid(o.model.string(), model.error().where + ": " + model.error().detail);
    return std::optional<terrain::TerrainModel>(std::move(*model));
  }
  if (atlas) {
    TA_ASSIGN_OR_RETURN(auto active, atlas->activeTerrainModel());
    if (!active) return std::optional<terrain::TerrainModel>();
    return std::optional<terrain::TerrainModel>(std::move(active->model));
  }
  TA_ASSIGN_OR_RETURN(auto model, terrain::defaultTerrainModel());
  return std::optional<terrain::TerrainModel>(std::move(model));
}

// class_map.svg: the coarse DEM in grey levels (where the atlas has one)
// under the per-cell class map of every submap (cells at the model's size,
// 60 % opaque). Returns the file name, or nothing when the atlas has no
// submap and no DEM.
Result<std::optional<std::string>> writeClassMap(const fs::path& out, storage::Atlas& atlas) {
  TA_ASSIGN_OR_RETURN(const auto summary, atlas.summary());
  TA_ASSIGN_OR_RETURN(const auto dem, atlas.dem());
  storage::Box3 box = summary.extent_w;
  if (dem) {
    box.min_m.x() = std::min(box.min_m.x(), dem->x0_m),
    box.min_m.y() = std::min(box.min_m.y(), dem->y0_m);
    box.max_m.x() =
        std::max(box.max_m.x(), dem->x0_m + dem->cell_m * static_cast<double>(dem->ncols));
    box.max_m.y() =
        std::max(box.max_m.y(), dem->y0_m + dem->cell_m * static_cast<double>(dem->nrows));
  }
  if (!(box.min_m.x() < box.max_m.x() && box.min_m.y() < box.max_m.y()))
    return std::optional<std::string>();
  const double w_m = box.max_m.x() - box.min_m.x(), h_m = box.max_m.y() - box.min_m.y();
  // Equal scales on both axes: the plot's area is sized to the site's shape.
  const int width_px = 900;
  const int height_px = std::clamp(static_cast<int>(120 + (width_px - 130) * h_m / w_m), 240, 1200);
  SvgPlot plot("Class map of the site over the coarse DEM", "x east (m)", "y north (m)", width_px,
               height_px);
  plot.setXRange(box.min_m.x(), box.max_m.x());
  plot.setYRange(box.min_m.y(), box.max_m.y());
  if (dem) {
    ColourGrid g;
    g.x0 = dem->x0_m, g.y0 = dem->y0_m, g.dx = g.dy = dem->cell_m;
    g.nx = dem->ncols, g.ny = dem->nrows;
    g.opacity = 1.0;
    float lo = 1e30f, hi = -1e30f;
    for (const float z : dem->heights_m) {
      if (std::isfinite(z)) lo = std::min(lo, z), hi = std::max(hi, z);
    }
    constexpr int kLevels = 16;
    for (int k = 0; k < kLevels; ++k) {
      const int v = 90 + (230 - 90) * k / (kLevels - 1);
      char hex[8];
      std::snprintf(hex, sizeof hex, "#%02x%02x%02x", v, v, v);
      g.colours.push_back(hex);
    }
    g.cells.resize(g.nx * g.ny, -1);
    for (std::size_t i = 0; i < g.cells.size() && i < dem->heights_m.size(); ++i) {
      const float z = dem->heights_m[i];
      if (!std::isfinite(z)) continue;
      const double t = hi > lo ? (z - lo) / (hi - lo) : 0.5;
      g.cells[i] = std::clamp(static_cast<int>(t * kLevels), 0, kLevels - 1);
    }
    plot.addBackground(std::move(g));
  }
  std::size_t observed = 0;
  if (summary.submaps > 0) {
    storage::ClassMapQuery q;
    q.region.box = summary.extent_w;
    auto answer = atlas.classMap(q);
    if (!answer.ok()) return answer.error();
    const terrain::ClassMap& m = answer->map;
    ColourGrid g;
    g.x0 = m.grid.x0_m, g.y0 = m.grid.y0_m, g.dx = g.dy = m.grid.cell_m;
    g.nx = m.grid.cols, g.ny = m.grid.rows;
    g.opacity = 0.6;
    g.colours = classColours();
    g.cells.assign(m.classes.begin(), m.classes.end());  // kUnobservedCell (-1) draws nothing
    observed = m.observed_cells;
    plot.addBackground(std::move(g));
  }
  for (int c = 0; c < kTerrainClassCount; ++c) {
    plot.addPoints(terrainClassName(static_cast<TerrainClass>(c)),
                   classColours()[static_cast<std::size_t>(c)], {});
  }
  plot.setNote(std::to_string(summary.submaps) + " submaps, " + std::to_string(observed) +
               " classified cells (the finest submap over a cell centre wins it)" +
               (dem ? "; grey: DEM height" : "; no DEM"));
  const std::string file = "class_map.svg";
  TA_RETURN_IF_ERROR(writeFile(out / file, plot.svg()));
  return std::optional<std::string>(file);
}

// The representative entry of each class (rule in the file comment).
std::array<std::optional<std::size_t>, kTerrainClassCount> representatives(
    const std::vector<Entry>& entries) {
  std::array<std::optional<std::size_t>, kTerrainClassCount> out;
  const auto median = [](std::vector<double> v) {
    std::sort(v.begin(), v.end());
    const std::size_t n = v.size();
    return n % 2 ? v[n / 2] : 0.5 * (v[n / 2 - 1] + v[n / 2]);
  };
  for (int c = 0; c < kTerrainClassCount; ++c) {
    std::vector<std::size_t> members;
    for (std::size_t i = 0; i < entries.size(); ++i) {
      if (entries[i].terrain_class && static_cast<int>(*entries[i].terrain_class) == c)
        members.push_back(i);
    }
    if (members.empty()) continue;
    double centre[7], scale[7];
    for (int f = 0; f < 7; ++f) {
      std::vector<double> v, dev;
      for (const auto i : members) v.push_back(kFeatures[f].get(entries[i].statistics));
      centre[f] = median(v);
      for (const double x : v) dev.push_back(std::abs(x - centre[f]));
      scale[f] = median(dev);
      if (!(scale[f] > 0)) scale[f] = 1;
    }
    double best = 1e300;
    for (const auto i : members) {
      double d = 0;
      for (int f = 0; f < 7; ++f)
        d += std::abs(kFeatures[f].get(entries[i].statistics) - centre[f]) / scale[f];
      if (d < best) best = d, out[static_cast<std::size_t>(c)] = i;
    }
  }
  return out;
}

Result<std::string> writeReport(const fs::path& out, const ReportData& data,
                                const RegionsFor& regions,
                                const std::optional<std::string>& class_map) {
  std::string md;
  md += "# Terrain modelling report\n\n";
  md +=
      "Source: " + data.source +
      ". Published values: Rekleitis et al., \"Terrain Modelling for Planetary "
      "Exploration\", CRV 2007 (91 scans of the CSA's Mars emulation terrain), in parentheses.\n\n";

  // Table 1.
  const terrain::DecimationTable& t = data.table1;
  md += "## Table 1: decimation at a maximum error of 1.5 cm\n\n";
  md += std::to_string(t.scans) + " scans re-meshed at each target";
  if (data.table1_missing)
    md += "; " + std::to_string(data.table1_missing) + " submaps left out (raw scan dropped)";
  if (data.failed) md += "; " + std::to_string(data.failed) + " refused by the pipeline";
  md += ". Each cell: ours (paper).\n\n";
  md +=
      "| | original | target 75 % | target 80 % | target 90 % | target 95 % "
      "|\n|---|---|---|---|---|---|\n";
  std::string row_points =
      "| avg points | " + fmt(t.avg_points_full) + " (" + fmt(kPaperPointsFull) + ") |";
  std::string row_tris =
      "| avg triangles | " + fmt(t.avg_triangles_full) + " (" + fmt(kPaperTrianglesFull) + ") |";
  std::string row_ratio = "| avg effective ratio | – |", row_std = "| std of effective ratio | – |";
  std::string row_err = "| max measured error | – |";
  for (std::size_t k = 0; k < kTargets.size(); ++k) {
    const auto found =
        std::find_if(t.columns.begin(), t.columns.end(), [&](const terrain::DecimationColumn& c) {
          return std::abs(c.target_ratio - kTargets[k]) < 1e-9;
        });
    const PaperColumn& p = kPaperTable1[k];
    if (found == t.columns.end()) {
      row_points += " – |", row_tris += " – |", row_ratio += " – |", row_std += " – |",
          row_err += " – |";
      continue;
    }
    row_points += " " + fmt(found->avg_points) + " (" + fmt(p.points) + ") |";
    row_tris += " " + fmt(found->avg_triangles) + " (" + fmt(p.triangles) + ") |";
    row_ratio += " " + pct(found->avg_ratio) + " (" + fmt(p.ratio_pct, 2) + " %) |";
    row_std += " " + pct(found->std_ratio) + " (" + fmt(p.std_pct, 2) + " %) |";
    row_err += " " + fmt(1e3 * found->max_error_m, 2) + " mm |";
  }
  md += row_points + "\n" + row_tris + "\n" + row_ratio + "\n" + row_std + "\n" + row_err + "\n\n";

  if (data.stored) {
    const ReportData::StoredBounds& b = *data.stored;
    md += "## The bound both ways, as stored\n\n";
    md +=
        "point_error_m: every retained point to the decoded mesh (direction a); surface_error_m: "
        "every point of the decoded surface to the full-resolution one, proven (direction b). "
        "One-way only: submaps whose surface_error_m is unknown (`atlas check` lists them; a "
        "compaction from the raw scan proves it).\n\n";
    md +=
        "| submaps | one-way only | max point_error_m | max surface_error_m | over max_error_m "
        "|\n|---|---|---|---|---|\n";
    md +=
        "| " + std::to_string(b.submaps) + " | " + std::to_string(b.one_way) + " | " +
        fmt(1e3 * b.max_point_error_m, 2) + " mm | " +
        (b.one_way == b.submaps ? std::string("–") : fmt(1e3 * b.max_surface_error_m, 2) + " mm") +
        " | " + std::to_string(b.over) + " |\n\n";
  }

  // Table 2.
  const auto rep = representatives(data.entries);
  md += "## Table 2: statistics of a representative scan per class\n\n";
  md +=
      "Representative: the scan nearest its class's median over the seven statistics below, each "
      "in units of "
      "the class's median absolute deviation. Class: the stored class, else the campaign "
      "label.\n\n";
  md += "| | flat | hill | obstacles |\n|---|---|---|---|\n";
  for (int f = 0; f < 7; ++f) {
    md += std::string("| ") + kFeatures[f].name + " |";
    for (int c = 0; c < kTerrainClassCount; ++c) {
      const auto& r = rep[static_cast<std::size_t>(c)];
      const std::string paper = fmt(kPaperTable2[f][c]) + " " + kFeatures[f].unit;
      md += r ? " " + fmt(kFeatures[f].get(data.entries[*r].statistics)) + " " + kFeatures[f].unit +
                    " (" + paper + ") |"
              : " – (" + paper + ") |";
    }
    md += "\n";
  }
  md += "| scans in class |";
  for (int c = 0; c < kTerrainClassCount; ++c) {
    std::size_t n = 0;
    for (const auto& e : data.entries)
      n += e.terrain_class && static_cast<int>(*e.terrain_class) == c;
    md += " " + std::to_string(n) + " |";
  }
  md += "\n| representative |";
  for (int c = 0; c < kTerrainClassCount; ++c) {
    const auto& r = rep[static_cast<std::size_t>(c)];
    md += " " + (r ? data.entries[*r].name : std::string("–")) + " |";
  }
  md += "\n\n";

  // Fig. 6.
  md += "## Fig. 6: slope histograms per target ratio\n\n";
  md +=
      "Share of triangles per slope bin (count-weighted, as the paper). The paper publishes no "
      "numbers for this "
      "figure, only the trend: as decimation grows, the share of low-slope triangles falls and the "
      "share of steep "
      "ones rises. Ours, summed over the scans of Table 1:\n\n";
  md += "| slope | full resolution |";
  for (const auto& c : t.columns) md += " target " + targetName(c.target_ratio) + " % |";
  md += "\n|---|---|";
  for (std::size_t k = 0; k < t.columns.size(); ++k) md += "---|";
  md += "\n";
  const auto full = terrain::shares(t.slope_counts_full);
  std::vector<std::vector<double>> cols;
  for (const auto& c : t.columns) cols.push_back(terrain::shares(c.slope_counts));
  for (std::size_t i = 0; i < full.size(); ++i) {
    md += "| " + fmt(i * t.slope_bin_deg, 0) + "-" + fmt((i + 1) * t.slope_bin_deg, 0) + "° | " +
          pct(full[i]) + " |";
    for (const auto& c : cols) md += " " + (i < c.size() ? pct(c[i]) : std::string("–")) + " |";
    md += "\n";
  }
  md += "\n";
  // The paper's trend, checked on ours: the share below 15 degrees.
  const auto lowShare = [&](const std::vector<double>& v) {
    double sum = 0;
    for (std::size_t i = 0; i < v.size() && (i + 1) * t.slope_bin_deg <= 15 + 1e-9; ++i)
      sum += v[i];
    return sum;
  };
  if (!cols.empty()) {
    const double first = lowShare(full), last = lowShare(cols.back());
    md += "Share of triangles below 15°: " + pct(first) + " at full resolution";
    for (std::size_t k = 0; k < cols.size(); ++k) {
      md += ", " + pct(lowShare(cols[k])) + " at " + targetName(t.columns[k].target_ratio) + " %";
    }
    md += std::string(": it ") +
          (last < first ? "falls, as in the paper" : "rises, unlike the paper") + ".\n\n";
  }
  for (const auto& c : t.columns) {
    TA_ASSIGN_OR_RETURN(const std::string file, writeSlopeFigure(out, t, c));
    md += "![slopes at target " + targetName(c.target_ratio) + " %](" + file + ")\n";
  }
  md += "\n";

  // Fig. 7.
  md += "## Fig. 7: the statistics against each other\n\n";
  md +=
      "One point per scan, one colour per class (stored class, else the campaign label). The "
      "paper's reading: "
      "flat scans have low slopes and a long depth of field, hill scans high slopes and little "
      "total area, "
      "obstacle scans long perimeters and overlap both.\n\n";
  for (const auto& spec : kScatters) {
    TA_RETURN_IF_ERROR(writeScatter(out, spec, data.entries, regions));
    md += std::string("![") + spec.title + "](" + spec.file + ")\n";
  }
  if (regions) {
    md +=
        "\nBehind the points: the class the model gives each point of the plot's plane, every "
        "other feature "
        "at its training mean (a slice through the model's feature space, so a scan can lie in "
        "another "
        "class's region and still be classified right by its other features).\n";
  }
  if (class_map) {
    md +=
        "\n## Class map\n\nThe class of each ground cell from the submaps covering it, the newest "
        "winning, "
        "over the coarse DEM (beyond the source work, which gave one class per scan).\n\n";
    md += "![class map](" + *class_map + ")\n";
  }
  TA_RETURN_IF_ERROR(writeFile(out / "report.md", md));
  return (out / "report.md").string();
}

Status finishUsage(const ReportCommand& cmd) {
  const ReportOptions& o = cmd.options;
  if (!cmd.app->remaining().empty()) {
    return Error::invalid("report", "unexpected argument '" + cmd.app->remaining().front() +
                                        "' (see atlas report --help)");
  }
  if (o.db.empty() == o.campaign.empty())
    return Error::invalid("--db", "give exactly one of --db and --campaign");
  if (o.out.empty()) return Error::invalid("--out", "required: the folder to write the report to");
  if (o.threads > 256) return Error::invalid("--threads", "at most 256");
  return {};
}

int runReport(const ReportOptions& o) {
  auto data = o.db.empty() ? fromCampaign(o.campaign, o.threads) : fromAtlas(o.db, o.threads);
  if (!data.ok()) return reportError(data.error());
  std::error_code ec;
  fs::create_directories(o.out, ec);
  if (ec) return reportError(Error::io(o.out.string(), ec.message()));
  std::unique_ptr<storage::Atlas> atlas;
  if (!o.db.empty()) {
    auto opened = storage::Atlas::open(o.db, {.create = false, .read_only = true});
    if (!opened.ok()) return reportError(opened.error());
    atlas = std::move(*opened);
  }
  auto model = reportModel(o, atlas.get());
  if (!model.ok()) return reportError(model.error());
  std::optional<std::string> class_map;
  if (atlas) {
    auto file = writeClassMap(o.out, *atlas);
    if (!file.ok()) return reportError(file.error());
    class_map = std::move(*file);
  }
  const RegionsFor regions = *model ? decisionRegions(**model) : RegionsFor{};
  auto written = writeReport(o.out, *data, regions, class_map);
  if (!written.ok()) return reportError(written.error());
  std::printf("wrote %s (%zu scans; Table 1 over %zu)\n", written->c_str(), data->entries.size(),
              data->table1.scans);
  return 0;
}

}  // namespace

void addReportCommand(CLI::App& root, CommandRunner& runner) {
  auto cmd = std::make_shared<ReportCommand>();
  ReportOptions& o = cmd->options;
  CLI::App* app = root.add_subcommand(
      "report",
      "The source work's Table 1 (decimation at 75/80/90/95 %, 1.5 cm), Table 2 (a representative "
      "scan per class), "
      "Fig. 6 (slope histograms per target) and Fig. 7 (scatter plots of the statistics) for an "
      "atlas or a "
      "simulated campaign, beside the published values, with the class model's decision regions "
      "and (for an atlas) "
      "the per-cell class map over the DEM: report.md and SVG pictures in --out.");
  cmd->app = app;
  app->allow_extras();
  app->add_option("--db", o.db, "The atlas to report on (read-only)")->type_name("ATLAS");
  app->add_option("--campaign", o.campaign, "A campaign folder (scans with sidecars) to report on")
      ->type_name("DIR");
  app->add_option("--out", o.out, "Folder for report.md and the pictures (created; required)")
      ->type_name("DIR");
  app->add_option(
         "--model", o.model,
         "Class model (JSON, from atlas train --out) whose decision regions the Fig. 7 plots show; "
         "default: the atlas's active model, or the shipped default for a campaign")
      ->type_name("MODEL.json");
  addNumber(*app, cmd->flags, "--threads", "threads", o.threads,
            "Meshing threads for Table 1; 0 = one per core");
  app->callback([cmd, &runner] {
    runner = runnerFor(finishUsage(*cmd), [cmd] { return runReport(cmd->options); });
  });
}

}  // namespace ta::tools
