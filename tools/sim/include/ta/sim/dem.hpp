#pragma once
// The site's coarse a-priori DEM and its ground-truth class map, as grids in
// the site frame W (ta::DemGrid) and as ESRI ASCII grids written by
// ta::formats::writeEsriAscii:
//   ncols 60 / nrows 30 / xllcorner 0 / yllcorner 0 / cellsize 1 /
//   NODATA_value -9999, then nrows lines of ncols values, north row first.
// dem.asc: mean of the 2.5D surface (heightfield, and the pipe's top where it
// stands) over the cell, sampled on a grid of about 5 cm, as float32 (the
// text reads back bit for bit). classes.asc: the zone (0 flat, 1 hill,
// 2 obstacles) holding most of the cell, from 10 x 10 samples, written as
// whole numbers. classes.json: the legend of those codes.

#include <filesystem>
#include <string>

#include "ta/core/dem_grid.hpp"
#include "ta/core/result.hpp"
#include "ta/sim/site.hpp"

namespace ta::sim {

// Both grids share their header: origin (0, 0), cell_m, ncols x nrows.
struct SiteGrids {
  DemGrid dem;      // heights_m: the cell means, m
  DemGrid classes;  // heights_m: the class codes 0, 1, 2 (TerrainClass)
};

// Computes the DEM and class grids at cell_m (cells that fit whole inside the
// site: ncols = floor(60 / cell_m)). Errors: cell_m not within [0.05, 30] m
// ("dem.cell_m").
Result<SiteGrids> siteGrids(const Site& site, double cell_m);

struct DemFiles {
  std::string dem_asc;
  std::string classes_asc;
  std::string classes_json;
};

// siteGrids as ESRI ASCII text, and the legend. Errors: as siteGrids.
Result<DemFiles> formatDem(const Site& site, double cell_m);

// Writes dem.asc, classes.asc and classes.json into out_dir (created if
// missing). Errors: as formatDem; file system failures (kIo).
Status writeDem(const Site& site, double cell_m, const std::filesystem::path& out_dir);

}  // namespace ta::sim
