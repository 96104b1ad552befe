#pragma once
// A bounding-volume tree over triangles for exact nearest-triangle distance
// queries, private to meshing: the decimation's independent measurement
// (measure.cpp) and the surface-distance bound (surface_distance.cpp) both
// search with it. CGAL's point-to-triangle distance at the leaves.
//
// A plain bounding-volume tree rather than CGAL's AABB_tree: queries come in
// spatial order, so the nearest triangle of one is an excellent start for
// the next, and starting each search from it prunes nearly the whole tree.

#include <CGAL/Simple_cartesian.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <vector>

namespace ta::meshing::bvh {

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
      d = std::min(d, s.is_degenerate() ? CGAL::squared_distance(p, s.source())
                                        : CGAL::squared_distance(p, s));
    }
    return d;
  }
};

class TriangleBvh {
 public:
  // `items` must outlive the tree.
  explicit TriangleBvh(const std::vector<Item>& items) : items_(items) {
    const auto count = static_cast<std::uint32_t>(items_.size());
    std::vector<Box> boxes(count);
    Box centres;
    centres.lo.fill(std::numeric_limits<double>::infinity());
    centres.hi.fill(-std::numeric_limits<double>::infinity());
    for (std::uint32_t i = 0; i < count; ++i) {
      const auto& t = items_[i].triangle;
      for (int k = 0; k < 3; ++k) {
        boxes[i].lo[k] = std::min(t[0][k], std::min(t[1][k], t[2][k]));
        boxes[i].hi[k] = std::max(t[0][k], std::max(t[1][k], t[2][k]));
        const double c = 0.5 * (boxes[i].lo[k] + boxes[i].hi[k]);
        centres.lo[k] = std::min(centres.lo[k], c);
        centres.hi[k] = std::max(centres.hi[k], c);
      }
    }
    // The items in Morton order of their box centres (10 bits an axis, one
    // scale for all three so the cells are cubes), ties by index: one radix
    // sort, where a median split per node (std::nth_element at every level)
    // made the build 4 times as costly (172M instructions against 44M at
    // 100k triangles). See build() for the splits. The order only shapes
    // the tree; every search is exact.
    double extent = 0;
    for (int k = 0; k < 3; ++k) extent = std::max(extent, centres.hi[k] - centres.lo[k]);
    const double scale = extent > 0 && std::isfinite(extent) ? kCells / extent : 0.0;
    std::vector<std::uint64_t> keys(count), scratch(count);  // code << 32 | item
    for (std::uint32_t i = 0; i < count; ++i) {
      std::uint64_t code = 0;
      for (int k = 0; k < 3; ++k) {
        const double q = (0.5 * (boxes[i].lo[k] + boxes[i].hi[k]) - centres.lo[k]) * scale;
        // NaN and out-of-range (infinite) centres go to the ends of the axis.
        const auto cell = q >= 0 ? static_cast<std::uint32_t>(std::min(q, kCells)) : 0u;
        code |= static_cast<std::uint64_t>(spreadBits3(cell)) << k;
      }
      keys[i] = code << 32 | i;
    }
    for (int shift = 32; shift < 32 + 3 * kBits;
         shift += kBits) {  // LSD passes, stable: ties stay by item
      std::array<std::uint32_t, (1u << kBits) + 1> start{};
      for (const std::uint64_t k : keys) ++start[((k >> shift) & kDigit) + 1];
      for (std::size_t d = 1; d < start.size(); ++d) start[d] += start[d - 1];
      for (const std::uint64_t k : keys) scratch[start[(k >> shift) & kDigit]++] = k;
      keys.swap(scratch);
    }
    std::vector<std::uint64_t>().swap(scratch);
    order_.resize(count);
    for (std::uint32_t i = 0; i < count; ++i) {
      order_[i] = static_cast<std::uint32_t>(keys[i]);
      keys[i] >>= 32;
    }
    // Leaves are of 1 to kLeafSize items, so the node count is known only
    // from the splits: counted first, so the nodes take no spare capacity.
    nodes_.resize(count > 0 ? countNodes(0, count, keys) : 1);
    std::uint32_t used = 1;
    if (count > 0) build(0, 0, count, used, boxes, keys);
  }

  // Exact squared distance from p to the nearest item, given `best`, the
  // squared distance to item `hint` (which receives the nearest one). Returns
  // early, with some distance <= enough, once an item is that close.
  double squaredDistance(const Point& p, double best, std::uint32_t& hint, double enough) const {
    if (items_.empty()) return best;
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
  static constexpr int kBits = 10;
  static constexpr std::uint64_t kDigit = (1u << kBits) - 1;
  static constexpr double kCells = kDigit;

  // Spreads the 10 bits of x to every third bit.
  static std::uint32_t spreadBits3(std::uint32_t x) {
    x = (x | (x << 16)) & 0x030000FFu;
    x = (x | (x << 8)) & 0x0300F00Fu;
    x = (x | (x << 4)) & 0x030C30C3u;
    x = (x | (x << 2)) & 0x09249249u;
    return x;
  }

  // Where a range of the Morton order splits: where its codes first differ,
  // so each child is the content of one octree cell half (Karras 2012,
  // "Maximizing parallelism in the construction of BVHs, octrees, and k-d
  // trees"), a spatial-midpoint split on the axes the range spans. Equal
  // codes split at the median, so the depth is at most
  // 3 * kBits + log2(n / kLeafSize) < 64, the traversal stack.
  static std::uint32_t split(std::uint32_t begin, std::uint32_t end,
                             const std::vector<std::uint64_t>& codes) {
    const std::uint64_t differ = codes[begin] ^ codes[end - 1];
    if (differ == 0) return begin + (end - begin) / 2;
    const std::uint64_t bit = std::uint64_t{1} << (63 - std::countl_zero(differ));
    return static_cast<std::uint32_t>(
        std::partition_point(codes.begin() + begin, codes.begin() + end,
                             [&](std::uint64_t c) { return (c & bit) == 0; }) -
        codes.begin());
  }

  static std::size_t countNodes(std::uint32_t begin, std::uint32_t end,
                                const std::vector<std::uint64_t>& codes) {
    if (end - begin <= kLeafSize) return 1;
    const std::uint32_t mid = split(begin, end, codes);
    return 1 + countNodes(begin, mid, codes) + countNodes(mid, end, codes);
  }

  // Node boxes bottom-up, each the union of its children's (or its items').
  // `used`: the nodes taken so far.
  void build(std::uint32_t node, std::uint32_t begin, std::uint32_t end, std::uint32_t& used,
             const std::vector<Box>& boxes, const std::vector<std::uint64_t>& codes) {
    if (end - begin <= kLeafSize) {
      Box box = boxes[order_[begin]];
      for (std::uint32_t i = begin + 1; i < end; ++i) unite(box, boxes[order_[i]]);
      nodes_[node].box = box;
      nodes_[node].first = begin;
      nodes_[node].count = end - begin;
      return;
    }
    const std::uint32_t mid = split(begin, end, codes);
    const std::uint32_t left = used;
    used += 2;
    build(left, begin, mid, used, boxes, codes);
    build(left + 1, mid, end, used, boxes, codes);
    Box box = nodes_[left].box;
    unite(box, nodes_[left + 1].box);
    nodes_[node].box = box;
    nodes_[node].first = left;
    nodes_[node].count = 0;
  }

  static void unite(Box& into, const Box& b) {
    for (int k = 0; k < 3; ++k) {
      into.lo[k] = std::min(into.lo[k], b.lo[k]);
      into.hi[k] = std::max(into.hi[k], b.hi[k]);
    }
  }

  const std::vector<Item>& items_;
  std::vector<std::uint32_t> order_;
  std::vector<Node> nodes_;
};

}  // namespace ta::meshing::bvh
