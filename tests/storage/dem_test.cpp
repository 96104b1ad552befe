#include "ta/storage/dem.hpp"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <sstream>
#include <string>
#include <vector>

#include "ta/core/dem_grid.hpp"
#include "ta/sim/dem.hpp"
#include "ta/sim/site.hpp"

namespace {

using ta::ErrorCode;
using ta::storage::assembleDem;
using ta::DemGrid;
using ta::storage::DemTile;
using ta::storage::parseEsriAscii;
using ta::storage::sampleDem;
using ta::storage::tileDem;
using ta::validateDemGrid;
using ta::storage::writeEsriAscii;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

// A grid whose cell centres lie on z = a x + b y + c.
struct Plane {
  double a = 0.25, b = -0.5, c = 3;
  double at(double x, double y) const { return a * x + b * y + c; }
};

// 7 x 5 cells of 0.5 m from (10, -4): centres at x = 10.25 .. 13.25,
// y = -3.75 .. -1.75, heights multiples of 1/16 (exact in float32).
DemGrid planeGrid(const Plane& p = {}, std::size_t ncols = 7, std::size_t nrows = 5) {
  DemGrid g;
  g.x0_m = 10;
  g.y0_m = -4;
  g.cell_m = 0.5;
  g.ncols = ncols;
  g.nrows = nrows;
  for (std::size_t r = 0; r < nrows; ++r) {
    for (std::size_t c = 0; c < ncols; ++c) {
      g.heights_m.push_back(
          static_cast<float>(p.at(g.x0_m + (c + 0.5) * g.cell_m, g.y0_m + (r + 0.5) * g.cell_m)));
    }
  }
  return g;
}

// A grid of distinct heights 100 + 10 row + col, some of them nodata.
DemGrid countingGrid(std::size_t ncols, std::size_t nrows) {
  DemGrid g;
  g.x0_m = -3.5;
  g.y0_m = 7.25;
  g.cell_m = 0.25;
  g.ncols = ncols;
  g.nrows = nrows;
  for (std::size_t r = 0; r < nrows; ++r) {
    for (std::size_t c = 0; c < ncols; ++c) {
      g.heights_m.push_back((r * ncols + c) % 7 == 3 ? kNaN : static_cast<float>(100 + 10 * r + c));
    }
  }
  return g;
}

// Same header fields and the same heights bit for bit (any NaN matching any NaN).
bool sameGrid(const DemGrid& a, const DemGrid& b) {
  if (std::memcmp(&a.x0_m, &b.x0_m, sizeof(double)) != 0 ||
      std::memcmp(&a.y0_m, &b.y0_m, sizeof(double)) != 0 ||
      std::memcmp(&a.cell_m, &b.cell_m, sizeof(double)) != 0 || a.ncols != b.ncols ||
      a.nrows != b.nrows || a.heights_m.size() != b.heights_m.size()) {
    return false;
  }
  for (std::size_t i = 0; i < a.heights_m.size(); ++i) {
    const float x = a.heights_m[i], y = b.heights_m[i];
    if (std::isnan(x) || std::isnan(y)) {
      if (std::isnan(x) != std::isnan(y)) return false;
    } else if (std::memcmp(&x, &y, sizeof(float)) != 0) {
      return false;
    }
  }
  return true;
}

DemGrid headerOf(const DemGrid& g) {
  DemGrid h = g;
  h.heights_m.clear();
  return h;
}

std::string parseError(std::string_view text, ErrorCode code = ErrorCode::kInvalid) {
  const auto r = parseEsriAscii(text);
  REQUIRE_FALSE(r.ok());
  REQUIRE(r.error().code == code);
  return r.error().message();
}

std::string assembleError(const DemGrid& header, const std::vector<DemTile>& tiles) {
  const auto r = assembleDem(header, tiles);
  REQUIRE_FALSE(r.ok());
  REQUIRE(r.error().code == ErrorCode::kCorrupt);
  return r.error().message();
}

std::string validateError(const DemGrid& g, ErrorCode code = ErrorCode::kInvalid) {
  const auto s = validateDemGrid(g);
  REQUIRE_FALSE(s.ok());
  REQUIRE(s.error().code == code);
  return s.error().message();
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

// What ta::sim::formatDem puts in cell (ci, cj) (cj counted from the south):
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

TEST_CASE("the ESRI reader reads the simulator's DEM with the north row first", "[dem]") {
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
    CHECK(dem->at(ci, cj) == Approx(simCellMean(site, cell_m, ci, cj)).margin(6e-5));
  }
  // The hill (crest near (32, 15), 2.6 m) stands above the flat zone.
  CHECK(*sampleDem(*dem, 32, 15) > *sampleDem(*dem, 5, 5) + 1.5);
}

TEST_CASE("the ESRI reader reads the simulator's class grid at half a metre", "[dem]") {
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

// ---- header variants ------------------------------------------------------

TEST_CASE(
    "the ESRI reader takes keys in any case and order, cell centres, no NODATA, CRLF and blank "
    "lines",
    "[dem]") {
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

TEST_CASE("the ESRI reader turns values equal to NODATA_value as float32 into NaN", "[dem]") {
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

TEST_CASE("the ESRI reader rejects an unknown header key", "[dem]") {
  CHECK(parseError("ncols 3\nnrows 2\ndx 0.5\n") == "dem: line 3: unknown header key 'dx'");
}

TEST_CASE("the ESRI reader rejects a duplicate header key", "[dem]") {
  CHECK(parseError("ncols 3\nnrows 2\nNCOLS 3\n") ==
        "dem: line 3: duplicate header key 'ncols' (first on line 1)");
}

TEST_CASE("the ESRI reader rejects a header key without a value", "[dem]") {
  CHECK(parseError("ncols 3\nnrows\n") == "dem: line 2: nrows has no value");
}

TEST_CASE("the ESRI reader rejects text after a header value", "[dem]") {
  CHECK(parseError("ncols 3 4\n") == "dem: line 1: unexpected '4' after the value of ncols");
}

TEST_CASE("the ESRI reader rejects empty text as missing ncols", "[dem]") {
  CHECK(parseError("") == "dem: line 1: missing header key 'ncols'");
}

TEST_CASE("the ESRI reader rejects a header without ncols", "[dem]") {
  CHECK(parseError("nrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 3\n4 5 6\n") ==
        "dem: line 5: missing header key 'ncols'");
}

TEST_CASE("the ESRI reader rejects a header without nrows", "[dem]") {
  CHECK(parseError("ncols 3\nxllcorner 0\nyllcorner 0\ncellsize 1\n") ==
        "dem: line 5: missing header key 'nrows'");
}

TEST_CASE("the ESRI reader rejects a header without xllcorner or xllcenter", "[dem]") {
  CHECK(parseError("ncols 3\nnrows 2\nyllcorner 0\ncellsize 1\n1 2 3\n") ==
        "dem: line 5: missing header key 'xllcorner' (or 'xllcenter')");
}

TEST_CASE("the ESRI reader rejects a header without yllcorner or yllcenter", "[dem]") {
  CHECK(parseError("ncols 3\nnrows 2\nxllcorner 0\ncellsize 1\n1 2 3\n") ==
        "dem: line 5: missing header key 'yllcorner' (or 'yllcenter')");
}

TEST_CASE("the ESRI reader rejects a header without cellsize", "[dem]") {
  CHECK(parseError("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\n1 2 3\n") ==
        "dem: line 5: missing header key 'cellsize'");
}

TEST_CASE("the ESRI reader rejects both xllcorner and xllcenter", "[dem]") {
  CHECK(parseError("ncols 3\nnrows 2\nxllcorner 0\nxllcenter 0.5\nyllcorner 0\ncellsize 1\n") ==
        "dem: line 4: both xllcorner and xllcenter are given");
}

TEST_CASE("the ESRI reader rejects a count that is not a whole number", "[dem]") {
  CHECK(parseError("ncols 2.5\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\n") ==
        "dem: line 1: ncols '2.5' is not a whole number");
}

TEST_CASE("the ESRI reader rejects a negative count", "[dem]") {
  CHECK(parseError("ncols 3\nnrows -2\nxllcorner 0\nyllcorner 0\ncellsize 1\n") ==
        "dem: line 2: nrows '-2' is negative");
}

TEST_CASE("the ESRI reader rejects a zero count", "[dem]") {
  CHECK(parseError("ncols 3\nnrows 0\nxllcorner 0\nyllcorner 0\ncellsize 1\n") ==
        "dem: line 2: nrows must be at least 1");
}

TEST_CASE("the ESRI reader rejects a count over the cell limit as too large", "[dem]") {
  CHECK(parseError("ncols 300000000\nnrows 1\nxllcorner 0\nyllcorner 0\ncellsize 1\n",
                   ErrorCode::kTooLarge) ==
        "dem: line 1: ncols 300000000 is over the limit of 2^28 = 268435456");
}

TEST_CASE("the ESRI reader rejects a count beyond 64 bits as too large", "[dem]") {
  CHECK(parseError("ncols 3\nnrows 99999999999999999999999\nxllcorner 0\nyllcorner 0\ncellsize 1\n",
                   ErrorCode::kTooLarge) ==
        "dem: line 2: nrows '99999999999999999999999' is over the limit of 2^28 = 268435456");
}

TEST_CASE("the ESRI reader rejects ncols x nrows over the cell limit as too large", "[dem]") {
  CHECK(parseError("ncols 100000\nnrows 100000\nxllcorner 0\nyllcorner 0\ncellsize 1\n",
                   ErrorCode::kTooLarge) ==
        "dem: line 2: ncols x nrows = 100000 x 100000 cells is over the limit of 2^28 = 268435456");
}

TEST_CASE(
    "the ESRI reader refuses a header promising more values than the text holds, before allocating",
    "[dem]") {
  CHECK(
      parseError("ncols 10000\nnrows 10000\nxllcorner 0\nyllcorner 0\ncellsize 1\n1 2 3\n") ==
      "dem: line 6: the header promises 100000000 values (10000 x 10000) but only 6 bytes follow");
}

TEST_CASE("the ESRI reader rejects a cellsize that is not a number", "[dem]") {
  CHECK(parseError("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1m\n") ==
        "dem: line 5: cellsize '1m' is not a number");
}

TEST_CASE("the ESRI reader rejects a cellsize out of the double range", "[dem]") {
  CHECK(parseError("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1e400\n") ==
        "dem: line 5: cellsize '1e400' is out of the double range");
}

TEST_CASE("the ESRI reader rejects a non-finite cellsize", "[dem]") {
  CHECK(parseError("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize inf\n") ==
        "dem: line 5: cellsize 'inf' is not finite");
}

TEST_CASE("the ESRI reader rejects a cellsize that is not positive", "[dem]") {
  CHECK(parseError("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize -0.5\n") ==
        "dem: line 5: cellsize must be a finite number > 0, not -0.5");
}

TEST_CASE("the ESRI reader rejects a cellsize below the minimum", "[dem]") {
  CHECK(parseError("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1e-5\n") ==
        "dem: line 5: cellsize 1e-05 m is below the minimum of 1e-04 m");
}

TEST_CASE("the ESRI reader rejects a non-finite corner", "[dem]") {
  CHECK(parseError("ncols 3\nnrows 2\nxllcorner nan\nyllcorner 0\ncellsize 1\n") ==
        "dem: line 3: xllcorner 'nan' is not finite");
}

TEST_CASE("the ESRI reader rejects a grid reaching beyond the coordinate limit", "[dem]") {
  CHECK(parseError("ncols 3\nnrows 2\nxllcorner 0\nyllcenter 99999999.5\ncellsize 1\n") ==
        "dem: line 4: the grid spans y in [99999999, 100000001] m, beyond the +-1e+08 m limit");
}

TEST_CASE("the ESRI reader rejects a NODATA_value that is not a number", "[dem]") {
  CHECK(parseError("ncols 3\nnrows 2\nxllcorner 0\nyllcorner 0\ncellsize 1\nNODATA_value none\n") ==
        "dem: line 6: NODATA_value 'none' is not a number");
}

TEST_CASE("the ESRI reader rejects a value that is not a number", "[dem]") {
  CHECK(parseError(kHeader + "1 2 3\n4 5,5 6\n") == "dem: line 8: '5,5' is not a number");
}

TEST_CASE("the ESRI reader rejects a non-finite value", "[dem]") {
  CHECK(parseError(kHeader + "1 nan 3\n4 5 6\n") == "dem: line 7: 'nan' is not finite");
}

TEST_CASE("the ESRI reader rejects a value outside the float32 range", "[dem]") {
  CHECK(parseError(kHeader + "1 2 3\n4 5 -1e39\n") ==
        "dem: line 8: '-1e39' is outside the float32 range");
}

TEST_CASE("the ESRI reader rejects a value out of the double range", "[dem]") {
  CHECK(parseError(kHeader + "1 2 3\n4 1e999 6\n") ==
        "dem: line 8: '1e999' is out of the double range");
}

TEST_CASE("the ESRI reader rejects a row with too few values", "[dem]") {
  CHECK(parseError(kHeader + "1 2\n3\n4 5 6\n") == "dem: line 7: too few values: 2 of ncols = 3");
}

TEST_CASE("the ESRI reader rejects a row with too many values", "[dem]") {
  CHECK(parseError(kHeader + "1 2 3\n4 5 6 7\n") ==
        "dem: line 8: too many values: more than ncols = 3");
}

TEST_CASE("the ESRI reader rejects text that ends before nrows rows", "[dem]") {
  CHECK(parseError(kHeader + "1.000 2.000 3.000\n\n") ==
        "dem: line 9: too few rows: the text ends after 1 of nrows = 2");
}

TEST_CASE("the ESRI reader rejects more rows than nrows", "[dem]") {
  CHECK(parseError(kHeader + "1 2 3\n4 5 6\n\n7 8 9\n") ==
        "dem: line 10: too many rows: more than nrows = 2");
}

TEST_CASE("the ESRI reader survives every truncation and byte substitution of a grid", "[dem]") {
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

TEST_CASE("the ESRI writer writes the header, then rows north first with nodata", "[dem]") {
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

TEST_CASE("the ESRI writer round-trips through the reader bit for bit", "[dem]") {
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
          "[dem]") {
  DemGrid g = countingGrid(5, 4);
  g.heights_m[0] = -9999;
  const std::string text = writeEsriAscii(g, -9999);
  CHECK(text.find("NODATA_value -9999\n") == std::string::npos);
  const auto back = parseEsriAscii(text);
  REQUIRE(back.ok());
  CHECK(sameGrid(*back, g));
}

TEST_CASE("the ESRI writer round-trips a grid holding the lowest float32 and nodata", "[dem]") {
  DemGrid g = countingGrid(3, 3);
  g.heights_m[1] = std::numeric_limits<float>::lowest();
  const std::string text = writeEsriAscii(g, std::nan(""));
  CHECK(text.find("NODATA_value -1e+39\n") != std::string::npos);
  const auto back = parseEsriAscii(text);
  REQUIRE(back.ok());
  CHECK(sameGrid(*back, g));
}

TEST_CASE("a 0.05 m grid kilometres from the origin keeps positions and samples exact", "[dem]") {
  DemGrid g;
  g.x0_m = 512345.675;
  g.y0_m = 4123456.05;
  g.cell_m = 0.05;
  g.ncols = 40000;  // 2 km
  g.nrows = 3;
  for (std::size_t r = 0; r < g.nrows; ++r) {
    for (std::size_t c = 0; c < g.ncols; ++c)
      g.heights_m.push_back(static_cast<float>(0.001 * c + 0.5 * r));
  }
  const auto back = parseEsriAscii(writeEsriAscii(g));
  REQUIRE(back.ok());
  REQUIRE(sameGrid(*back, g));
  const std::size_t c = 39998;
  const double xc = g.x0_m + (c + 0.5) * g.cell_m, yc = g.y0_m + 1.5 * g.cell_m;
  CHECK(*sampleDem(*back, xc, yc) == Approx(g.at(c, 1)).margin(1e-6));
  CHECK(*sampleDem(*back, xc + g.cell_m / 2, yc) ==
        Approx((g.at(c, 1) + g.at(c + 1, 1)) / 2.0).margin(1e-6));
  CHECK(*sampleDem(*back, xc, yc + g.cell_m / 4) ==
        Approx(0.75 * g.at(c, 1) + 0.25 * g.at(c, 2)).margin(1e-6));
}

// ---- sampling -------------------------------------------------------------

TEST_CASE("bilinear sampling reproduces a plane inside the cell centres", "[dem]") {
  const Plane p;
  const DemGrid g = planeGrid(p);
  for (double x = 10.25; x <= 13.25; x += 0.137) {
    for (double y = -3.75; y <= -1.75; y += 0.093) {
      INFO("x " << x << " y " << y);
      const auto z = sampleDem(g, x, y);
      REQUIRE(z);
      CHECK(*z == Approx(p.at(x, y)).margin(1e-12));
    }
  }
  CHECK(*sampleDem(g, 13.25, -1.75) == p.at(13.25, -1.75));  // the last centre itself
}

TEST_CASE("sampling within half a cell of the edge clamps to the edge centres", "[dem]") {
  const Plane p;
  const DemGrid g = planeGrid(p);
  const auto clamped = [&](double x, double y) {
    return p.at(std::clamp(x, 10.25, 13.25), std::clamp(y, -3.75, -1.75));
  };
  for (const auto& [x, y] :
       {std::pair{10.0, -3.0}, std::pair{10.1, -2.2}, std::pair{13.5, -3.0}, std::pair{13.4, -2.0},
        std::pair{11.3, -4.0}, std::pair{12.0, -3.9}, std::pair{11.7, -1.5}, std::pair{12.2, -1.6},
        std::pair{10.0, -4.0}, std::pair{13.5, -1.5}, std::pair{10.2, -1.6}}) {
    INFO("x " << x << " y " << y);
    const auto z = sampleDem(g, x, y);
    REQUIRE(z);
    CHECK(*z == Approx(clamped(x, y)).margin(1e-12));
  }
}

TEST_CASE("sampling a grid one cell wide is constant across it and linear along it", "[dem]") {
  const Plane p;
  const DemGrid g = planeGrid(p, 1, 5);
  CHECK(*sampleDem(g, 10.0, -3.0) == Approx(p.at(10.25, -3.0)).margin(1e-12));
  CHECK(*sampleDem(g, 10.5, -3.0) == Approx(p.at(10.25, -3.0)).margin(1e-12));
  CHECK(*sampleDem(g, 10.3, -2.1) == Approx(p.at(10.25, -2.1)).margin(1e-12));
}

TEST_CASE("sampling beside nodata falls back to the nearest cell, or nullopt when it is nodata",
          "[dem]") {
  DemGrid g;
  g.cell_m = 1;
  g.ncols = 3;
  g.nrows = 3;
  g.heights_m = {1, 2, 3, 4, kNaN, 6, 7, 8, 9};               // (1, 1) is nodata
  CHECK(sampleDem(g, 0.9, 0.6) == std::optional<double>(1));  // needs (1, 1); nearest is (0, 0)
  CHECK(sampleDem(g, 2.2, 1.9) == std::optional<double>(6));  // nearest (2, 1)
  CHECK(sampleDem(g, 1.0, 1.0) == std::nullopt);              // the boundary belongs to (1, 1)
  CHECK(sampleDem(g, 1.2, 1.7) == std::nullopt);              // inside the nodata cell
  CHECK(sampleDem(g, 0.5, 1.5) == std::optional<double>(4));  // a centre needs only its own cell
  CHECK(sampleDem(g, 0.5, 2.0) ==
        std::optional<double>(5.5));  // between (0, 1) and (0, 2): weight 0 on (1, *)
  CHECK(sampleDem(g, 2.5, 0.1) == std::optional<double>(3));  // in the clamped corner band
}

TEST_CASE("sampling a grid without valid cells gives nullopt", "[dem]") {
  DemGrid g;
  g.ncols = 2;
  g.nrows = 1;
  g.heights_m = {kNaN, kNaN};
  CHECK(sampleDem(g, 0.5, 0.5) == std::nullopt);
  CHECK(sampleDem(g, 1.0, 0.5) == std::nullopt);
}

TEST_CASE("sampling outside the grid or at a non-finite position gives nullopt", "[dem]") {
  const DemGrid g = planeGrid();  // x in [10, 13.5], y in [-4, -1.5]
  CHECK(sampleDem(g, 9.999, -3) == std::nullopt);
  CHECK(sampleDem(g, 13.501, -3) == std::nullopt);
  CHECK(sampleDem(g, 12, -4.001) == std::nullopt);
  CHECK(sampleDem(g, 12, -1.499) == std::nullopt);
  CHECK(sampleDem(g, -1e300, 1e300) == std::nullopt);
  CHECK(sampleDem(g, std::nan(""), -3) == std::nullopt);
  CHECK(sampleDem(g, 12, std::numeric_limits<double>::infinity()) == std::nullopt);
  CHECK(sampleDem(DemGrid{}, 0, 0) == std::nullopt);
}

// ---- validation -----------------------------------------------------------

TEST_CASE("validateDemGrid accepts a grid with nodata", "[dem]") {
  CHECK(validateDemGrid(countingGrid(5, 4)).ok());
}

TEST_CASE("validateDemGrid names the field under the given prefix", "[dem]") {
  DemGrid g = countingGrid(2, 2);
  g.cell_m = 0;
  const auto s = validateDemGrid(g, "site.dem");
  REQUIRE_FALSE(s.ok());
  CHECK(s.error().where == "site.dem.cell_m");
}

TEST_CASE("validateDemGrid rejects a grid without columns", "[dem]") {
  DemGrid g;
  g.nrows = 1;
  CHECK(validateError(g) == "dem.ncols: must be at least 1");
}

TEST_CASE("validateDemGrid rejects a grid without rows", "[dem]") {
  DemGrid g;
  g.ncols = 1;
  CHECK(validateError(g) == "dem.nrows: must be at least 1");
}

TEST_CASE("validateDemGrid rejects more cells than the limit as too large", "[dem]") {
  DemGrid g;
  g.ncols = std::size_t{1} << 15;
  g.nrows = std::size_t{1} << 14;
  CHECK(validateError(g, ErrorCode::kTooLarge) ==
        "dem: ncols x nrows = 32768 x 16384 cells is over the limit of 2^28 = 268435456");
}

TEST_CASE("validateDemGrid rejects a non-finite cell size", "[dem]") {
  DemGrid g = countingGrid(2, 2);
  g.cell_m = std::nan("");
  CHECK(validateError(g) == "dem.cell_m: must be a finite number > 0, not nan");
}

TEST_CASE("validateDemGrid rejects a cell size below the minimum", "[dem]") {
  DemGrid g = countingGrid(2, 2);
  g.cell_m = 5e-5;
  CHECK(validateError(g) == "dem.cell_m: 5e-05 m is below the minimum of 1e-04 m");
}

TEST_CASE("validateDemGrid rejects a non-finite origin", "[dem]") {
  DemGrid g = countingGrid(2, 2);
  g.x0_m = -std::numeric_limits<double>::infinity();
  CHECK(validateError(g) == "dem.x0_m: must be finite, not -inf");
}

TEST_CASE("validateDemGrid rejects a grid reaching beyond the coordinate limit", "[dem]") {
  DemGrid g = countingGrid(2, 2);
  g.cell_m = 6e7;
  g.x0_m = 0;
  g.y0_m = -1e8;
  CHECK(validateError(g) ==
        "dem.x0_m: the grid spans x in [0, 1.2e+08] m, beyond the +-1e+08 m limit");
}

TEST_CASE("validateDemGrid rejects heights of the wrong count", "[dem]") {
  DemGrid g = countingGrid(3, 2);
  g.heights_m.pop_back();
  CHECK(validateError(g) == "dem.heights_m: holds 5 values, ncols x nrows = 6");
}

TEST_CASE("validateDemGrid rejects an infinite height", "[dem]") {
  DemGrid g = countingGrid(3, 2);
  g.heights_m[4] = std::numeric_limits<float>::infinity();
  CHECK(validateError(g) == "dem.heights_m: cell (1, 1) is infinite (nodata is NaN)");
}

// ---- tiles ------------------------------------------------------------------

TEST_CASE("tiles are little-endian float32 with one NaN pattern for nodata", "[dem]") {
  DemGrid g;
  g.ncols = 2;
  g.nrows = 1;
  g.heights_m = {1.0f, -kNaN};
  const auto tiles = tileDem(g);
  REQUIRE(tiles.size() == 1);
  CHECK(tiles[0].bytes == std::string("\x00\x00\x80\x3f\x00\x00\xc0\x7f", 8));
}

TEST_CASE("tiling a grid that is a multiple of the tile size gives whole tiles that assemble back",
          "[dem]") {
  const DemGrid g = countingGrid(4, 6);
  const auto tiles = tileDem(g, 2);
  REQUIRE(tiles.size() == 6);
  for (const DemTile& t : tiles) {
    CHECK(t.cols == 2);
    CHECK(t.rows == 2);
    CHECK(t.bytes.size() == 16);
  }
  CHECK(tiles[1].col0 == 2);
  CHECK(tiles[1].row0 == 0);
  CHECK(tiles[2].col0 == 0);
  CHECK(tiles[2].row0 == 2);
  const auto back = assembleDem(headerOf(g), tiles);
  REQUIRE(back.ok());
  CHECK(sameGrid(*back, g));
}

TEST_CASE(
    "tiling a grid that is not a multiple of the tile size gives smaller last tiles that assemble "
    "back",
    "[dem]") {
  const DemGrid g = countingGrid(5, 3);
  auto tiles = tileDem(g, 2);
  REQUIRE(tiles.size() == 6);
  CHECK(tiles[2].col0 == 4);
  CHECK(tiles[2].cols == 1);
  CHECK(tiles[2].rows == 2);
  CHECK(tiles[5].col0 == 4);
  CHECK(tiles[5].row0 == 2);
  CHECK(tiles[5].cols == 1);
  CHECK(tiles[5].rows == 1);
  CHECK(tiles[5].bytes.size() == 4);
  std::reverse(tiles.begin(), tiles.end());  // any order
  const auto back = assembleDem(headerOf(g), tiles);
  REQUIRE(back.ok());
  CHECK(sameGrid(*back, g));
}

TEST_CASE("tiling with the default 256 cells splits a 300-column grid in two", "[dem]") {
  const DemGrid g = countingGrid(300, 10);
  const auto tiles = tileDem(g);
  REQUIRE(tiles.size() == 2);
  CHECK(tiles[0].cols == 256);
  CHECK(tiles[1].col0 == 256);
  CHECK(tiles[1].cols == 44);
  CHECK(tiles[1].rows == 10);
  const auto back = assembleDem(headerOf(g), tiles);
  REQUIRE(back.ok());
  CHECK(sameGrid(*back, g));
}

TEST_CASE("tiling with zero tile cells makes one tile per cell", "[dem]") {
  const DemGrid g = countingGrid(3, 2);
  const auto tiles = tileDem(g, 0);
  CHECK(tiles.size() == 6);
  const auto back = assembleDem(headerOf(g), tiles);
  REQUIRE(back.ok());
  CHECK(sameGrid(*back, g));
}

TEST_CASE("assembly rejects a header outside the limits", "[dem]") {
  DemGrid h = headerOf(countingGrid(4, 4));
  h.cell_m = 0;
  CHECK(assembleError(h, tileDem(countingGrid(4, 4))) ==
        "dem header.cell_m: must be a finite number > 0, not 0");
}

TEST_CASE("assembly rejects an empty tile", "[dem]") {
  const DemGrid g = countingGrid(4, 4);
  auto tiles = tileDem(g, 2);
  tiles.push_back(DemTile{1, 1, 0, 3, ""});
  CHECK(assembleError(headerOf(g), tiles) == "dem tile (1, 1): is empty (0 x 3 cells)");
}

TEST_CASE("assembly rejects a tile that does not fit the grid", "[dem]") {
  const DemGrid g = countingGrid(4, 4);
  auto tiles = tileDem(g, 2);
  tiles[3].rows = 3;
  tiles[3].bytes.resize(2 * 3 * 4);
  CHECK(assembleError(headerOf(g), tiles) ==
        "dem tile (2, 2): 2 x 3 cells do not fit the 4 x 4 grid");
}

TEST_CASE("assembly rejects a tile whose position would overflow", "[dem]") {
  const DemGrid g = countingGrid(4, 4);
  auto tiles = tileDem(g, 2);
  tiles[0].col0 = std::numeric_limits<std::size_t>::max();
  CHECK(assembleError(headerOf(g), tiles) ==
        "dem tile (18446744073709551615, 0): 2 x 2 cells do not fit the 4 x 4 grid");
}

TEST_CASE("assembly rejects a tile of the wrong byte size", "[dem]") {
  const DemGrid g = countingGrid(4, 4);
  auto tiles = tileDem(g, 2);
  tiles[1].bytes.pop_back();
  CHECK(assembleError(headerOf(g), tiles) ==
        "dem tile (2, 0): 15 bytes, expected 16 (2 x 2 float32)");
}

TEST_CASE("assembly rejects overlapping tiles", "[dem]") {
  const DemGrid g = countingGrid(4, 4);
  auto tiles = tileDem(g, 2);
  tiles.push_back(DemTile{1, 1, 1, 1, std::string(4, '\0')});
  CHECK(assembleError(headerOf(g), tiles) ==
        "dem tile (1, 1): overlaps an earlier tile at cell (1, 1)");
}

TEST_CASE("assembly rejects a tile holding an infinite height", "[dem]") {
  const DemGrid g = countingGrid(4, 4);
  auto tiles = tileDem(g, 2);
  tiles[2].bytes.replace(4, 4, std::string("\x00\x00\x80\x7f", 4));  // +inf at (1, 2)
  CHECK(assembleError(headerOf(g), tiles) ==
        "dem tile (0, 2): cell (1, 2) holds an infinite height");
}

TEST_CASE("assembly rejects tiles that leave cells uncovered", "[dem]") {
  const DemGrid g = countingGrid(4, 4);
  auto tiles = tileDem(g, 2);
  tiles.erase(tiles.begin() + 1);
  CHECK(assembleError(headerOf(g), tiles) ==
        "dem tiles: cell (2, 0) is covered by no tile (12 of 16 cells covered)");
}

TEST_CASE("assembly survives random tile geometry and bytes", "[dem]") {
  const DemGrid g = countingGrid(6, 5);
  std::mt19937 rng(7);
  std::uniform_int_distribution<std::size_t> small(0, 7);
  for (int trial = 0; trial < 300; ++trial) {
    std::vector<DemTile> tiles = tileDem(g, 1 + small(rng) % 4);
    for (DemTile& t : tiles) {
      switch (small(rng)) {
        case 0:
          t.col0 = small(rng);
          break;
        case 1:
          t.rows = small(rng);
          break;
        case 2:
          t.bytes.resize(small(rng) * 4);
          break;
        case 3:
          if (!t.bytes.empty()) t.bytes[0] = static_cast<char>(rng());
          break;
        default:
          break;
      }
    }
    const auto r = assembleDem(headerOf(g), tiles);
    if (r.ok()) {
      CHECK(r->heights_m.size() == 30);
    } else {
      CHECK(r.error().code == ErrorCode::kCorrupt);
    }
  }
}
