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

#include <CGAL/Simple_cartesian.h>

namespace ta {
namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_3;
using V3 = Eigen::Vector3d;

constexpr std::uint32_t kLeafSize = 4;

struct Box {
  std::array<double, 3> lo{}, hi{};
  double squaredDistance(const Point& p) const {
    double d = 0;
    for (int k = 0; k < 3; ++k) {
      const double e = p[k] < lo[k] ? lo[k] - p[k] : (p[k] > hi[k] ? p[k] - hi[k] : 0.0);
      d += e * e;
    }
    return d;
  }
};

// A triangle of `to`; degenerate ones are their edges (CGAL's triangle
// distance promises nothing for them).
struct Item {
  Kernel::Triangle_3 triangle;
  bool degenerate = false;
  double squaredDistance(const Point& p) const {
    if (!degenerate) return CGAL::squared_distance(p, triangle);
    double d = std::numeric_limits<double>::infinity();
    for (int k = 0; k < 3; ++k) {
      const Kernel::Segment_3 s(triangle[k], triangle[(k + 1) % 3]);
      d = std::min(d, s.is_degenerate() ? CGAL::squared_distance(p, s.source()) : CGAL::squared_distance(p, s));
    }
    return d;
  }
};

struct Node {
  Box box;
  std::uint32_t first = 0;  // leaf: first item; inner: left child (right is left + 1)
  std::uint32_t count = 0;  // leaf: item count; inner: 0
};

// Nearest-triangle queries over `to`, a median-split bounding-volume tree.
class Nearest {
 public:
  explicit Nearest(std::vector<Item> items) : items_(std::move(items)) {
    boxes_.reserve(items_.size());
    for (const auto& it : items_) {
      Box b;
      for (int k = 0; k < 3; ++k) {
        b.lo[k] = std::min({it.triangle[0][k], it.triangle[1][k], it.triangle[2][k]});
        b.hi[k] = std::max({it.triangle[0][k], it.triangle[1][k], it.triangle[2][k]});
      }
      boxes_.push_back(b);
    }
    order_.resize(items_.size());
    std::iota(order_.begin(), order_.end(), 0u);
    nodes_.emplace_back();
    build(0, 0, static_cast<std::uint32_t>(items_.size()));
  }

  const Item& item(std::uint32_t i) const { return items_[i]; }

  // Exact squared distance to the nearest triangle; `hint` is where the
  // search starts and receives the nearest one.
  double query(const Point& p, std::uint32_t& hint) const {
    double best = items_[hint].squaredDistance(p);
    std::uint32_t stack[64];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const Node& n = nodes_[stack[--top]];
      if (n.box.squaredDistance(p) >= best) continue;
      if (n.count > 0) {
        for (std::uint32_t i = n.first; i < n.first + n.count; ++i) {
          const double d = items_[order_[i]].squaredDistance(p);
          if (d < best) {
            best = d;
            hint = order_[i];
          }
        }
        continue;
      }
      const double dl = nodes_[n.first].box.squaredDistance(p);
      const double dr = nodes_[n.first + 1].box.squaredDistance(p);
      if (dl < dr) {
        if (dr < best) stack[top++] = n.first + 1;
        if (dl < best) stack[top++] = n.first;
      } else {
        if (dl < best) stack[top++] = n.first;
        if (dr < best) stack[top++] = n.first + 1;
      }
    }
    return best;
  }

 private:
  void build(std::uint32_t node, std::uint32_t begin, std::uint32_t end) {
    Box box = boxes_[order_[begin]];
    Box centres;
    centres.lo.fill(std::numeric_limits<double>::infinity());
    centres.hi.fill(-std::numeric_limits<double>::infinity());
    for (std::uint32_t i = begin; i < end; ++i) {
      const Box& b = boxes_[order_[i]];
      for (int k = 0; k < 3; ++k) {
        box.lo[k] = std::min(box.lo[k], b.lo[k]);
        box.hi[k] = std::max(box.hi[k], b.hi[k]);
        const double c = 0.5 * (b.lo[k] + b.hi[k]);
        centres.lo[k] = std::min(centres.lo[k], c);
        centres.hi[k] = std::max(centres.hi[k], c);
      }
    }
    nodes_[node].box = box;
    if (end - begin <= kLeafSize) {
      nodes_[node].first = begin;
      nodes_[node].count = end - begin;
      return;
    }
    int axis = 0;
    for (int k = 1; k < 3; ++k) {
      if (centres.hi[k] - centres.lo[k] > centres.hi[axis] - centres.lo[axis]) axis = k;
    }
    const std::uint32_t mid = begin + (end - begin) / 2;
    std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                     [&](std::uint32_t a, std::uint32_t b) {
                       return boxes_[a].lo[axis] + boxes_[a].hi[axis] < boxes_[b].lo[axis] + boxes_[b].hi[axis];
                     });
    const auto left = static_cast<std::uint32_t>(nodes_.size());
    nodes_.emplace_back();
    nodes_.emplace_back();
    nodes_[node].first = left;
    nodes_[node].count = 0;
    build(left, begin, mid);
    build(left + 1, mid, end);
  }

  std::vector<Item> items_;
  std::vector<Box> boxes_;
  std::vector<std::uint32_t> order_;
  std::vector<Node> nodes_;
};

Point toPoint(const V3& p) { return {p.x(), p.y(), p.z()}; }

struct Piece {
  V3 a, b, c;
  int depth = 0;
};

}  // namespace

SurfaceDistanceBound boundSurfaceDistance(const Mesh& from, const Mesh& to, double tolerance_m,
                                          double give_up_above_m, double min_edge_m,
                                          std::vector<SurfaceWitness>* witnesses, double witness_above_m) {
  SurfaceDistanceBound out;
  if (from.triangles.empty()) return out;
  if (to.triangles.empty()) {
    out.bound_m = out.lower_m = std::numeric_limits<double>::infinity();
    return out;
  }
  std::vector<Item> items;
  items.reserve(to.triangles.size());
  for (const auto& t : to.triangles) {
    const Point a = toPoint(to.vertices_s[t[0]].cast<double>()), b = toPoint(to.vertices_s[t[1]].cast<double>()),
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
      const double longest = std::max({(piece.b - piece.a).norm(), (piece.c - piece.b).norm(),
                                       (piece.a - piece.c).norm()});
      piece_bound = std::min(piece_bound, corner_max + longest * inv_sqrt3);
      if (piece_bound <= lower + tolerance_m || longest * 0.5 < min_edge_m || piece.depth >= 40) {
        bound = std::max(bound, piece_bound);
        continue;
      }
      const V3 ab = 0.5 * (piece.a + piece.b), bc = 0.5 * (piece.b + piece.c), ca = 0.5 * (piece.c + piece.a);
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

}  // namespace ta
