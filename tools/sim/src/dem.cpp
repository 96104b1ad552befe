#include "ta/sim/dem.hpp"

#include <algorithm>
#include <cmath>
#include <cstdio>
#include <system_error>

#include <nlohmann/json.hpp>

#include "ta/formats/files.hpp"

namespace ta::sim {
namespace {

constexpr int kNoData = -9999;
constexpr int kClassSamples = 10;

std::string header(int ncols, int nrows, double cell_m) {
  char buf[256];
  std::snprintf(buf, sizeof buf,
                "ncols %d\nnrows %d\nxllcorner 0\nyllcorner 0\ncellsize %.6g\nNODATA_value %d\n", ncols,
                nrows, cell_m, kNoData);
  return buf;
}

}  // namespace

Result<DemFiles> formatDem(const Site& site, double cell_m) {
  if (!std::isfinite(cell_m) || cell_m < 0.05 || cell_m > 30.0) {
    return Error::invalid("dem.cell_m", "must be within [0.05, 30] m");
  }
  const int ncols = static_cast<int>(std::floor(kSiteSizeXM / cell_m + 1e-9));
  const int nrows = static_cast<int>(std::floor(kSiteSizeYM / cell_m + 1e-9));
  // About 5 cm between height samples, centred in their sub-cells.
  const int samples = std::clamp(static_cast<int>(std::lround(cell_m / 0.05)), 4, 200);
  DemFiles files;
  files.dem_asc = header(ncols, nrows, cell_m);
  files.classes_asc = files.dem_asc;
  char buf[32];
  for (int row = 0; row < nrows; ++row) {
    const int cj = nrows - 1 - row;  // ESRI grids list the north row first
    for (int ci = 0; ci < ncols; ++ci) {
      const double x0 = ci * cell_m, y0 = cj * cell_m;
      double sum = 0;
      for (int b = 0; b < samples; ++b) {
        for (int a = 0; a < samples; ++a) {
          sum += site.surfaceTopAt(x0 + (a + 0.5) * cell_m / samples, y0 + (b + 0.5) * cell_m / samples);
        }
      }
      std::snprintf(buf, sizeof buf, "%s%.4f", ci ? " " : "", sum / (samples * samples));
      files.dem_asc += buf;
      int votes[kTerrainClassCount] = {0, 0, 0};
      for (int b = 0; b < kClassSamples; ++b) {
        for (int a = 0; a < kClassSamples; ++a) {
          const TerrainClass z = site.zoneAt(x0 + (a + 0.5) * cell_m / kClassSamples,
                                             y0 + (b + 0.5) * cell_m / kClassSamples);
          ++votes[static_cast<int>(z)];
        }
      }
      const int best = static_cast<int>(std::max_element(votes, votes + kTerrainClassCount) - votes);
      std::snprintf(buf, sizeof buf, "%s%d", ci ? " " : "", best);
      files.classes_asc += buf;
    }
    files.dem_asc += '\n';
    files.classes_asc += '\n';
  }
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
