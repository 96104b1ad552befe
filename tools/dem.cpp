// `atlas dem import FILE --db ATLAS`: the site's coarse DEM from a raster,
// replacing any DEM the atlas held, in one transaction. An ESRI ASCII grid
// (.asc) is read by storage's own parser (exact decimals, errors naming the
// line); any other raster through GDAL (ta/geo/raster_io.hpp: GeoTIFF, ...), its
// geotransform taken as site-frame coordinates and its nodata as nodata.

#include <cctype>
#include <cmath>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "command.hpp"
#include "ta/formats/esri_grid.hpp"
#include "ta/formats/files.hpp"
#include "ta/geo/raster_io.hpp"
#include "ta/storage/atlas.hpp"

namespace ta::tools {
namespace {

struct DemImportOptions {
  std::filesystem::path file;
  std::string db;
};

bool isEsriAscii(const std::filesystem::path& file) {
  std::string ext = file.extension().string();
  for (auto& c : ext) c = static_cast<char>(std::tolower(static_cast<unsigned char>(c)));
  return ext == ".asc";
}

Result<DemGrid> readDem(const std::filesystem::path& file, std::string& format) {
  if (!isEsriAscii(file)) {
    TA_ASSIGN_OR_RETURN(auto raster, geo::readRaster(file));
    format = raster.driver + (raster.crs.empty() ? "" : ", CRS " + raster.crs);
    return std::move(raster.grid);
  }
  format = "ESRI ASCII grid";
  TA_ASSIGN_OR_RETURN(const auto text, formats::readFileBytes(file, std::uintmax_t{8} << 30));
  auto grid = formats::parseEsriAscii(text);
  if (!grid.ok()) {
    Error e = grid.error();
    e.where = file.string() + ": " + e.where;
    return e;
  }
  return grid;
}

int runDemImport(const DemImportOptions& o) {
  std::string format;
  auto grid = readDem(o.file, format);
  if (!grid.ok()) return reportError(grid.error());
  auto atlas = storage::Atlas::open(o.db);
  if (!atlas.ok()) return reportError(atlas.error());
  if (auto st = (*atlas)->importDem(*grid, o.file.filename().string()); !st.ok())
    return reportError(st.error());
  std::size_t valid = 0;
  for (float h : grid->heights_m) valid += std::isnan(h) ? 0 : 1;
  std::printf("imported %s (%s) into %s: %zu x %zu cells of %g m from (%g, %g), %zu with data\n",
              o.file.string().c_str(), format.c_str(), o.db.c_str(), grid->ncols, grid->nrows,
              grid->cell_m, grid->x0_m, grid->y0_m, valid);
  return 0;
}

}  // namespace

void addDemCommand(CLI::App& root, CommandRunner& runner) {
  CLI::App* dem = root.add_subcommand("dem", "The site's coarse DEM");
  dem->require_subcommand(1);
  auto o = std::make_shared<DemImportOptions>();
  CLI::App* import = dem->add_subcommand("import",
                                         "Load the coarse DEM from a raster in the site frame "
                                         "(ESRI ASCII .asc, GeoTIFF, or any one-band raster GDAL "
                                         "reads), replacing any");
  import->add_option("file", o->file, "The raster; its geotransform is in site-frame metres")
      ->type_name("FILE")
      ->required();
  import->add_option("--db", o->db, "The atlas file (created if missing)")
      ->type_name("ATLAS")
      ->required();
  import->callback([o, &runner] { runner = [o] { return runDemImport(*o);
};
}  // namespace ta::tools
);
}

}  // namespace ta::tools
