// The point set's degeneracies in angular space: points too close to tell
// apart (merged into the first) and sets that are a line (no surface).

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <utility>
#include <vector>

#include "triangulate_steps.hpp"

namespace ta::meshing::detail {
namespace {

// Square cells of side tol_rad over angular space, every point filed under
// its cell's key, sorted: a point's neighbours within tol_rad lie in its
// cell's 3 x 3 block, found by binary search.
class DuplicateCells {
 public:
  DuplicateCells(const AngularPoints& pts, double tol_rad) : tol_rad_(tol_rad) {
    const std::size_t n = pts.size();
    cells_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      cells_[i] = {keyOf(cellOf(pts.azimuth_rad[i]), cellOf(pts.elevation_rad[i])),
                   static_cast<std::uint32_t>(i)};
    }
    std::sort(cells_.begin(), cells_.end());
  }

  // Whether a point j with kept[j] lies closer than tol_rad to (az, el).
  bool nearKept(const AngularPoints& pts, const std::vector<char>& kept, double az,
                double el) const {
    const double tol2 = tol_rad_ * tol_rad_;
    const std::int64_t cx = cellOf(az), cy = cellOf(el);
    for (std::int64_t dx = -1; dx <= 1; ++dx) {
      for (std::int64_t dy = -1; dy <= 1; ++dy) {
        const std::uint64_t key = keyOf(cx + dx, cy + dy);
        auto it =
            std::lower_bound(cells_.begin(), cells_.end(), std::make_pair(key, std::uint32_t{0}));
        for (; it != cells_.end() && it->first == key; ++it) {
          const std::uint32_t j = it->second;
          if (!kept[j]) continue;  // only earlier points are kept so far
          const double ex = pts.azimuth_rad[j] - az, ey = pts.elevation_rad[j] - el;
          if (ex * ex + ey * ey < tol2) return true;
        }
      }
    }
    return false;
  }

 private:
  std::int64_t cellOf(double v) const {
    return static_cast<std::int64_t>(std::floor(v / tol_rad_));
  }
  static std::uint64_t keyOf(std::int64_t cx, std::int64_t cy) {
    return (static_cast<std::uint64_t>(cx) << 32) ^ (static_cast<std::uint64_t>(cy) & 0xFFFFFFFFu);
  }

  double tol_rad_;
  std::vector<std::pair<std::uint64_t, std::uint32_t>> cells_;
};

// Keeps the points with kept[i], in order; returns how many were removed.
std::size_t keepOnly(AngularPoints& pts, const std::vector<char>& kept) {
  const std::size_t n = pts.size();
  std::size_t out = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!kept[i]) continue;
    pts.source[out] = pts.source[i];
    pts.azimuth_rad[out] = pts.azimuth_rad[i];
    pts.elevation_rad[out] = pts.elevation_rad[i];
    ++out;
  }
  pts.source.resize(out);
  pts.azimuth_rad.resize(out);
  pts.elevation_rad.resize(out);
  return n - out;
}

}  // namespace

bool nearlyCollinear(const AngularPoints& pts, double tol_rad) {
  const double x0 = pts.azimuth_rad[0], y0 = pts.elevation_rad[0];
  std::size_t far = 0;
  double far2 = 0;
  for (std::size_t i = 1; i < pts.size(); ++i) {
    const double dx = pts.azimuth_rad[i] - x0, dy = pts.elevation_rad[i] - y0;
    const double d2 = dx * dx + dy * dy;
    if (d2 > far2) {
      far2 = d2;
      far = i;
    }
  }
  if (far2 <= tol_rad * tol_rad) return true;
  const double ux = pts.azimuth_rad[far] - x0, uy = pts.elevation_rad[far] - y0;
  const double len = std::sqrt(far2);
  for (std::size_t i = 1; i < pts.size(); ++i) {
    const double dx = pts.azimuth_rad[i] - x0, dy = pts.elevation_rad[i] - y0;
    if (std::abs(ux * dy - uy * dx) > tol_rad * len) return false;
  }
  return true;
}

std::size_t mergeDuplicates(AngularPoints& pts, double tol_rad) {
  const std::size_t n = pts.size();
  const DuplicateCells cells(pts, tol_rad);
  std::vector<char> kept(n, 0);
  for (std::size_t i = 0; i < n; ++i) {
    const double el = pts.elevation_rad[i];
    bool duplicate = false;
    // Across +-pi too: the point's translates by the period, where they
    // come within tol_rad of the seam.
    for (const double wrap : {0.0, 2 * kPi, -2 * kPi}) {
      const double az = pts.azimuth_rad[i] + wrap;
      if (wrap != 0 && (az - tol_rad > kPi || az + tol_rad < -kPi)) continue;
      duplicate = cells.nearKept(pts, kept, az, el);
      if (duplicate) break;
    }
    kept[i] = duplicate ? 0 : 1;
  }
  return keepOnly(pts, kept);
}

}  // namespace ta::meshing::detail
