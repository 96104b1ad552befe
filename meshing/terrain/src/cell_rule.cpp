// The per-cell rule (cell_rule.hpp).
#include "ta/terrain/cell_rule.hpp"

#include <cmath>

namespace ta::terrain {

bool winsCell(const CellClaim& challenger, const CellClaim& holder) {
  if (holder.source_id < 0) return challenger.source_id >= 0;
  if (challenger.mean_edge_m != holder.mean_edge_m)
    return challenger.mean_edge_m < holder.mean_edge_m;
  if (challenger.captured_at_ms != holder.captured_at_ms)
    return challenger.captured_at_ms > holder.captured_at_ms;
  return challenger.source_id > holder.source_id;
}

std::optional<Eigen::Vector2d> coversXy(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                        const Eigen::Vector3d& c, double x, double y) {
  const double det = (b.x() - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (b.y() - a.y());
  if (std::abs(det) < 1e-14) return std::nullopt;
  const double u = ((x - a.x()) * (c.y() - a.y()) - (c.x() - a.x()) * (y - a.y())) / det;
  const double v = ((b.x() - a.x()) * (y - a.y()) - (x - a.x()) * (b.y() - a.y())) / det;
  // A point on a shared edge belongs to both triangles, not to neither.
  constexpr double kEps = 1e-9;
  if (u < -kEps || v < -kEps || u + v > 1 + kEps) return std::nullopt;
  return Eigen::Vector2d(u, v);
}

}  // namespace ta::terrain
