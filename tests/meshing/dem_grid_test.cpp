#include "ta/core/dem_grid.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <string>

#include "support/dem_grids.hpp"

namespace {

using ta::DemGrid;
using ta::ErrorCode;
using ta::validateDemGrid;
using ta::test::countingGrid;

std::string validateError(const DemGrid& g, ErrorCode code = ErrorCode::kInvalid) {
  const auto s = validateDemGrid(g);
  REQUIRE_FALSE(s.ok());
  REQUIRE(s.error().code == code);
  return s.error().message();
}

}  // namespace

TEST_CASE("validateDemGrid accepts a grid with nodata", "[dem_grid]") {
  CHECK(validateDemGrid(countingGrid(5, 4)).ok());
}

TEST_CASE("validateDemGrid names the field under the given prefix", "[dem_grid]") {
  DemGrid g = countingGrid(2, 2);
  g.cell_m = 0;
  const auto s = validateDemGrid(g, "site.dem");
  REQUIRE_FALSE(s.ok());
  CHECK(s.error().where == "site.dem.cell_m");
}

TEST_CASE("validateDemGrid rejects a grid without columns", "[dem_grid]") {
  DemGrid g;
  g.nrows = 1;
  CHECK(validateError(g) == "dem.ncols: must be at least 1");
}

TEST_CASE("validateDemGrid rejects a grid without rows", "[dem_grid]") {
  DemGrid g;
  g.ncols = 1;
  CHECK(validateError(g) == "dem.nrows: must be at least 1");
}

TEST_CASE("validateDemGrid rejects more cells than the limit as too large", "[dem_grid]") {
  DemGrid g;
  g.ncols = std::size_t{1} << 15;
  g.nrows = std::size_t{1} << 14;
  CHECK(validateError(g, ErrorCode::kTooLarge) ==
        "dem: ncols x nrows = 32768 x 16384 cells is over the limit of 2^28 = 268435456");
}

TEST_CASE("validateDemGrid rejects a non-finite cell size", "[dem_grid]") {
  DemGrid g = countingGrid(2, 2);
  g.cell_m = std::nan("");
  CHECK(validateError(g) == "dem.cell_m: must be a finite number > 0, not nan");
}

TEST_CASE("validateDemGrid rejects a cell size below the minimum", "[dem_grid]") {
  DemGrid g = countingGrid(2, 2);
  g.cell_m = 5e-5;
  CHECK(validateError(g) == "dem.cell_m: 5e-05 m is below the minimum of 1e-04 m");
}

TEST_CASE("validateDemGrid rejects a non-finite origin", "[dem_grid]") {
  DemGrid g = countingGrid(2, 2);
  g.x0_m = -std::numeric_limits<double>::infinity();
  CHECK(validateError(g) == "dem.x0_m: must be finite, not -inf");
}

TEST_CASE("validateDemGrid rejects a grid reaching beyond the coordinate limit", "[dem_grid]") {
  DemGrid g = countingGrid(2, 2);
  g.cell_m = 6e6;
  g.x0_m = 0;
  g.y0_m = -1e7;
  CHECK(validateError(g) ==
        "dem.x0_m: the grid spans x in [0, 1.2e+07] m, beyond the +-1e+07 m limit");
}

TEST_CASE("validateDemGrid rejects heights of the wrong count", "[dem_grid]") {
  DemGrid g = countingGrid(3, 2);
  g.heights_m.pop_back();
  CHECK(validateError(g) == "dem.heights_m: holds 5 values, ncols x nrows = 6");
}

TEST_CASE("validateDemGrid rejects an infinite height", "[dem_grid]") {
  DemGrid g = countingGrid(3, 2);
  g.heights_m[4] = std::numeric_limits<float>::infinity();
  CHECK(validateError(g) == "dem.heights_m: cell (1, 1) is infinite (nodata is NaN)");
}
