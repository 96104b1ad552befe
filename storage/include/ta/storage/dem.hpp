#pragma once
// The site's coarse DEM (a ta::DemGrid, ta/core/dem_grid.hpp: its frame,
// limits and validation; its ESRI ASCII text is ta/formats/esri_grid.hpp):
// bilinear sampling, and its cut into tiles for storage as blobs. Pure logic:
// no SQL, no files.

#include <cstddef>
#include <optional>
#include <string>
#include <vector>

#include "ta/core/dem_grid.hpp"
#include "ta/core/result.hpp"

namespace ta::storage {

// Height at W (x_m, y_m), exactly:
// - Outside the grid's rectangle [x0, x0 + ncols cell] x [y0, y0 + nrows cell]
//   (edges included, tested in cell units (x - x0) / cell_m), or for a
//   non-finite x or y: std::nullopt.
// - Inside: bilinear interpolation between the four cell centres around the
//   point; within half a cell of the grid's edge the position is clamped to
//   the outermost centres (so a sample in that band does not change across it, and a
//   grid one cell wide is constant along that axis). Only cells with a
//   non-zero weight are needed: at a cell centre the result is that cell's
//   height, even beside nodata. A plane z = a x + b y + c sampled at the
//   centres is reproduced inside the centres' hull (to rounding).
// - When a needed cell is nodata: the height of the nearest cell (the one
//   containing the point; a point on a shared cell edge belongs to the cell
//   east/north of it, the grid's own east/north edge to the last cell) if it
//   is valid, else std::nullopt.
// Precondition: validateDemGrid(grid) passes (an empty grid gives nullopt).
std::optional<double> sampleDem(const DemGrid& grid, double x_m, double y_m);

// A rectangle of cells of a DemGrid for storage as a blob: `bytes` holds
// cols * rows little-endian float32 (4 bytes each), row-major, its row 0 the
// tile's southmost row (grid row row0), NaN (written as 0x7fc00000) for nodata.
struct DemTile {
  std::size_t col0 = 0, row0 = 0, cols = 0, rows = 0;
  std::string bytes;
};

// Cuts `grid` into tiles of tile_cells x tile_cells cells (0 counts as 1);
// the last tile of each row and column of tiles is smaller when the grid's
// size is not a multiple. Tiles come south to north, west to east within a
// row of tiles. Precondition: validateDemGrid(grid) passes (heights size
// asserted).
std::vector<DemTile> tileDem(const DemGrid& grid, std::size_t tile_cells = 256);

// Rebuilds the grid from its header fields (x0_m, y0_m, cell_m, ncols, nrows;
// heights_m is ignored) and tiles in any order. Errors, all kCorrupt: header
// fields outside the limits ("dem header.cell_m", ...); a tile that is empty, does not
// fit inside the grid, has not cols * rows * 4 bytes, overlaps an earlier
// tile or holds an infinite height ("dem tile (col0, row0)"); cells that no
// tile covers ("dem tiles", naming the first such cell).
Result<DemGrid> assembleDem(DemGrid header, const std::vector<DemTile>& tiles);

}  // namespace ta::storage
