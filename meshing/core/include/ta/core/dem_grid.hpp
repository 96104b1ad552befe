#pragma once
// A raster of heights in the site frame W: the site's coarse DEM, and any
// other grid of values over W (the simulator's class map, an export). Shared
// vocabulary: its readers and writers live elsewhere (formats' ESRI ASCII
// grid, storage's tiles, the tools' GeoTIFF); this header says what a valid
// grid is.
//
//   y (north)
//   ^      col 0    col 1          col ncols-1
//   |    +--------+--------+ ... +--------+  <- y0_m + nrows * cell_m
//   |    | row nrows-1 (northmost; the FIRST line of an ESRI grid)
//   |    +--------+--------+ ... +--------+
//   |    |   ...  |   x = centre of (1, 0): (x0 + 1.5 cell, y0 + 0.5 cell)
//   |    +--------+--------+ ... +--------+
//   |    | row 0 (southmost; heights_m[0 .. ncols-1]; the LAST ESRI line)
//   |    +--------+--------+ ... +--------+  <- y0_m
//   |    ^ x0_m                           ^ x0_m + ncols * cell_m
//   +--------------------------------------------> x (east)
//
// Limits (checked by validateDemGrid, and by every reader of grids through
// the checks below):
// - 1 <= ncols, 1 <= nrows, ncols * nrows <= kMaxDemCells (2^28 cells,
//   1 GiB of float32; a 0.05 m grid of 800 m x 800 m fits);
// - kMinDemCellM <= cell_m, finite;
// - the whole grid, corners included, lies within +-kMaxDemCoordM (1e7 m,
//   kMaxSiteCoordM) of W's origin, so a double holds any position in it to
//   better than 2e-9 m.
// Heights are float32 (7 significant digits: 0.5 mm at 4 km of relief);
// positions and cell sizes are doubles, and the grid's readers and writers
// keep them bit for bit.

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "ta/core/bounds.hpp"
#include "ta/core/result.hpp"

namespace ta {

inline constexpr std::size_t kMaxDemCells = std::size_t{1} << 28;
inline constexpr double kMinDemCellM = 1e-4;
// The site's bound (ta/core/bounds.hpp): a DEM is a map of W, and every
// submap lies in its frame.
inline constexpr double kMaxDemCoordM = kMaxSiteCoordM;

// A raster of heights in the site frame W (x east, y north, z up, metres).
struct DemGrid {
  // W position of the lower-left corner of the lower-left cell (ESRI
  // xllcorner/yllcorner).
  double x0_m = 0, y0_m = 0;
  double cell_m = 1;  // square cells
  std::size_t ncols = 0, nrows = 0;
  // ncols*nrows, row-major, row 0 = the SOUTHMOST row; NaN where nodata.
  std::vector<float> heights_m;

  // Height of cell (col, row), NaN for nodata. Precondition: col < ncols,
  // row < nrows, heights_m sized ncols * nrows (asserted).
  float at(std::size_t col, std::size_t row) const;
};

// Checks a grid against the limits above and that heights_m holds exactly
// ncols * nrows values, each finite or NaN (an infinity is not nodata).
// Errors: kInvalid naming the field under `where` ("dem.cell_m",
// "dem.x0_m", "dem.heights_m", ...); kTooLarge ("dem") past kMaxDemCells.
Status validateDemGrid(const DemGrid& grid, const std::string& where = "dem");

// validateDemGrid without heights_m (ignored): the header fields alone, for
// a reader that has the header before the heights. Errors as validateDemGrid.
Status validateDemHeader(const DemGrid& grid, const std::string& where = "dem");

// The limits one at a time, for readers that report a problem where they
// found it (a line of text) rather than under a field name: std::nullopt when
// the value is within the limits, else what is wrong, in words.
// demCountsProblem: ncols * nrows over kMaxDemCells (precondition: nrows >= 1).
// demCellProblem: cell_m not finite, not positive or under kMinDemCellM; the
// words follow the field's name ("cellsize " + "must be a finite number > 0").
// demAxisProblem: the span [origin_m, origin_m + count * cell_m] along `axis`
// ('x' or 'y', named in the words) not finite or beyond +-kMaxDemCoordM
// (precondition: demCellProblem(cell_m) is nullopt).
std::optional<std::string> demCountsProblem(std::size_t ncols, std::size_t nrows);
std::optional<std::string> demCellProblem(double cell_m);
std::optional<std::string> demAxisProblem(char axis, double origin_m, std::size_t count,
                                          double cell_m);

}  // namespace ta
