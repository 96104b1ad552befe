#include "ta/formats/esri_grid.hpp"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <limits>
#include <sstream>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "support/dem_grids.hpp"
#include "support/temp_dir.hpp"
#include "ta/core/dem_grid.hpp"
#include "ta/formats/files.hpp"
#include "ta/sim/dem.hpp"
#include "ta/sim/site.hpp"

namespace {

using ta::DemGrid;
using ta::ErrorCode;
using ta::validateDemGrid;
using ta::formats::parseEsriAscii;
using ta::formats::writeEsriAscii;
using ta::test::countingGrid;
using ta::test::sameGrid;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

std::string parseError(std::string_view text, ErrorCode code = ErrorCode::kInvalid) {
  const auto r = parseEsriAscii(text);
  REQUIRE_FALSE(r.ok());
  REQUIRE(r.error().code == code);
  return r.error().message();
}

// A 3 x 2 header (lines 1-6) for the parse rejection tests.
const std::string kHeader =
    "ncols 3\nnrows 2\nxllcorner 10\nyllcorner 20\ncellsize 0.5\nNODATA_value -9999\n";

const ta::sim::Site& coarseSite() {
  static const ta::sim::Site site = [] {
    ta::sim::SiteParams params;
    params.cell_m = 0.1;  // builds fast; the DEM code path is the same
    return ta::sim::Site::build(params).value();
  }();
  return site;
}

// What ta::sim::siteGrids puts in DEM cell (ci, cj) (cj counted from the south):
// the mean of surfaceTopAt over samples x samples sub-cell centres.
double simCellMean(const ta::sim::Site& site, double cell_m, int ci, int cj) {
  const int samples = std::clamp(static_cast<int>(std::lround(cell_m / 0.05)), 4, 200);
  double sum = 0;
  for (int b = 0; b < samples; ++b) {
    for (int a = 0; a < samples; ++a) {
      sum += site.surfaceTopAt(ci * cell_m + (a + 0.5) * cell_m / samples,
                               cj * cell_m + (b + 0.5) * cell_m / samples);
    }
  }
  return sum / (samples * samples);
}

std::vector<std::string> textLines(const std::string& text) {
  std::vector<std::string> out;
  std::istringstream in(text);
  for (std::string line; std::getline(in, line);) out.push_back(line);
  return out;
}

}  // namespace

// ---- reading what the simulator writes ------------------------------------

TEST_CASE("the ESRI reader reads the simulator's DEM with the north row first", "[esri]") {
  const ta::sim::Site& site = coarseSite();
  const double cell_m = 2.0;
  const auto files = ta::sim::formatDem(site, cell_m);
  REQUIRE(files.ok());
  const auto dem = parseEsriAscii(files->dem_asc);
  REQUIRE(dem.ok());
  CHECK(dem->ncols == 30);
  CHECK(dem->nrows == 15);
  CHECK(dem->x0_m == 0);
  CHECK(dem->y0_m == 0);
  CHECK(dem->cell_m == 2.0);
  REQUIRE(validateDemGrid(*dem).ok());
  CHECK(std::none_of(dem->heights_m.begin(), dem->heights_m.end(),
                     [](float h) { return std::isnan(h); }));

  // Line 7 (the first after the 6 header lines) is the north row, nrows - 1.
  const std::vector<std::string> lines = textLines(files->dem_asc);
  REQUIRE(lines.size() == 6 + dem->nrows);
  for (std::size_t k = 0; k < dem->nrows; ++k) {
    std::istringstream in(lines[6 + k]);
    const std::size_t row = dem->nrows - 1 - k;
    for (std::size_t col = 0; col < dem->ncols; ++col) {
      double v = 0;
      REQUIRE(in >> v);
      REQUIRE(dem->at(col, row) == static_cast<float>(v));
    }
  }
  // And row 0 is the southmost in W: the values are the site's own cell means.
  for (const auto& [ci, cj] :
       {std::pair{0, 0}, std::pair{0, 14}, std::pair{29, 0}, std::pair{16, 7}, std::pair{4, 10}}) {
    INFO("cell (" << ci << ", " << cj << ")");
    CHECK(dem->at(ci, cj) == static_cast<float>(simCellMean(site, cell_m, ci, cj)));
  }
  // The hill (crest near (32, 15), 2.6 m) stands above the flat zone.
  CHECK(dem->at(16, 7) > dem->at(2, 2) + 1.5);
}

TEST_CASE("the ESRI reader reads the simulator's class grid at half a metre", "[esri]") {
  const auto files = ta::sim::formatDem(coarseSite(), 0.5);
  REQUIRE(files.ok());
  const auto classes = parseEsriAscii(files->classes_asc);
  REQUIRE(classes.ok());
  CHECK(classes->ncols == 120);
  CHECK(classes->nrows == 60);
  CHECK(std::all_of(classes->heights_m.begin(), classes->heights_m.end(),
                    [](float v) { return v == 0 || v == 1 || v == 2; }));
  CHECK(classes->at(119, 0) == 2);  // the rock field lies east of x = 40
  CHECK(classes->at(0, 0) == 0);    // the south-west corner is flat
}

TEST_CASE("the simulator's dem.asc and classes.asc read back as the site's grids bit for bit",
          "[esri]") {
  const ta::sim::Site& site = coarseSite();
  const double cell_m = 2.5;  // 24 x 12 cells
  const auto grids = ta::sim::siteGrids(site, cell_m);
  REQUIRE(grids.ok());
  ta::test::TempDir dir;
  REQUIRE(ta::sim::writeDem(site, cell_m, dir.path()).ok());
  const auto dem_text = ta::formats::readFileBytes(dir.path() / "dem.asc");
  const auto classes_text = ta::formats::readFileBytes(dir.path() / "classes.asc");
  REQUIRE(dem_text.ok());
  REQUIRE(classes_text.ok());

  const auto dem = parseEsriAscii(*dem_text);
  REQUIRE(dem.ok());
  CHECK(sameGrid(*dem, grids->dem));
  CHECK(dem->ncols == 24);
  CHECK(dem->nrows == 12);
  CHECK(dem->cell_m == cell_m);
  // Every cell holds the site's own mean height over it, as float32.
  for (int cj = 0; cj < 12; ++cj) {
    for (int ci = 0; ci < 24; ++ci) {
      INFO("cell (" << ci << ", " << cj << ")");
      const float mean = static_cast<float>(simCellMean(site, cell_m, ci, cj));
      REQUIRE(dem->at(static_cast<std::size_t>(ci), static_cast<std::size_t>(cj)) == mean);
    }
  }

  const auto classes = parseEsriAscii(*classes_text);
  REQUIRE(classes.ok());
  CHECK(sameGrid(*classes, grids->classes));
  CHECK(classes->at(0, 0) == 0);   // the south-west corner is flat
  CHECK(classes->at(23, 0) == 2);  // the rock field lies east of x = 40
  // The codes are written as whole numbers ("2", not "2.0" or "2.0000").
  const std::vector<std::string> lines = textLines(*classes_text);
  REQUIRE(lines.size() == 6 + classes->nrows);
  CHECK(lines[5] == "NODATA_value -9999");
  for (std::size_t k = 6; k < lines.size(); ++k) {
    std::istringstream in(lines[k]);
    for (std::string token; in >> token;) {
      INFO("line " << k + 1 << ": " << lines[k]);
      REQUIRE((token == "0" || token == "1" || token == "2"));
    }
  }
}

// ---- header variants ------------------------------------------------------

TEST_CASE(
    "the ESRI reader takes keys in any case and order, cell centres, no NODATA, CRLF and blank "
    "lines",
    "[esri]") {
  const std::string text =
      "\xEF\xBB\xBF"
      "CellSize\t0.5\r\n"
      "YLLCENTER  20.25\r\n"
      "ncols 3\r\n"
      "\r\n"
      "xllcenter +10.25\r\n"
      "NROWS 2\r\n"
      "1 2 3\r\n"
      "\r\n"
      "\t4  +5 -6.5";  // no final newline
  const auto g = parseEsriAscii(text);
  REQUIRE(g.ok());
  CHECK(g->x0_m == 10.0);
  CHECK(g->y0_m == 20.0);
  CHECK(g->cell_m == 0.5);
  CHECK(g->ncols == 3);
  CHECK(g->nrows == 2);
  CHECK(g->heights_m == std::vector<float>{4, 5, -6.5f, 1, 2, 3});
}

TEST_CASE("the ESRI reader turns values equal to NODATA_value as float32 into NaN", "[esri]") {
  const auto g = parseEsriAscii(kHeader + "-9999 1 -9999.0\n-9999.00001 -9998 2\n");
  REQUIRE(g.ok());
  CHECK(std::isnan(g->at(0, 1)));
  CHECK(g->at(1, 1) == 1);
  CHECK(std::isnan(g->at(2, 1)));
  CHECK(std::isnan(g->at(0, 0)));  // rounds to the same float32 as -9999
  CHECK(g->at(1, 0) == -9998);
  CHECK(g->at(2, 0) == 2);
}

// ---- parse rejections -------------------------------------------------------

TEST_CASE("the ESRI reader rejects an unknown header key", "[esri]") {
  CHECK(parseError("ncols 3\nnrows 2\ndx 0.5\n") == "dem: line 3: unknown header key 'dx'");
}

TEST_CASE("the ESRI reader rejects a duplicate header key", "[esri]") {
  CHECK(parseError("ncols 3\nnrows 2\nNCOLS 3\n") ==
        "dem: line 3: duplicate header key 'ncols' (first on line 1)");
}

TEST_CASE("the ESRI reader rejects a header key without a value", "[esri]") {
  CHECK(parseError("ncols 3\nnrows\n") == "dem: line 2: nrows has no value");
}

TEST_CASE("the ESRI reader rejects text after a header value", "[esri]") {
  CHECK(parseError("ncols 3 4\n") == "dem: line 1: unexpected '4' after the value of ncols");
}

TEST_CASE("the ESRI reader rejects empty text as missing ncols", "[esri]") {
  CHECK(parseError("") == "dem: line 1: missing header key 'ncols'");
}

TEST_CASE("the ESRI reader rejects a header without ncols", "[esri]") {
  CHECK(parseError("nrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 3\n4 5 6\n") ==
        "dem: line 5: missing header key 'ncols'");
}

TEST_CASE("the ESRI reader rejects a header without nrows", "[esri]") {
  CHECK(parseError("ncols 3\nxllcorner 0\nyllcorner 0\ncellsize 1\n") ==
        "dem: line 5: missing header key 'nrows'");
}

TEST_CASE("the ESRI reader rejects a header without xllcorner or xllcenter", "[esri]") {
  CHECK(parseError("ncols 3\nnrows 2\nyllcorner 0\ncellsize 1\n1 2 3\n") ==
        "dem: line 5: missing header key 'xllcorner' (or 'xllcenter')");
}

TEST_CASE("the ESRI reader rejects a header without yllcorner or yllcenter", "[esri]") {
  CHECK(parseError("ncols 3\nnrows 2\nxllcorner 0\ncellsize 1\n1 2 3\n") ==
        "dem: line 5: missing header key 'yllcorner' (or 'yllcenter')");
}

TEST_CASE("the ESRI reader rejects a header without cellsize", "[esri]") {
  CHECK(parseError("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\n1 2 3\n") ==
        "dem: line 5: missing header key 'cellsize'");
}

TEST_CASE("the ESRI reader rejects both xllcorner and xllcenter", "[esri]") {
  CHECK(parseError("ncols 3\nnrows 2\nxllcorner 0\nxllcenter 0.5\nyllcorner 0\ncellsize 1\n") ==
        "dem: line 4: both xllcorner and xllcenter are given");
}

TEST_CASE("the ESRI reader rejects a count that is not a whole number", "[esri]") {
  CHECK(parseError("ncols 2.5\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n") ==
        "dem: line 1: ncols '2.5' is not a whole number");
}

TEST_CASE("the ESRI reader rejects a negative count", "[esri]") {
  CHECK(parseError("ncols 3\nnrows -2\nxllcorner 0\nyllcorner 0\ncellsize 1\n") ==
        "dem: line 2: nrows '-2' is negative");
}

TEST_CASE("the ESRI reader rejects a zero count", "[esri]") {
  CHECK(parseError("ncols 3\nnrows 0\nxllcorner 0\nyllcorner 0\ncellsize 1\n") ==
        "dem: line 2: nrows must be at least 1");
}

TEST_CASE("the ESRI reader rejects a count over the cell limit as too large", "[esri]") {
  CHECK(parseError("ncols 300000000\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\n",
                   ErrorCode::kTooLarge) ==
        "dem: line 1: ncols 300000000 is over the limit of 2^28 = 268435456");
}

TEST_CASE("the ESRI reader rejects a count beyond 64 bits as too large", "[esri]") {
  CHECK(parseError("ncols 3\nnrows 99999999999999999999999\nxllcorner 0\nyllcorner 0\ncellsize 1\n",
                   ErrorCode::kTooLarge) ==
        "dem: line 2: nrows '99999999999999999999999' is over the limit of 2^28 = 268435456");
}

TEST_CASE("the ESRI reader rejects ncols x nrows over the cell limit as too large", "[esri]") {
  CHECK(parseError("ncols 100000\nnrows 100000\nxllcorner 0\nyllcorner 0\ncellsize 1\n",
                   ErrorCode::kTooLarge) ==
        "dem: line 2: ncols x nrows = 100000 x 100000 cells is over the limit of 2^28 = 268435456");
}

TEST_CASE(
    "the ESRI reader refuses a header promising more values than the text holds, before allocating",
    "[esri]") {
  CHECK(
      parseError("ncols 10000\nnrows 10000\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 3\n") ==
      "dem: line 6: the header promises 100000000 values (10000 x 10000) but only 6 bytes follow");
}

TEST_CASE("the ESRI reader rejects a cellsize that is not a number", "[esri]") {
  CHECK(parseError("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1m\n") ==
        "dem: line 5: cellsize '1m' is not a number");
}

TEST_CASE("the ESRI reader rejects a cellsize out of the double range", "[esri]") {
  CHECK(parseError("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1e400\n") ==
        "dem: line 5: cellsize '1e400' is out of the double range");
}

TEST_CASE("the ESRI reader rejects a non-finite cellsize", "[esri]") {
  CHECK(parseError("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize inf\n") ==
        "dem: line 5: cellsize 'inf' is not finite");
}

TEST_CASE("the ESRI reader rejects a cellsize that is not positive", "[esri]") {
  CHECK(parseError("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize -0.5\n") ==
        "dem: line 5: cellsize must be a finite number > 0, not -0.5");
}

TEST_CASE("the ESRI reader rejects a cellsize below the minimum", "[esri]") {
  CHECK(parseError("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1e-5\n") ==
        "dem: line 5: cellsize 1e-05 m is below the minimum of 1e-04 m");
}

TEST_CASE("the ESRI reader rejects a non-finite corner", "[esri]") {
  CHECK(parseError("ncols 3\nnrows 2\nxllcorner nan\nyllcorner 0\ncellsize 1\n") ==
        "dem: line 3: xllcorner 'nan' is not finite");
}

TEST_CASE("the ESRI reader rejects a grid reaching beyond the coordinate limit", "[esri]") {
  CHECK(parseError("ncols 3\nnrows 2\nxllcorner 0\nyllcenter 9999999.5\ncellsize 1\n") ==
        "dem: line 4: the grid spans y in [9999999, 10000001] m, beyond the +-1e+07 m limit");
}

TEST_CASE("the ESRI reader rejects a NODATA_value that is not a number", "[esri]") {
  CHECK(parseError("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\nNODATA_value none\n") ==
        "dem: line 6: NODATA_value 'none' is not a number");
}

TEST_CASE("the ESRI reader rejects a value that is not a number", "[esri]") {
  CHECK(parseError(kHeader + "1 2 3\n4 5,5 6\n") == "dem: line 8: '5,5' is not a number");
}

TEST_CASE("the ESRI reader rejects a non-finite value", "[esri]") {
  CHECK(parseError(kHeader + "1 nan 3\n4 5 6\n") == "dem: line 7: 'nan' is not finite");
}

TEST_CASE("the ESRI reader rejects a value outside the float32 range", "[esri]") {
  CHECK(parseError(kHeader + "1 2 3\n4 5 -1e39\n") ==
        "dem: line 8: '-1e39' is outside the float32 range");
}

TEST_CASE("the ESRI reader rejects a value out of the double range", "[esri]") {
  CHECK(parseError(kHeader + "1 2 3\n4 1e999 6\n") ==
        "dem: line 8: '1e999' is out of the double range");
}

TEST_CASE("the ESRI reader rejects a row with too few values", "[esri]") {
  CHECK(parseError(kHeader + "1 2\n3\n4 5 6\n") == "dem: line 7: too few values: 2 of ncols = 3");
}

TEST_CASE("the ESRI reader rejects a row with too many values", "[esri]") {
  CHECK(parseError(kHeader + "1 2 3\n4 5 6 7\n") ==
        "dem: line 8: too many values: more than ncols = 3");
}

TEST_CASE("the ESRI reader rejects text that ends before nrows rows", "[esri]") {
  CHECK(parseError(kHeader + "1.000 2.000 3.000\n\n") ==
        "dem: line 9: too few rows: the text ends after 1 of nrows = 2");
}

TEST_CASE("the ESRI reader rejects more rows than nrows", "[esri]") {
  CHECK(parseError(kHeader + "1 2 3\n4 5 6\n\n7 8 9\n") ==
        "dem: line 10: too many rows: more than nrows = 2");
}

TEST_CASE("the ESRI reader survives every truncation and byte substitution of a grid", "[esri]") {
  const std::string text = kHeader + "1 -9999 3.5\n4e2 5 6\n";
  for (std::size_t n = 0; n <= text.size(); ++n) {
    const auto r = parseEsriAscii(std::string_view(text).substr(0, n));
    if (r.ok()) CHECK(validateDemGrid(*r).ok());
  }
  const std::string subs = std::string("\n x9-+.e\0\xff", 10);
  std::size_t accepted = 0;
  for (std::size_t i = 0; i < text.size(); ++i) {
    for (const char c : subs) {
      std::string mutated = text;
      mutated[i] = c;
      const auto r = parseEsriAscii(mutated);
      if (r.ok()) {
        ++accepted;
        CHECK(validateDemGrid(*r).ok());
      } else {
        CHECK_FALSE(r.error().where.empty());
      }
    }
  }
  CHECK(accepted > 0);
}

// ---- writing --------------------------------------------------------------

TEST_CASE("the ESRI writer writes the header, then rows north first with nodata", "[esri]") {
  DemGrid g;
  g.x0_m = 0.5;
  g.y0_m = -1;
  g.cell_m = 0.25;
  g.ncols = 2;
  g.nrows = 2;
  g.heights_m = {1, 2, 3, kNaN};
  CHECK(writeEsriAscii(g) ==
        "ncols 2\nnrows 2\nxllcorner 0.5\nyllcorner -1\ncellsize 0.25\nNODATA_value -9999\n3 "
        "-9999\n1 2\n");
}

TEST_CASE("the ESRI writer round-trips through the reader bit for bit", "[esri]") {
  DemGrid g;
  g.x0_m = 512345.675;
  g.y0_m = -0.1;
  g.cell_m = 0.05;
  g.ncols = 4;
  g.nrows = 3;
  g.heights_m = {0.0f,
                 -0.0f,
                 1e-7f,
                 123456.789f,
                 -4321.5f,
                 std::numeric_limits<float>::denorm_min(),
                 std::numeric_limits<float>::max(),
                 std::numeric_limits<float>::lowest(),
                 kNaN,
                 0.1f,
                 -9998.999f,
                 kNaN};
  REQUIRE(validateDemGrid(g).ok());
  const auto back = parseEsriAscii(writeEsriAscii(g));
  REQUIRE(back.ok());
  CHECK(sameGrid(*back, g));
}

TEST_CASE("the ESRI writer picks another nodata value when the requested one is a valid height",
          "[esri]") {
  DemGrid g = countingGrid(5, 4);
  g.heights_m[0] = -9999;
  const std::string text = writeEsriAscii(g, -9999);
  CHECK(text.find("NODATA_value -9999\n") == std::string::npos);
  const auto back = parseEsriAscii(text);
  REQUIRE(back.ok());
  CHECK(sameGrid(*back, g));
}

TEST_CASE("the ESRI writer round-trips a grid holding the lowest float32 and nodata", "[esri]") {
  DemGrid g = countingGrid(3, 3);
  g.heights_m[1] = std::numeric_limits<float>::lowest();
  const std::string text = writeEsriAscii(g, std::nan(""));
  CHECK(text.find("NODATA_value -1e+39\n") != std::string::npos);
  const auto back = parseEsriAscii(text);
  REQUIRE(back.ok());
  CHECK(sameGrid(*back, g));
}

TEST_CASE("EsriAsciiWriter's pieces, however small, join to writeEsriAscii's text", "[esri]") {
  DemGrid g = countingGrid(13, 7);
  g.heights_m[5] = kNaN;
  const std::string whole = writeEsriAscii(g);
  for (const std::size_t max_bytes : {std::size_t{1}, std::size_t{40}, std::size_t{1000}}) {
    INFO("pieces of " << max_bytes);
    ta::formats::EsriAsciiWriter writer(g);
    std::string joined, piece;
    std::size_t pieces = 0;
    while (writer.next(piece, max_bytes)) {
      REQUIRE_FALSE(piece.empty());
      joined += piece;
      ++pieces;
    }
    CHECK(joined == whole);
    // The header (about 80 bytes) and each row (about 50) reach 40 bytes alone.
    CHECK(pieces == (max_bytes == 1000 ? 1u : 8u));
  }
  const auto back = parseEsriAscii(whole);
  REQUIRE(back.ok());
  CHECK(sameGrid(*back, g));
}
