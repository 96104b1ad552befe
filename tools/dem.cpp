// `atlas dem import FILE.asc --db ATLAS`: the site's coarse DEM from an ESRI
// ASCII grid (GeoTIFF arrives with GDAL in the tools issue), replacing any
// DEM the atlas held, in one transaction.

#include <cstdio>
#include <filesystem>
#include <memory>
#include <string>

#include "command.hpp"
#include "ta/meshing/point_io.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/dem.hpp"

namespace ta::tools {
namespace {

struct DemImportOptions {
  std::filesystem::path file;
  std::string db;
};

int runDemImport(const DemImportOptions& o) {
  auto text = readFileBytes(o.file, std::uintmax_t{8} << 30);
  if (!text.ok()) return reportError(text.error());
  auto grid = storage::parseEsriAscii(*text);
  if (!grid.ok()) {
    Error e = grid.error();
    e.where = o.file.string() + ": " + e.where;
    return reportError(e);
  }
  auto atlas = storage::Atlas::open(o.db);
  if (!atlas.ok()) return reportError(atlas.error());
  if (auto st = (*atlas)->importDem(*grid, o.file.filename().string()); !st.ok()) return reportError(st.error());
  std::size_t valid = 0;
  for (float h : grid->heights_m) valid += std::isnan(h) ? 0 : 1;
  std::printf("imported %s into %s: %zu x %zu cells of %g m from (%g, %g), %zu with data\n", o.file.string().c_str(),
              o.db.c_str(), grid->ncols, grid->nrows, grid->cell_m, grid->x0_m, grid->y0_m, valid);
  return 0;
}

}  // namespace

void addDemCommand(CLI::App& root, CommandRunner& runner) {
  CLI::App* dem = root.add_subcommand("dem", "The site's coarse DEM");
  dem->require_subcommand(1);
  auto o = std::make_shared<DemImportOptions>();
  CLI::App* import = dem->add_subcommand("import", "Load the coarse DEM from an ESRI ASCII grid (.asc), replacing any");
  import->add_option("file", o->file, "ESRI ASCII grid in the site frame")->type_name("FILE.asc")->required();
  import->add_option("--db", o->db, "The atlas file (created if missing)")->type_name("ATLAS")->required();
  import->callback([o, &runner] { runner = [o] { return runDemImport(*o); }; });
}

}  // namespace ta::tools
