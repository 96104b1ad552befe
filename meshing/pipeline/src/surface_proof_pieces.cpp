// The geometry of the surface proof's pieces (surface_proof_pieces.hpp).
#include "surface_proof_pieces.hpp"

#include <algorithm>
#include <ranges>

namespace ta::meshing::surface_index {

double polygonArea(const std::vector<Vec3>& poly) {
  Vec3 sum = Vec3::Zero();
  for (std::size_t k = 1; k + 1 < poly.size(); ++k) {
    sum += (poly[k] - poly[0]).cross(poly[k + 1] - poly[0]);
  }
  return 0.5 * sum.norm();
}

double pieceRadius(const std::array<Vec3, 3>& p) {
  const double a = (p[1] - p[2]).norm(), b = (p[2] - p[0]).norm(), c = (p[0] - p[1]).norm();
  const double longest = std::max({a, b, c});
  const double twice_area = (p[1] - p[0]).cross(p[2] - p[0]).norm();
  if (!(twice_area > 0)) return longest;
  return std::min(longest, a * b * c / (2 * twice_area));
}

double polygonRadius(const std::vector<Vec3>& poly) {
  Vec3 mean = Vec3::Zero();
  for (const Vec3& p : poly) mean += p;
  mean /= static_cast<double>(poly.size());
  double r = 0, diameter = 0;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    r = std::max(r, (poly[i] - mean).norm());
    for (std::size_t j = i + 1; j < poly.size(); ++j)
      diameter = std::max(diameter, (poly[i] - poly[j]).norm());
  }
  return std::min(2 * r, diameter);
}

double againstSet(const TriangleSet& set, const Vec3* points, std::size_t n,
                  std::vector<double>& nearest) {
  nearest.assign(n, kInf);
  return againstSetFrom(set, points, n, nearest, kInf);
}

void TriangleSet::buildGrid() const {
  grid_ready_ = true;
  const std::size_t n = size();
  lo_.resize(n);
  hi_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const std::array<Vec3, 3>& c = corners_[i];
    lo_[i] = c[0].cwiseMin(c[1]).cwiseMin(c[2]);
    hi_[i] = c[0].cwiseMax(c[1]).cwiseMax(c[2]);
  }
  Vec3 lo = lo_[0], hi = hi_[0];
  double side = 0;
  for (std::size_t i = 0; i < n; ++i) {
    lo = lo.cwiseMin(lo_[i]);
    hi = hi.cwiseMax(hi_[i]);
    side += (hi_[i] - lo_[i]).maxCoeff();
  }
  // Cells about a triangle's size, at most 8 a triangle.
  cell_ = std::max(side / static_cast<double>(n), 1e-6);
  const Vec3 extent = hi - lo;
  while (extent.allFinite() && std::isfinite(cell_)) {
    double cells = 1;
    for (int a = 0; a < 3; ++a) {
      dims_[static_cast<std::size_t>(a)] =
          std::max<std::int64_t>(1, static_cast<std::int64_t>(std::ceil(extent[a] / cell_)));
      cells *= static_cast<double>(dims_[static_cast<std::size_t>(a)]);
    }
    if (cells <= 8.0 * static_cast<double>(n)) break;
    cell_ *= 1.5;
  }
  if (!extent.allFinite() || !std::isfinite(cell_)) {  // not for finite input: one cell
    cell_ = kInf;
    dims_ = {1, 1, 1};
  }
  origin_ = lo;
  const auto range = [&](std::size_t i, std::array<std::int64_t, 3>& from,
                         std::array<std::int64_t, 3>& to) {
    for (std::size_t a = 0; a < 3; ++a) {
      from[a] = cellIndex(lo_[i][a] - origin_[a], a);
      to[a] = cellIndex(hi_[i][a] - origin_[a], a);
    }
  };
  const auto cellOf = [&](std::int64_t x, std::int64_t y, std::int64_t z) {
    return static_cast<std::size_t>((z * dims_[1] + y) * dims_[0] + x);
  };
  offsets_.assign(static_cast<std::size_t>(dims_[0] * dims_[1] * dims_[2]) + 1, 0);
  std::array<std::int64_t, 3> from{}, to{};
  for (std::size_t i = 0; i < n; ++i) {
    range(i, from, to);
    for (auto z = from[2]; z <= to[2]; ++z)
      for (auto y = from[1]; y <= to[1]; ++y)
        for (auto x = from[0]; x <= to[0]; ++x) ++offsets_[cellOf(x, y, z) + 1];
  }
  for (std::size_t k = 1; k < offsets_.size(); ++k) offsets_[k] += offsets_[k - 1];
  ids_.resize(offsets_.back());
  std::vector<std::uint32_t> fill(offsets_.begin(), offsets_.end() - 1);
  for (std::size_t i = 0; i < n; ++i) {
    range(i, from, to);
    for (auto z = from[2]; z <= to[2]; ++z)
      for (auto y = from[1]; y <= to[1]; ++y)
        for (auto x = from[0]; x <= to[0]; ++x)
          ids_[fill[cellOf(x, y, z)]++] = static_cast<std::uint32_t>(i);
  }
  stamp_.assign(n, 0);
  now_ = 0;
}

const std::vector<std::uint32_t>* TriangleSet::meeting(const Vec3& lo, const Vec3& hi) const {
  found_.clear();
  if (size() == 0) return &found_;
  if (!grid_ready_) buildGrid();
  std::array<std::int64_t, 3> from{}, to{};
  double spanned = 1, cells = 1;
  for (std::size_t a = 0; a < 3; ++a) {
    const double f = std::floor((lo[a] - origin_[a]) / cell_);
    const double t = std::floor((hi[a] - origin_[a]) / cell_);
    if (std::isnan(f) || std::isnan(t)) return nullptr;               // go through all
    if (t < 0 || f >= static_cast<double>(dims_[a])) return &found_;  // apart
    from[a] = cellIndex(lo[a] - origin_[a], a);
    to[a] = cellIndex(hi[a] - origin_[a], a);
    spanned *= static_cast<double>(to[a] - from[a] + 1);
    cells *= static_cast<double>(dims_[a]);
  }
  if (spanned * 4 > cells) return nullptr;
  if (++now_ == 0) {
    std::fill(stamp_.begin(), stamp_.end(), 0);
    now_ = 1;
  }
  for (auto z = from[2]; z <= to[2]; ++z) {
    for (auto y = from[1]; y <= to[1]; ++y) {
      for (auto x = from[0]; x <= to[0]; ++x) {
        const auto k = static_cast<std::size_t>((z * dims_[1] + y) * dims_[0] + x);
        for (auto j = offsets_[k]; j < offsets_[k + 1]; ++j) {
          const std::uint32_t i = ids_[j];
          if (stamp_[i] == now_) continue;
          stamp_[i] = now_;
          // The cells hold a box's whole cell range: test the box itself.
          if ((lo_[i].array() <= hi.array()).all() && (hi_[i].array() >= lo.array()).all())
            found_.push_back(i);
        }
      }
    }
  }
  return &found_;
}

double againstSetFrom(const TriangleSet& set, const Vec3* points, std::size_t n,
                      std::vector<double>& nearest, double fixed) {
  // The points' own sphere: a triangle whose sphere lies farther from it
  // than both `fixed` and every point's nearest so far can lower neither,
  // and is passed over at once. The margin covers the rounding of this
  // test and of each point's own below.
  Vec3 mean = Vec3::Zero();
  for (std::size_t k = 0; k < n; ++k) mean += points[k];
  mean /= static_cast<double>(std::max<std::size_t>(n, 1));
  double spread = 0;
  for (std::size_t k = 0; k < n; ++k) spread = std::max(spread, (points[k] - mean).norm());
  spread += 1e-9;
  double farthest_nearest = n == 0 ? kInf : *std::max_element(nearest.begin(), nearest.end());
  // Over a range of indices: one loop each, inlined.
  const auto each = [&](const auto& indices) {
    for (const std::size_t i : indices) {
      const Vec3& centre = set.centre(i);
      const double radius = set.radius(i);
      const double gap = (mean - centre).norm() - spread - radius;
      if (gap >= fixed && gap >= farthest_nearest) continue;
      const std::array<Vec3, 3>& c = set.corners(i);
      // A point's distance to c is at least its distance to c's sphere:
      // where that cannot lower the point's nearest, and c can no longer
      // lower `fixed`, the exact distance is not needed. The results are
      // those of measuring all.
      double far = 0;
      bool over = false;  // far >= fixed already: c cannot lower it
      bool lowered = false;
      for (std::size_t k = 0; k < n; ++k) {
        const double below = (points[k] - centre).norm() - radius;
        if (!over && below >= fixed) over = true;
        if (over && below >= nearest[k]) continue;
        const double d = pointTriangleDistance(points[k], c[0], c[1], c[2]);
        if (d < nearest[k]) {
          nearest[k] = d;
          lowered = true;
        }
        if (!over) {
          far = std::max(far, d);
          over = far >= fixed;
        }
      }
      if (!over) fixed = std::min(fixed, far);
      if (lowered) farthest_nearest = *std::max_element(nearest.begin(), nearest.end());
    }
  };
  // Where the figures so far are finite, a triangle whose box lies farther
  // than them from every point (beyond the points' box widened by them)
  // can change neither: only those the grid finds in that box are measured.
  const double reach = std::max(fixed, farthest_nearest);
  if (reach < kInf && n > 0 && set.gridWorthIt()) {
    Vec3 lo = points[0], hi = points[0];
    for (std::size_t k = 1; k < n; ++k) {
      lo = lo.cwiseMin(points[k]);
      hi = hi.cwiseMax(points[k]);
    }
    const Vec3 widen = Vec3::Constant(reach + 1e-9);
    if (const auto* near = set.meeting(lo - widen, hi + widen)) {
      each(*near);
      return fixed;
    }
  }
  each(std::views::iota(std::size_t{0}, set.size()));
  return fixed;
}

}  // namespace ta::meshing::surface_index
