// Rasterizing a mesh's floor and ceiling (height_grid.hpp).
#include "ta/traverse/height_grid.hpp"

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>

#include "ta/terrain/cell_rule.hpp"

namespace ta::traverse {

std::size_t HeightGrid::seenCount() const {
  std::size_t n = 0;
  for (std::size_t i = 0; i < floor_z_m.size(); ++i) n += seen(i) ? 1 : 0;
  return n;
}

namespace {

// Calls visit(index, z_m, triangle) for every cell centre of `window` that a
// triangle's xy projection contains, with the triangle's height there.
template <typename Visit>
void forEachCentre(const GridWindow& window, const std::vector<Eigen::Vector3d>& v_w,
                   const std::vector<Triangle>& triangles, Visit&& visit) {
  const double cell = window.cell_m;
  for (std::size_t t = 0; t < triangles.size(); ++t) {
    const Eigen::Vector3d& a = v_w[triangles[t][0]];
    const Eigen::Vector3d& b = v_w[triangles[t][1]];
    const Eigen::Vector3d& c = v_w[triangles[t][2]];
    const double lo_x = std::min({a.x(), b.x(), c.x()}), hi_x = std::max({a.x(), b.x(), c.x()});
    const double lo_y = std::min({a.y(), b.y(), c.y()}), hi_y = std::max({a.y(), b.y(), c.y()});
    // Centres (k + 0.5) cell within [lo, hi].
    const auto first = [&](double lo, std::int64_t origin) {
      return std::max<std::int64_t>(0,
                                    static_cast<std::int64_t>(std::ceil(lo / cell - 0.5)) - origin);
    };
    const auto last = [&](double hi, std::int64_t origin, std::int64_t count) {
      return std::min<std::int64_t>(
          count - 1, static_cast<std::int64_t>(std::floor(hi / cell - 0.5)) - origin);
    };
    const std::int64_t c0 = first(lo_x, window.col0), c1 = last(hi_x, window.col0, window.cols);
    const std::int64_t r0 = first(lo_y, window.row0), r1 = last(hi_y, window.row0, window.rows);
    for (std::int64_t r = r0; r <= r1; ++r) {
      const double y = window.centreYM(r);
      for (std::int64_t col = c0; col <= c1; ++col) {
        const double x = window.centreXM(col);
        const auto uv = terrain::coversXy(a, b, c, x, y);
        if (!uv) continue;
        const double z = a.z() + (*uv)[0] * (b.z() - a.z()) + (*uv)[1] * (c.z() - a.z());
        visit(window.index(col, r), z, a, b, c);
      }
    }
  }
}

}  // namespace

Result<HeightGrid> rasterizeHeights(const Mesh& mesh_s, const Pose& T_WS, double cell_m) {
  if (!(cell_m >= 0.01 && cell_m <= 10))
    return Error::invalid("cell_m", "must be within [0.01, 10] m, not " + std::to_string(cell_m));
  std::vector<Eigen::Vector3d> v_w;
  v_w.reserve(mesh_s.vertices_s.size());
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(std::numeric_limits<double>::infinity());
  Eigen::Vector3d hi = -lo;
  for (const Eigen::Vector3f& p : mesh_s.vertices_s) {
    if (!p.allFinite()) return Error::invalid("mesh", "a vertex is not finite");
    v_w.push_back(T_WS.apply(p.cast<double>()));
  }
  for (const Triangle& t : mesh_s.triangles) {
    for (const std::uint32_t i : t) {
      if (i >= v_w.size()) return Error::invalid("mesh", "a triangle indexes past the vertices");
      lo = lo.cwiseMin(v_w[i]);
      hi = hi.cwiseMax(v_w[i]);
    }
  }
  HeightGrid grid;
  grid.window = GridWindow::covering(lo.x(), lo.y(), hi.x(), hi.y(), cell_m);
  grid.window.cell_m = cell_m;
  if (static_cast<double>(grid.window.cols) * static_cast<double>(grid.window.rows) >
      static_cast<double>(kMaxHeightGridCells))
    return Error::tooLarge(
        "mesh", "its xy box needs more than 2^28 cells of " + std::to_string(cell_m) + " m");
  const std::size_t n = grid.window.cellCount();
  const float nan = std::numeric_limits<float>::quiet_NaN();
  const float inf = std::numeric_limits<float>::infinity();
  std::vector<double> floor_z(n, std::numeric_limits<double>::infinity());
  std::vector<double> ceiling_z(n, std::numeric_limits<double>::infinity());
  // Edge sums in whole micrometres: integer addition does not depend on the
  // order of the triangles, as a double sum would.
  std::vector<std::int64_t> edge_um(n, 0), edges(n, 0);
  forEachCentre(grid.window, v_w, mesh_s.triangles,
                [&](std::size_t i, double z, const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                    const Eigen::Vector3d& c) {
                  floor_z[i] = std::min(floor_z[i], z);
                  edge_um[i] += std::llround((b - a).norm() * 1e6) +
                                std::llround((c - b).norm() * 1e6) +
                                std::llround((a - c).norm() * 1e6);
                  edges[i] += 3;
                });
  forEachCentre(grid.window, v_w, mesh_s.triangles,
                [&](std::size_t i, double z, const Eigen::Vector3d&, const Eigen::Vector3d&,
                    const Eigen::Vector3d&) {
                  if (z > floor_z[i] + kCeilingGapM) ceiling_z[i] = std::min(ceiling_z[i], z);
                });
  grid.floor_z_m.assign(n, nan);
  grid.ceiling_z_m.assign(n, nan);
  grid.centre_edge_m.assign(n, inf);
  for (std::size_t i = 0; i < n; ++i) {
    if (edges[i] == 0) continue;
    grid.floor_z_m[i] = static_cast<float>(floor_z[i]);
    grid.ceiling_z_m[i] = std::isinf(ceiling_z[i]) ? inf : static_cast<float>(ceiling_z[i]);
    grid.centre_edge_m[i] =
        static_cast<float>(static_cast<double>(edge_um[i]) * 1e-6 / static_cast<double>(edges[i]));
  }
  return grid;
}

}  // namespace ta::traverse
