// The coarse DEM: bilinear sampling and tiles.

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>

#include "ta/storage/dem.hpp"

namespace ta::storage {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();

std::string cellName(std::size_t col, std::size_t row) {
  return "(" + std::to_string(col) + ", " + std::to_string(row) + ")";
}

// ---- tile bytes ----------------------------------------------------------

void appendFloat32Le(std::string& out, float v) {
  std::uint32_t bits = 0x7fc00000u;  // one NaN pattern, so equal grids give equal blobs
  if (!std::isnan(v)) std::memcpy(&bits, &v, sizeof bits);
  const char b[4] = {static_cast<char>(bits & 0xffu), static_cast<char>((bits >> 8) & 0xffu),
                     static_cast<char>((bits >> 16) & 0xffu),
                     static_cast<char>((bits >> 24) & 0xffu)};
  out.append(b, 4);
}

float readFloat32Le(const char* p) {
  const auto u = [p](int i) {
    return static_cast<std::uint32_t>(static_cast<unsigned char>(p[i]));
  };
  const std::uint32_t bits = u(0) | (u(1) << 8) | (u(2) << 16) | (u(3) << 24);
  float v = 0;
  std::memcpy(&v, &bits, sizeof v);
  return v;
}

}  // namespace

std::optional<double> sampleDem(const DemGrid& grid, double x_m, double y_m) {
  const std::size_t nc = grid.ncols, nr = grid.nrows;
  if (nc == 0 || nr == 0 || grid.heights_m.size() != nc * nr) return std::nullopt;
  if (!std::isfinite(x_m) || !std::isfinite(y_m)) return std::nullopt;
  // Offsets from the origin first: at kilometres from W's origin the
  // subtraction is exact where x_m / cell_m would not be.
  const double gx = (x_m - grid.x0_m) / grid.cell_m;  // in cells from the west edge
  const double gy = (y_m - grid.y0_m) / grid.cell_m;  // in cells from the south edge
  if (!(gx >= 0 && gy >= 0 && gx <= static_cast<double>(nc) && gy <= static_cast<double>(nr)))
    return std::nullopt;

  // Centre coordinates: cell c's centre is at u = c.
  const double u = std::clamp(gx - 0.5, 0.0, static_cast<double>(nc - 1));
  const double v = std::clamp(gy - 0.5, 0.0, static_cast<double>(nr - 1));
  const std::size_t c0 = std::min(static_cast<std::size_t>(u), nc >= 2 ? nc - 2 : 0);
  const std::size_t r0 = std::min(static_cast<std::size_t>(v), nr >= 2 ? nr - 2 : 0);
  const double s = u - static_cast<double>(c0);  // in [0, 1]; 0 for one column
  const double t = v - static_cast<double>(r0);
  double sum = 0;
  bool complete = true;
  const auto add = [&](std::size_t c, std::size_t r, double w) {
    if (w == 0) return;  // not needed (and maybe past the grid's last column or row)
    const float h = grid.heights_m[r * nc + c];
    if (std::isnan(h)) {
      complete = false;
    } else {
      sum += w * h;
    }
  };
  add(c0, r0, (1 - s) * (1 - t));
  add(c0 + 1, r0, s * (1 - t));
  add(c0, r0 + 1, (1 - s) * t);
  add(c0 + 1, r0 + 1, s * t);
  if (complete) return sum;

  const std::size_t col = std::min(static_cast<std::size_t>(gx), nc - 1);
  const std::size_t row = std::min(static_cast<std::size_t>(gy), nr - 1);
  const float nearest = grid.heights_m[row * nc + col];
  if (std::isnan(nearest)) return std::nullopt;
  return static_cast<double>(nearest);
}

std::vector<DemTile> tileDem(const DemGrid& grid, std::size_t tile_cells) {
  assert(grid.heights_m.size() == grid.ncols * grid.nrows);
  tile_cells = std::max<std::size_t>(tile_cells, 1);
  std::vector<DemTile> tiles;
  for (std::size_t row0 = 0; row0 < grid.nrows; row0 += tile_cells) {
    for (std::size_t col0 = 0; col0 < grid.ncols; col0 += tile_cells) {
      DemTile tile;
      tile.col0 = col0;
      tile.row0 = row0;
      tile.cols = std::min(tile_cells, grid.ncols - col0);
      tile.rows = std::min(tile_cells, grid.nrows - row0);
      tile.bytes.reserve(tile.cols * tile.rows * 4);
      for (std::size_t r = row0; r < row0 + tile.rows; ++r) {
        for (std::size_t c = col0; c < col0 + tile.cols; ++c)
          appendFloat32Le(tile.bytes, grid.heights_m[r * grid.ncols + c]);
      }
      tiles.push_back(std::move(tile));
    }
  }
  return tiles;
}

Result<DemGrid> assembleDem(DemGrid header, const std::vector<DemTile>& tiles) {
  header.heights_m.clear();
  if (Status s = validateDemHeader(header, "dem header"); !s.ok()) {
    Error e = std::move(s).takeError();
    e.code = ErrorCode::kCorrupt;
    return e;
  }
  const std::size_t nc = header.ncols, nr = header.nrows;
  const std::size_t cells = nc * nr;
  std::vector<bool> covered(cells, false);
  header.heights_m.assign(cells, kNaN);
  std::size_t covered_count = 0;
  for (const DemTile& tile : tiles) {
    const std::string where = "dem tile " + cellName(tile.col0, tile.row0);
    const std::string size = std::to_string(tile.cols) + " x " + std::to_string(tile.rows);
    if (tile.cols == 0 || tile.rows == 0)
      return Error::corrupt(where, "is empty (" + size + " cells)");
    if (tile.col0 >= nc || tile.cols > nc - tile.col0 || tile.row0 >= nr ||
        tile.rows > nr - tile.row0) {
      return Error::corrupt(where, size + " cells do not fit the " + std::to_string(nc) + " x " +
                                       std::to_string(nr) + " grid");
    }
    const std::size_t expected = tile.cols * tile.rows * 4;
    if (tile.bytes.size() != expected) {
      return Error::corrupt(where, std::to_string(tile.bytes.size()) + " bytes, expected " +
                                       std::to_string(expected) + " (" + size + " float32)");
    }
    const char* p = tile.bytes.data();
    for (std::size_t r = tile.row0; r < tile.row0 + tile.rows; ++r) {
      for (std::size_t c = tile.col0; c < tile.col0 + tile.cols; ++c, p += 4) {
        const std::size_t i = r * nc + c;
        if (covered[i])
          return Error::corrupt(where, "overlaps an earlier tile at cell " + cellName(c, r));
        covered[i] = true;
        const float h = readFloat32Le(p);
        if (std::isinf(h))
          return Error::corrupt(where, "cell " + cellName(c, r) + " holds an infinite height");
        header.heights_m[i] = h;
      }
    }
    covered_count += tile.cols * tile.rows;
  }
  if (covered_count != cells) {
    const std::size_t i = static_cast<std::size_t>(
        std::find(covered.begin(), covered.end(), false) - covered.begin());
    return Error::corrupt("dem tiles", "cell " + cellName(i % nc, i / nc) +
                                           " is covered by no tile (" +
                                           std::to_string(covered_count) + " of " +
                                           std::to_string(cells) + " cells covered)");
  }
  return header;
}

}  // namespace ta::storage
