// The independent measurement behind the decimation guarantee: the exact
// largest point-to-mesh distance, with CGAL's AABB tree, sharing nothing with
// the decimator's bookkeeping.
#include <algorithm>
#include <cmath>
#include <limits>
#include <vector>

#include <CGAL/AABB_traits.h>
#include <CGAL/AABB_tree.h>
#include <CGAL/AABB_triangle_primitive.h>
#include <CGAL/Simple_cartesian.h>

#include "ta/meshing/decimate.hpp"

namespace ta {
namespace {

using Kernel = CGAL::Simple_cartesian<double>;
using Point = Kernel::Point_3;
using TriangleList = std::vector<Kernel::Triangle_3>;
using Primitive = CGAL::AABB_triangle_primitive<Kernel, TriangleList::const_iterator>;
using Tree = CGAL::AABB_tree<CGAL::AABB_traits<Kernel, Primitive>>;

Point toPoint(const Eigen::Vector3f& p) { return {p.x(), p.y(), p.z()}; }

}  // namespace

double measureMaxError(const std::vector<Eigen::Vector3f>& points, const Mesh& mesh) {
  if (points.empty()) return 0.0;
  if (mesh.triangles.empty()) return std::numeric_limits<double>::infinity();
  // Degenerate (collinear) triangles are only their edges: CGAL's triangle
  // distance does not promise anything for them, so they are measured as
  // segments, by brute force (decimation never makes them; input may).
  TriangleList triangles;
  std::vector<Kernel::Segment_3> segments;
  triangles.reserve(mesh.triangles.size());
  for (const auto& t : mesh.triangles) {
    const Point a = toPoint(mesh.vertices_s[t[0]]), b = toPoint(mesh.vertices_s[t[1]]),
                c = toPoint(mesh.vertices_s[t[2]]);
    if (CGAL::collinear(a, b, c)) {
      for (const auto& s : {Kernel::Segment_3(a, b), Kernel::Segment_3(b, c), Kernel::Segment_3(c, a)}) {
        if (!s.is_degenerate()) segments.push_back(s);
      }
      if (a == b && b == c) segments.emplace_back(a, a);
    } else {
      triangles.emplace_back(a, b, c);
    }
  }
  Tree tree(triangles.cbegin(), triangles.cend());
  if (!triangles.empty()) tree.accelerate_distance_queries();
  double worst_sq = 0.0;
  for (const auto& p : points) {
    const Point q = toPoint(p);
    double d = triangles.empty() ? std::numeric_limits<double>::infinity() : tree.squared_distance(q);
    for (const auto& s : segments) {
      d = std::min(d, s.is_degenerate() ? CGAL::squared_distance(q, s.source()) : CGAL::squared_distance(q, s));
    }
    worst_sq = std::max(worst_sq, d);
  }
  return std::sqrt(worst_sq);
}

}  // namespace ta
