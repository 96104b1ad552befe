#include "ta/core/dem_grid.hpp"

#include <cassert>
#include <charconv>
#include <cmath>

namespace ta {
namespace {

// A double in messages, in the shortest form that reads back as itself (the
// form the grid's writers use).
std::string formatG(double v) {
  char buf[40];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof(buf), v);
  (void)ec;  // 40 bytes always hold a double
  return std::string(buf, ptr);
}

std::string cellName(std::size_t col, std::size_t row) {
  return "(" + std::to_string(col) + ", " + std::to_string(row) + ")";
}

}  // namespace

float DemGrid::at(std::size_t col, std::size_t row) const {
  assert(col < ncols && row < nrows && heights_m.size() == ncols * nrows);
  return heights_m[row * ncols + col];
}

std::optional<std::string> demCountsProblem(std::size_t ncols, std::size_t nrows) {
  if (ncols > kMaxDemCells / nrows) {
    return "ncols x nrows = " + std::to_string(ncols) + " x " + std::to_string(nrows) +
           " cells is over the limit of 2^28 = " + std::to_string(kMaxDemCells);
  }
  return std::nullopt;
}

std::optional<std::string> demCellProblem(double cell_m) {
  if (!std::isfinite(cell_m) || cell_m <= 0)
    return "must be a finite number > 0, not " + formatG(cell_m);
  if (cell_m < kMinDemCellM)
    return formatG(cell_m) + " m is below the minimum of " + formatG(kMinDemCellM) + " m";
  return std::nullopt;
}

std::optional<std::string> demAxisProblem(char axis, double origin_m, std::size_t count,
                                          double cell_m) {
  if (!std::isfinite(origin_m)) return std::string("must be finite, not ") + formatG(origin_m);
  const double end_m = origin_m + static_cast<double>(count) * cell_m;
  if (origin_m < -kMaxDemCoordM || end_m > kMaxDemCoordM) {
    return std::string("the grid spans ") + axis + " in [" + formatG(origin_m) + ", " +
           formatG(end_m) + "] m, beyond the +-" + formatG(kMaxDemCoordM) + " m limit";
  }
  return std::nullopt;
}

Status validateDemHeader(const DemGrid& grid, const std::string& where) {
  if (grid.ncols == 0) return Error::invalid(where + ".ncols", "must be at least 1");
  if (grid.nrows == 0) return Error::invalid(where + ".nrows", "must be at least 1");
  if (auto p = demCountsProblem(grid.ncols, grid.nrows)) return Error::tooLarge(where, *p);
  if (auto p = demCellProblem(grid.cell_m)) return Error::invalid(where + ".cell_m", *p);
  if (auto p = demAxisProblem('x', grid.x0_m, grid.ncols, grid.cell_m))
    return Error::invalid(where + ".x0_m", *p);
  if (auto p = demAxisProblem('y', grid.y0_m, grid.nrows, grid.cell_m))
    return Error::invalid(where + ".y0_m", *p);
  return {};
}

Status validateDemGrid(const DemGrid& grid, const std::string& where) {
  TA_RETURN_IF_ERROR(validateDemHeader(grid, where));
  const std::size_t cells = grid.ncols * grid.nrows;
  if (grid.heights_m.size() != cells) {
    return Error::invalid(where + ".heights_m",
                          "holds " + std::to_string(grid.heights_m.size()) +
                              " values, ncols x nrows = " + std::to_string(cells));
  }
  for (std::size_t i = 0; i < cells; ++i) {
    if (std::isinf(grid.heights_m[i])) {
      return Error::invalid(
          where + ".heights_m",
          "cell " + cellName(i % grid.ncols, i / grid.ncols) + " is infinite (nodata is NaN)");
    }
  }
  return {};
}

}  // namespace ta
