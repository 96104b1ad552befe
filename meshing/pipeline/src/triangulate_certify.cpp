// The site grid of triangulate_certify.hpp: the sites in cells and 8 x 8
// blocks of cells, each with its bounding box, so a test against a disk or
// a hull edge skips whole blocks.

#include "triangulate_certify.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

namespace ta::meshing::detail {

SiteGrid::SiteGrid(const std::vector<Point2>& sites) : sites_(sites) {
  // About 64 sites a cell, at most 64 x 64 cells, in blocks of 8 x 8.
  const auto side = static_cast<int>(std::sqrt(static_cast<double>(sites.size()) / 64.0));
  cells_ = std::clamp((side + kBlock - 1) / kBlock * kBlock, kBlock, 64);
  Box all;
  for (const Point2& p : sites) all.add(p);
  x0_ = all.x0, y0_ = all.y0;
  sx_ = cells_ / std::max(all.x1 - all.x0, 1e-300),
  sy_ = cells_ / std::max(all.y1 - all.y0, 1e-300);
  const std::size_t count = static_cast<std::size_t>(cells_) * cells_;
  std::vector<std::uint32_t> cell(sites.size());
  start_.assign(count + 1, 0);
  for (std::size_t i = 0; i < sites.size(); ++i) {
    cell[i] = cellOf(sites[i]);
    ++start_[cell[i] + 1];
  }
  for (std::size_t c = 0; c < count; ++c) start_[c + 1] += start_[c];
  index_.resize(sites.size());
  boxes_.assign(count, Box{});
  std::vector<std::uint32_t> fill(start_.begin(), start_.end() - 1);
  for (std::size_t i = 0; i < sites.size(); ++i) {
    index_[fill[cell[i]]++] = static_cast<std::uint32_t>(i);
    boxes_[cell[i]].add(sites[i]);
  }
  const int blocks = cells_ / kBlock;
  blocks_.assign(static_cast<std::size_t>(blocks) * blocks, Box{});
  for (int cy = 0; cy < cells_; ++cy) {
    for (int cx = 0; cx < cells_; ++cx) {
      const Box& b = boxes_[static_cast<std::size_t>(cy) * cells_ + cx];
      if (b.empty()) continue;
      Box& block = blocks_[static_cast<std::size_t>(cy / kBlock) * blocks + cx / kBlock];
      block.add(Point2(b.x0, b.y0));
      block.add(Point2(b.x1, b.y1));
    }
  }
}

template <class Skip, class Visit>
void SiteGrid::forCells(const Skip& skip, const Visit& visit) const {
  const int blocks = cells_ / kBlock;
  for (int by = 0; by < blocks; ++by) {
    for (int bx = 0; bx < blocks; ++bx) {
      const Box& block = blocks_[static_cast<std::size_t>(by) * blocks + bx];
      if (block.empty() || skip(block)) continue;
      for (int cy = by * kBlock; cy < (by + 1) * kBlock; ++cy) {
        for (int cx = bx * kBlock; cx < (bx + 1) * kBlock; ++cx) {
          const std::size_t c = static_cast<std::size_t>(cy) * cells_ + cx;
          if (boxes_[c].empty() || skip(boxes_[c])) continue;
          for (std::uint32_t k = start_[c]; k < start_[c + 1]; ++k) visit(index_[k]);
        }
      }
    }
  }
}

std::uint32_t SiteGrid::cellOf(const Point2& p) const {
  const int cx = std::clamp(static_cast<int>((p.x() - x0_) * sx_), 0, cells_ - 1);
  const int cy = std::clamp(static_cast<int>((p.y() - y0_) * sy_), 0, cells_ - 1);
  return static_cast<std::uint32_t>(cy * cells_ + cx);
}

void SiteGrid::hullConflicts(const HullEdge& edge, YRange held,
                             std::vector<std::uint32_t>& out) const {
  const Point2& u = edge.u;
  const Point2& v = edge.v;
  const double lo = held.lo, hi = held.hi, y_min = edge.y_min;
  forCells(
      [&](const Box& b) {
        return (b.y0 >= lo && b.y1 <= hi) || b.y1 < y_min || boxInside(u, v, b);
      },
      [&](std::uint32_t i) {
        const Point2& q = sites_[i];
        if ((q.y() >= lo && q.y() <= hi) || q.y() < y_min) return;
        const CGAL::Orientation o = CGAL::orientation(u, v, q);
        if (o == CGAL::LEFT_TURN ||
            (o == CGAL::COLLINEAR && CGAL::collinear_are_strictly_ordered_along_line(u, q, v))) {
          out.push_back(i);
        }
      });
}

void SiteGrid::conflicts(const Delaunay& dt, Delaunay::Face_handle f, YRange held,
                         std::vector<std::uint32_t>& out) const {
  const Point2& p0 = f->vertex(0)->point();
  const Point2& p1 = f->vertex(1)->point();
  const Point2& p2 = f->vertex(2)->point();
  const double lo = held.lo, hi = held.hi;
  const Circumdisk disk(p0, p1, p2);
  forCells([&](const Box& b) { return (b.y0 >= lo && b.y1 <= hi) || disk.misses(b); },
           [&](std::uint32_t i) {
             const Point2& q = sites_[i];
             if ((q.y() >= lo && q.y() <= hi) || disk.outside(q.x(), q.y())) return;
             if (q == p0 || q == p1 || q == p2) return;
             if (dt.side_of_oriented_circle(p0, p1, p2, q, true) == CGAL::ON_POSITIVE_SIDE)
               out.push_back(i);
           });
}

}  // namespace ta::meshing::detail
