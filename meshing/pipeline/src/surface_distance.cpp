// A proven bound on the one-sided surface distance (surface_distance.hpp).
//
// Why not sample `from` densely and measure the samples: a sample spacing s
// proves only "within the largest sample distance + s / sqrt(3)", and for a
// bound a fraction of a millimetre above the truth on 1 m triangles that is
// millions of samples per mesh. The convexity argument instead accepts a
// whole piece that lies over one triangle of `to` from its three corners, so
// only pieces that straddle an edge or fold of `to` are split, and those
// shrink along a line (2^depth pieces), not over an area (4^depth).
#include "ta/meshing/surface_distance.hpp"

#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <vector>

#include "triangle_bvh.hpp"

namespace ta::meshing {
namespace {

using bvh::Item;
using bvh::Kernel;
using bvh::Point;
using V3 = Eigen::Vector3d;

// Nearest-triangle queries over `to`.
class Nearest {
 public:
  explicit Nearest(std::vector<Item> items) : items_(std::move(items)), tree_(items_) {}
  Nearest(const Nearest&) = delete;
  Nearest& operator=(const Nearest&) = delete;

  const Item& item(std::uint32_t i) const { return items_[i]; }

  // Exact squared distance to the nearest triangle; `hint` is where the
  // search starts and receives the nearest one.
  double query(const Point& p, std::uint32_t& hint) const {
    return tree_.squaredDistance(p, items_[hint].squaredDistance(p), hint, 0.0);
  }

 private:
  std::vector<Item> items_;  // before tree_, which refers to it
  bvh::TriangleBvh tree_;
};

Point toPoint(const V3& p) {
  return {p.x(), p.y(), p.z()};
}

struct Piece {
  V3 a, b, c;
  int depth = 0;
};

}  // namespace

SurfaceDistanceBound boundSurfaceDistance(const Mesh& from, const Mesh& to, double tolerance_m,
                                          double give_up_above_m, double min_edge_m,
                                          std::vector<SurfaceWitness>* witnesses,
                                          double witness_above_m) {
  SurfaceDistanceBound out;
  if (from.triangles.empty()) return out;
  if (to.triangles.empty()) {
    out.bound_m = out.lower_m = std::numeric_limits<double>::infinity();
    return out;
  }
  std::vector<Item> items;
  items.reserve(to.triangles.size());
  for (const auto& t : to.triangles) {
    const Point a = toPoint(to.vertices_s[t[0]].cast<double>()),
                b = toPoint(to.vertices_s[t[1]].cast<double>()),
                c = toPoint(to.vertices_s[t[2]].cast<double>());
    items.push_back({Kernel::Triangle_3(a, b, c), CGAL::collinear(a, b, c)});
  }
  const Nearest nearest(std::move(items));
  const double inv_sqrt3 = 1.0 / std::sqrt(3.0);
  std::uint32_t hint = 0;
  double lower = 0, bound = 0;
  std::vector<Piece> stack;
  for (std::uint32_t ti = 0; ti < from.triangles.size(); ++ti) {
    const auto& t = from.triangles[ti];
    SurfaceWitness farthest{ti, V3::Zero(), -1};
    stack.push_back({from.vertices_s[t[0]].cast<double>(), from.vertices_s[t[1]].cast<double>(),
                     from.vertices_s[t[2]].cast<double>(), 0});
    while (!stack.empty()) {
      const Piece piece = stack.back();
      stack.pop_back();
      ++out.pieces;
      const std::array<Point, 4> probe = {toPoint(piece.a), toPoint(piece.b), toPoint(piece.c),
                                          toPoint((piece.a + piece.b + piece.c) / 3.0)};
      std::array<std::uint32_t, 4> near{};
      double corner_max = 0;
      for (int k = 0; k < 4; ++k) {
        const double d = std::sqrt(nearest.query(probe[k], hint));
        near[k] = hint;
        if (k < 3) corner_max = std::max(corner_max, d);
        lower = std::max(lower, d);
        // A centroid is strictly inside its triangle of `from`.
        if (k == 3 && d > farthest.distance_m) {
          farthest.point_s = (piece.a + piece.b + piece.c) / 3.0;
          farthest.distance_m = d;
        }
      }
      if (lower > give_up_above_m) {
        out.lower_m = lower;
        out.bound_m = std::max(bound, lower);
        return out;
      }
      // One triangle of `to` for the whole piece: the convexity bound.
      double piece_bound = std::numeric_limits<double>::infinity();
      for (const std::uint32_t candidate : near) {
        const Item& item = nearest.item(candidate);
        double worst = 0;
        for (int k = 0; k < 3; ++k) worst = std::max(worst, item.squaredDistance(probe[k]));
        piece_bound = std::min(piece_bound, std::sqrt(worst));
      }
      const double longest = std::max(
          {(piece.b - piece.a).norm(), (piece.c - piece.b).norm(), (piece.a - piece.c).norm()});
      piece_bound = std::min(piece_bound, corner_max + longest * inv_sqrt3);
      if (piece_bound <= lower + tolerance_m || longest * 0.5 < min_edge_m || piece.depth >= 40) {
        bound = std::max(bound, piece_bound);
        continue;
      }
      const V3 ab = 0.5 * (piece.a + piece.b), bc = 0.5 * (piece.b + piece.c),
               ca = 0.5 * (piece.c + piece.a);
      const int d = piece.depth + 1;
      stack.push_back({piece.a, ab, ca, d});
      stack.push_back({ab, piece.b, bc, d});
      stack.push_back({ca, bc, piece.c, d});
      stack.push_back({ab, bc, ca, d});
    }
    if (witnesses && farthest.distance_m > witness_above_m) witnesses->push_back(farthest);
  }
  out.lower_m = lower;
  out.bound_m = std::max(bound, lower);
  return out;
}

}  // namespace ta::meshing
