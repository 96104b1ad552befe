#pragma once
// A bounding-volume tree over triangles for exact nearest-triangle distance
// queries, private to meshing: the decimation's independent measurement
// (measure.cpp) and the surface-distance bound (surface_distance.cpp) both
// search with it. CGAL's point-to-triangle distance at the leaves.
//
// A plain median-split tree rather than CGAL's AABB_tree: queries come in
// spatial order, so the nearest triangle of one is an excellent start for
// the next, and starting each search from it prunes nearly the whole tree.

#include <algorithm>
#include <array>
#include <cstdint>
#include <limits>
#include <numeric>
#include <vector>

#include <CGAL/Simple_cartesian.h>

namespace ta::bvh {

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

class TriangleBvh {
 public:
  // `items` must outlive the tree.
  explicit TriangleBvh(const std::vector<Item>& items) : items_(items) {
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

}  // namespace ta::bvh
