#pragma once
// DEM grids for the tests of the grid itself (core), its ESRI text (formats)
// and its tiles (storage): one made-up grid and one exact comparison.

#include <cmath>
#include <cstddef>
#include <cstring>
#include <limits>

#include "ta/core/dem_grid.hpp"

namespace ta::test {

// A grid of distinct heights 100 + 10 row + col, every seventh cell nodata,
// with an origin and cell size that are not round in binary.
inline DemGrid countingGrid(std::size_t ncols, std::size_t nrows) {
  DemGrid g;
  g.x0_m = -3.5;
  g.y0_m = 7.25;
  g.cell_m = 0.25;
  g.ncols = ncols;
  g.nrows = nrows;
  for (std::size_t r = 0; r < nrows; ++r) {
    for (std::size_t c = 0; c < ncols; ++c) {
      g.heights_m.push_back((r * ncols + c) % 7 == 3 ? std::numeric_limits<float>::quiet_NaN()
                                                     : static_cast<float>(100 + 10 * r + c));
    }
  }
  return g;
}

// Same header fields and the same heights bit for bit (any NaN matching any NaN).
inline bool sameGrid(const DemGrid& a, const DemGrid& b) {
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

}  // namespace ta::test
