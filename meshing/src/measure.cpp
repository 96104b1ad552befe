// The independent measurement behind the decimation guarantee: the exact
// largest point-to-mesh distance. It shares nothing with the decimator's
// bookkeeping: its own AABB tree over the final triangles, and CGAL's
// point-to-triangle distance (not the decimator's) at the leaves.
//
// The tree is a plain bounding-volume hierarchy rather than CGAL's AABB_tree:
// scan points come in raster order, so the nearest triangle of one point is
// an excellent first guess for the next, and starting each search from it
// prunes nearly the whole tree. That made the measurement several times
// faster than CGAL's tree with its own kd-tree hints, with the same answer.
//
// Only the largest distance is asked for, so a point whose distance to its
// starting triangle is already at most the largest found so far cannot
// change the answer and needs no search (its nearest distance is no larger),
// and a search may stop at the first triangle that close. Given a starting
// triangle per point (decimate passes the one the collapse bookkeeping
// assigned it), the points are taken farthest-start first, so after the first
// few the rest fall under that rule and cost one triangle distance each. The
// answer is the same exact maximum either way; the starts only save work.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numeric>
#include <optional>
#include <utility>
#include <vector>

#include <CGAL/Simple_cartesian.h>

#include "decimate_measure.hpp"
#include "ta/meshing/decimate.hpp"

namespace ta {
namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_3;

constexpr std::uint32_t kLeafSize = 4;

struct Box {
  std::array<double, 3> lo{}, hi{};

  double squaredDistance(const Point& p) const {
    double d = 0;
    for (int k = 0; k < 3; ++k) {
      const double x = p[k];
      const double e = x < lo[k] ? lo[k] - x : (x > hi[k] ? x - hi[k] : 0.0);
      d += e * e;
    }
    return d;
  }
};

struct Node {
  Box box;
  std::uint32_t first = 0;  // leaf: first item; inner: left child (right is left + 1)
  std::uint32_t count = 0;  // leaf: item count; inner: 0
};

// Degenerate (collinear) triangles are only their edges: CGAL's triangle
// distance promises nothing for them, so they are measured as segments.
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

class Bvh {
 public:
  explicit Bvh(const std::vector<Item>& items) : items_(items) {
    boxes_.reserve(items_.size());
    centers_.reserve(items_.size());
    for (const auto& it : items_) {
      Box b;
      for (int k = 0; k < 3; ++k) {
        b.lo[k] = std::min({it.triangle[0][k], it.triangle[1][k], it.triangle[2][k]});
        b.hi[k] = std::max({it.triangle[0][k], it.triangle[1][k], it.triangle[2][k]});
      }
      boxes_.push_back(b);
      centers_.push_back({0.5 * (b.lo[0] + b.hi[0]), 0.5 * (b.lo[1] + b.hi[1]), 0.5 * (b.lo[2] + b.hi[2])});
    }
    order_.resize(items_.size());
    std::iota(order_.begin(), order_.end(), 0u);
    nodes_.reserve(2 * items_.size() / kLeafSize + 2);
    nodes_.emplace_back();
    build(0, 0, static_cast<std::uint32_t>(items_.size()));
  }

  // Exact squared distance from p to the nearest item, given `best`, the
  // squared distance to item `hint` (which receives the nearest one). Returns
  // early, with some distance <= enough, once an item is that close.
  double squaredDistance(const Point& p, double best, std::uint32_t& hint, double enough) const {
    std::uint32_t stack[64];
    int top = 0;
    stack[top++] = 0;
    while (top > 0) {
      const Node& n = nodes_[stack[--top]];
      if (n.box.squaredDistance(p) >= best) continue;
      if (n.count > 0) {
        for (std::uint32_t i = n.first; i < n.first + n.count; ++i) {
          const std::uint32_t item = order_[i];
          const double d = items_[item].squaredDistance(p);
          if (d < best) {
            best = d;
            hint = item;
            if (best <= enough) return best;
          }
        }
        continue;
      }
      // Nearer child last, so it is popped first.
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
  // Median split on the longest axis of the centres; depth stays ~log2(n),
  // far below the 64-entry traversal stack.
  void build(std::uint32_t node, std::uint32_t begin, std::uint32_t end) {
    Box box = boxes_[order_[begin]];
    Box centers{centers_[order_[begin]], centers_[order_[begin]]};
    for (std::uint32_t i = begin; i < end; ++i) {
      const Box& b = boxes_[order_[i]];
      const auto& c = centers_[order_[i]];
      for (int k = 0; k < 3; ++k) {
        box.lo[k] = std::min(box.lo[k], b.lo[k]);
        box.hi[k] = std::max(box.hi[k], b.hi[k]);
        centers.lo[k] = std::min(centers.lo[k], c[k]);
        centers.hi[k] = std::max(centers.hi[k], c[k]);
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
      if (centers.hi[k] - centers.lo[k] > centers.hi[axis] - centers.lo[axis]) axis = k;
    }
    const std::uint32_t mid = begin + (end - begin) / 2;
    std::nth_element(order_.begin() + begin, order_.begin() + mid, order_.begin() + end,
                     [&](std::uint32_t a, std::uint32_t b) { return centers_[a][axis] < centers_[b][axis]; });
    const auto left = static_cast<std::uint32_t>(nodes_.size());
    nodes_.emplace_back();
    nodes_.emplace_back();
    nodes_[node].first = left;
    nodes_[node].count = 0;
    build(left, begin, mid);
    build(left + 1, mid, end);
  }

  const std::vector<Item>& items_;
  std::vector<Box> boxes_;
  std::vector<std::array<double, 3>> centers_;
  std::vector<std::uint32_t> order_;
  std::vector<Node> nodes_;
};

Point toPoint(const Eigen::Vector3f& p) { return {p.x(), p.y(), p.z()}; }

// The largest over points of the exact distance to the nearest triangle,
// squared. hints: a starting triangle per point, or null to start each point
// from the previous one's nearest.
double maxSquaredError(const std::vector<Eigen::Vector3f>& points, const Mesh& mesh,
                       const std::vector<std::uint32_t>* hints) {
  std::vector<Item> items;
  items.reserve(mesh.triangles.size());
  for (const auto& t : mesh.triangles) {
    const Point a = toPoint(mesh.vertices_s[t[0]]), b = toPoint(mesh.vertices_s[t[1]]),
                c = toPoint(mesh.vertices_s[t[2]]);
    items.push_back({Kernel::Triangle_3(a, b, c), CGAL::collinear(a, b, c)});
  }
  const auto count = static_cast<std::uint32_t>(items.size());
  // Built on the first search that needs it: with good starts there are few.
  std::optional<Bvh> tree;
  const auto search = [&](const Point& p, double start, std::uint32_t& hint, double enough) {
    if (!tree) tree.emplace(items);
    return tree->squaredDistance(p, start, hint, enough);
  };
  double worst = 0.0;
  if (hints == nullptr) {
    std::uint32_t hint = 0;
    for (const auto& pf : points) {
      const Point p = toPoint(pf);
      const double start = items[hint].squaredDistance(p);
      if (start <= worst) continue;
      worst = std::max(worst, search(p, start, hint, worst));
    }
    return worst;
  }
  // Farthest start first (a max-heap, popped only while it can matter).
  std::vector<std::pair<double, std::uint32_t>> starts;
  starts.reserve(points.size());
  for (std::uint32_t i = 0; i < points.size(); ++i) {
    const std::uint32_t h = (*hints)[i];
    const double d = h < count ? items[h].squaredDistance(toPoint(points[i])) : std::numeric_limits<double>::infinity();
    if (d > 0) starts.emplace_back(d, i);  // 0 (a kept vertex) cannot be the maximum; NaN never counts
  }
  std::make_heap(starts.begin(), starts.end());
  while (!starts.empty() && starts.front().first > worst) {
    std::pop_heap(starts.begin(), starts.end());
    const std::uint32_t i = starts.back().second;
    starts.pop_back();
    const Point p = toPoint(points[i]);
    std::uint32_t hint = (*hints)[i];
    double start = 0;
    if (hint < count) {
      start = items[hint].squaredDistance(p);
    } else {
      hint = 0;
      start = items[0].squaredDistance(p);
    }
    worst = std::max(worst, search(p, start, hint, worst));
  }
  return worst;
}

}  // namespace

double measureMaxError(const std::vector<Eigen::Vector3f>& points, const Mesh& mesh) {
  if (points.empty()) return 0.0;
  if (mesh.triangles.empty()) return std::numeric_limits<double>::infinity();
  return std::sqrt(maxSquaredError(points, mesh, nullptr));
}

double measureMaxErrorFrom(const std::vector<Eigen::Vector3f>& points, const Mesh& mesh,
                           const std::vector<std::uint32_t>& hints) {
  if (points.empty()) return 0.0;
  if (mesh.triangles.empty()) return std::numeric_limits<double>::infinity();
  return std::sqrt(maxSquaredError(points, mesh, hints.size() == points.size() ? &hints : nullptr));
}

}  // namespace ta
