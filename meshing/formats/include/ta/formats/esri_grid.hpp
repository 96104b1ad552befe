#pragma once
// The ESRI ASCII grid ("AAIGrid", .asc): a DemGrid (ta/core/dem_grid.hpp) as
// text, the form the atlas imports and exports its coarse DEM in and the
// simulator writes its DEM and class map in. Pure logic: no files.
//
//   ncols 60
//   nrows 30
//   xllcorner 0
//   yllcorner 0
//   cellsize 1
//   NODATA_value -9999
//   <nrows lines of ncols values, the NORTH row (DemGrid row nrows - 1) first>

#include <string>
#include <string_view>
#include <vector>

#include "ta/core/dem_grid.hpp"
#include "ta/core/result.hpp"

namespace ta::formats {

// Reads an ESRI ASCII grid: header lines "key value" for ncols, nrows,
// xllcorner or xllcenter, yllcorner or yllcenter, cellsize and the optional
// NODATA_value (keys case-insensitive, in any order, each once), then nrows
// lines of ncols whitespace-separated numbers, the NORTH row first. Blank
// lines are skipped, "\r\n" reads as "\n", a UTF-8 byte order mark is
// skipped. Numbers are parsed locale-free (std::from_chars; a leading "+"
// is accepted). A value is nodata (NaN) when it equals NODATA_value once both
// are rounded to float32; every other value must be finite and within the
// float32 range. xllcenter/yllcenter give x0_m = xllcenter - cellsize / 2.
// The header counts are checked against the limits and against the bytes that
// follow (at least 2 per value) before anything is allocated.
// Errors: kInvalid with where "dem: line N" naming the problem (unknown,
// duplicate or missing key, bad or non-finite number, too few or too many
// values on a line, too few or too many rows, a value out of range);
// kTooLarge ("dem: line N") when ncols * nrows is over kMaxDemCells.
Result<DemGrid> parseEsriAscii(std::string_view text);

// Writes `grid` as an ESRI ASCII grid (xllcorner/yllcorner, keys as ESRI
// spells them, "\n" line ends) that parseEsriAscii reads back bit for bit:
// positions and cell size in shortest round-trip decimal, heights as the
// shortest decimal of their float32 (std::to_chars: an integral height has no
// point, "2" not "2.0"), NaN cells as the NODATA_value. `nodata` is used
// unless it is not finite or equals a valid height as float32; then the
// float32 just below the lowest height is used instead (-9999 for a grid
// without valid heights; -1e39, which reads as float32 -inf, in the absurd
// case that the lowest height is the lowest float32).
// Precondition: validateDemGrid(grid) passes (heights size asserted).
std::string writeEsriAscii(const DemGrid& grid, double nodata = -9999);

// The text of writeEsriAscii in pieces, for an answer sent while it is
// written (GET /v1/region/dem?format=asc streams it): the pieces joined are
// that text exactly, and none holds more than about `max_bytes`. It reads
// `grid` as it goes: the grid must outlive the writer, unchanged.
// Precondition: as writeEsriAscii's.
class EsriAsciiWriter {
 public:
  explicit EsriAsciiWriter(const DemGrid& grid, double nodata = -9999);

  // Replaces `out` with the next piece: the header first, then whole rows
  // until `out` holds at least `max_bytes` or the grid ends (so a piece is
  // at most max_bytes plus one row). False, with `out` empty, once the text
  // is complete.
  bool next(std::string& out, std::size_t max_bytes);

 private:
  const DemGrid* grid_;
  std::string nodata_text_;
  std::string header_;         // not yet given out (empty once it has been)
  std::size_t rows_done_ = 0;  // rows written, north first
  std::vector<char> row_text_;
};

}  // namespace ta::formats
