#pragma once
// The lattice every traversability grid lives on: square cells of cell_m in
// the site frame W, cell (i, j) covering [i cell_m, (i + 1) cell_m) x
// [j cell_m, (j + 1) cell_m), its centre at ((i + 0.5) cell_m, (j + 0.5) cell_m).
// A GridWindow is a rectangle of that lattice; windows of the same cell_m
// line up cell for cell, so per-submap grids merge without resampling.
//
//   y (north)
//   ^   row rows-1  (global row row0 + rows - 1)
//   |   ...
//   |   row 0: global row row0; cells col0 .. col0 + cols - 1
//   +---------------------------------------> x (east); index = row * cols + col

#include <Eigen/Core>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <optional>

namespace ta::traverse {

// The height grids' and the planner's cell (issue: "at 0.1 m"; the route grid
// at most radius_m / 2, which RoverProfile's lower bound on radius_m keeps).
inline constexpr double kCellM = 0.1;

struct GridWindow {
  double cell_m = kCellM;
  std::int64_t col0 = 0, row0 = 0;  // global index of the south-west cell
  std::int64_t cols = 0, rows = 0;

  std::size_t cellCount() const { return static_cast<std::size_t>(cols * rows); }
  std::size_t index(std::int64_t col, std::int64_t row) const {
    return static_cast<std::size_t>(row * cols + col);
  }
  double centreXM(std::int64_t col) const {
    return (static_cast<double>(col0 + col) + 0.5) * cell_m;
  }
  double centreYM(std::int64_t row) const {
    return (static_cast<double>(row0 + row) + 0.5) * cell_m;
  }
  double minXM() const { return static_cast<double>(col0) * cell_m; }
  double minYM() const { return static_cast<double>(row0) * cell_m; }
  double maxXM() const { return static_cast<double>(col0 + cols) * cell_m; }
  double maxYM() const { return static_cast<double>(row0 + rows) * cell_m; }
  double areaM2() const { return static_cast<double>(cols * rows) * cell_m * cell_m; }

  // The (col, row) within this window of the cell holding (x, y), or nullopt
  // outside it.
  std::optional<Eigen::Vector2i> cellOf(double x_m, double y_m) const {
    const double c = std::floor(x_m / cell_m) - static_cast<double>(col0);
    const double r = std::floor(y_m / cell_m) - static_cast<double>(row0);
    if (!(c >= 0 && r >= 0 && c < static_cast<double>(cols) && r < static_cast<double>(rows)))
      return std::nullopt;
    return Eigen::Vector2i(static_cast<int>(c), static_cast<int>(r));
  }

  // The smallest window of cells that holds every point of [min_x, max_x] x
  // [min_y, max_y] (an empty box gives a 0 x 0 window). Precondition: the box
  // is finite and within the site's bounds (kMaxSiteCoordM).
  static GridWindow covering(double min_x_m, double min_y_m, double max_x_m, double max_y_m,
                             double cell_m = kCellM) {
    GridWindow w;
    w.cell_m = cell_m;
    if (!(max_x_m >= min_x_m && max_y_m >= min_y_m)) return w;
    w.col0 = static_cast<std::int64_t>(std::floor(min_x_m / cell_m));
    w.row0 = static_cast<std::int64_t>(std::floor(min_y_m / cell_m));
    w.cols = static_cast<std::int64_t>(std::floor(max_x_m / cell_m)) - w.col0 + 1;
    w.rows = static_cast<std::int64_t>(std::floor(max_y_m / cell_m)) - w.row0 + 1;
    return w;
  }
};

}  // namespace ta::traverse
