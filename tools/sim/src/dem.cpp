#include "ta/sim/dem.hpp"

#include <algorithm>
#include <cmath>
#include <nlohmann/json.hpp>
#include <system_error>

#include "ta/formats/esri_grid.hpp"
#include "ta/formats/files.hpp"

namespace ta::sim {
namespace {

constexpr int kNoData = -9999;
constexpr int kClassSamples = 10;

}  // namespace

Result<SiteGrids> siteGrids(const Site& site, double cell_m) {
  if (!std::isfinite(cell_m) || cell_m < 0.05 || cell_m > 30.0) {
    return Error::invalid("dem.cell_m", "must be within [0.05, 30] m");
  }
  const int ncols = static_cast<int>(std::floor(kSiteSizeXM / cell_m + 1e-9));
  const int nrows = static_cast<int>(std::floor(kSiteSizeYM / cell_m + 1e-9));
  // About 5 cm between height samples, centred in their sub-cells.
  const int samples = std::clamp(static_cast<int>(std::lround(cell_m / 0.05)), 4, 200);
  SiteGrids grids;
  grids.dem.cell_m = cell_m;
  grids.dem.ncols = static_cast<std::size_t>(ncols);
  grids.dem.nrows = static_cast<std::size_t>(nrows);
  grids.classes = grids.dem;
  grids.dem.heights_m.reserve(grids.dem.ncols * grids.dem.nrows);
  grids.classes.heights_m.reserve(grids.dem.ncols * grids.dem.nrows);
  for (int cj = 0; cj < nrows; ++cj) {  // DemGrid row 0 is the southmost
    for (int ci = 0; ci < ncols; ++ci) {
      const double x0 = ci * cell_m, y0 = cj * cell_m;
      double sum = 0;
      for (int b = 0; b < samples; ++b) {
        for (int a = 0; a < samples; ++a) {
          sum += site.surfaceTopAt(x0 + (a + 0.5) * cell_m / samples,
                                   y0 + (b + 0.5) * cell_m / samples);
        }
      }
      grids.dem.heights_m.push_back(static_cast<float>(sum / (samples * samples)));
      int votes[kTerrainClassCount] = {0, 0, 0};
      for (int b = 0; b < kClassSamples; ++b) {
        for (int a = 0; a < kClassSamples; ++a) {
          const TerrainClass z = site.zoneAt(x0 + (a + 0.5) * cell_m / kClassSamples,
                                             y0 + (b + 0.5) * cell_m / kClassSamples);
          ++votes[static_cast<int>(z)];
        }
      }
      const auto best = std::max_element(votes, votes + kTerrainClassCount) - votes;
      grids.classes.heights_m.push_back(static_cast<float>(best));
    }
  }
  return grids;
}

Result<DemFiles> formatDem(const Site& site, double cell_m) {
  TA_ASSIGN_OR_RETURN(const SiteGrids grids, siteGrids(site, cell_m));
  DemFiles files;
  files.dem_asc = formats::writeEsriAscii(grids.dem, kNoData);
  files.classes_asc = formats::writeEsriAscii(grids.classes, kNoData);
  nlohmann::ordered_json legend;
  legend["grid"] = "classes.asc";
  legend["nodata"] = kNoData;
  legend["codes"] = {{"0", terrainClassName(TerrainClass::kFlat)},
                     {"1", terrainClassName(TerrainClass::kHill)},
                     {"2", terrainClassName(TerrainClass::kObstacles)}};
  legend["rule"] = "zone holding most of the cell (10 x 10 samples)";
  files.classes_json = legend.dump(2) + "\n";
  return files;
}

Status writeDem(const Site& site, double cell_m, const std::filesystem::path& out_dir) {
  TA_ASSIGN_OR_RETURN(DemFiles files, formatDem(site, cell_m));
  std::error_code ec;
  std::filesystem::create_directories(out_dir, ec);
  if (ec) return Error::io(out_dir.string(), "cannot create directory: " + ec.message());
  TA_RETURN_IF_ERROR(formats::writeFileBytes(out_dir / "dem.asc", files.dem_asc));
  TA_RETURN_IF_ERROR(formats::writeFileBytes(out_dir / "classes.asc", files.classes_asc));
  TA_RETURN_IF_ERROR(formats::writeFileBytes(out_dir / "classes.json", files.classes_json));
  return {};
}

}  // namespace ta::sim
