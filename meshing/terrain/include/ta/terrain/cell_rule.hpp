#pragma once
// The per-cell rule: which submap speaks for a piece of ground that several
// submaps cover. One rule for every per-cell answer of the atlas — the class
// map and its per-class areas, elevationAt, the fused DEM (and the cost maps
// to come) — so that they never disagree about whose ground a cell is.
//
// For a ground cell (or a query point), each covering submap offers the mean
// 3D edge length of its triangles whose xy projection contains the cell's
// centre (the point): how finely it sampled the ground there. The smallest
// mean wins; on an exact tie the newest submap wins (later captured_at_ms,
// then higher id). A submap that covers the cell but not its centre offers
// +infinity: it wins only where no submap covers the centre.
//
// Why the edge length at the centre and not the submap's mean resolution: a
// scan is fine near its sensor and coarse at its far edge, so a whole-scan
// figure would hand the ground beside a rover to a far scan that happens to
// be finer on average.

#include <Eigen/Core>
#include <cstdint>
#include <limits>
#include <optional>

namespace ta::terrain {

// One submap's offer for one cell or point.
struct CellClaim {
  // Mean 3D edge length (m) of its triangles covering the centre; +inf when
  // none covers it.
  double mean_edge_m = std::numeric_limits<double>::infinity();
  std::int64_t captured_at_ms = 0;
  std::int64_t source_id = -1;  // the submap id; -1: no claim
};

// True when `challenger` takes the cell from `holder` by the rule above. A
// holder with source_id -1 (nobody yet) always loses.
bool winsCell(const CellClaim& challenger, const CellClaim& holder);

// When the xy projection of triangle (a, b, c), in W, contains (x, y)
// (edges count as inside), the barycentric (u, v) of the point: it lies at
// a + u (b - a) + v (c - a). A triangle seen edge-on from above contains
// nothing.
std::optional<Eigen::Vector2d> coversXy(const Eigen::Vector3d& a, const Eigen::Vector3d& b,
                                        const Eigen::Vector3d& c, double x_m, double y_m);

// The mean edge length of the triangles added to it: feed it the triangles
// that coversXy a cell centre, read mean_edge_m() for the cell's claim.
class CentreCover {
 public:
  void add(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
    sum_m_ += (b - a).norm() + (c - b).norm() + (a - c).norm();
    edges_ += 3;
  }
  bool empty() const { return edges_ == 0; }
  // +inf when no triangle was added.
  double meanEdgeM() const {
    return edges_ == 0 ? std::numeric_limits<double>::infinity()
                       : sum_m_ / static_cast<double>(edges_);
  }

 private:
  double sum_m_ = 0;
  std::int64_t edges_ = 0;
};

}  // namespace ta::terrain
