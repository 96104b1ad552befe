#include "ta/storage/dem.hpp"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <random>
#include <string>
#include <vector>

#include "support/dem_grids.hpp"
#include "ta/core/dem_grid.hpp"
#include "ta/formats/esri_grid.hpp"

namespace {

using ta::DemGrid;
using ta::ErrorCode;
using ta::formats::parseEsriAscii;
using ta::formats::writeEsriAscii;
using ta::storage::assembleDem;
using ta::storage::DemTile;
using ta::storage::sampleDem;
using ta::storage::tileDem;
using ta::test::countingGrid;
using ta::test::sameGrid;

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

DemGrid headerOf(const DemGrid& g) {
  DemGrid h = g;
  h.heights_m.clear();
  return h;
}

std::string assembleError(const DemGrid& header, const std::vector<DemTile>& tiles) {
  const auto r = assembleDem(header, tiles);
  REQUIRE_FALSE(r.ok());
  REQUIRE(r.error().code == ErrorCode::kCorrupt);
  return r.error().message();
}

}  // namespace

// ---- sampling -------------------------------------------------------------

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
