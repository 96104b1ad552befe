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
// assigned it), the kFirst points with the farthest starts are searched
// first, farthest first, so the largest found is soon near the answer; in
// the pass over the rest nearly every point falls under that rule. The
// answer is the same exact maximum either way; the starts only save work.
#include <algorithm>
#include <array>
#include <cmath>
#include <cstdint>
#include <functional>
#include <limits>
#include <optional>
#include <thread>
#include <utility>
#include <vector>

#include "decimate_measure.hpp"
#include "ta/meshing/decimate.hpp"
#include "triangle_bvh.hpp"

namespace ta::meshing {
namespace {

using bvh::Item;
using bvh::Kernel;
using bvh::Point;
using Bvh = bvh::TriangleBvh;

// The points searched first, farthest start first.
constexpr std::size_t kFirst = 256;

Point toPoint(const Eigen::Vector3f& p) {
  return {p.x(), p.y(), p.z()};
}

// The largest over points of the exact distance to the nearest triangle,
// squared. hints: a starting triangle per point, or null to start each point
// from the previous one's nearest.
double maxSquaredError(const std::vector<Eigen::Vector3f>& points, const Mesh& mesh,
                       const std::vector<std::uint32_t>* hints, unsigned threads) {
  std::vector<Item> items;
  items.reserve(mesh.triangles.size());
  for (const auto& t : mesh.triangles) {
    const Point a = toPoint(mesh.vertices_s[t[0]]), b = toPoint(mesh.vertices_s[t[1]]),
                c = toPoint(mesh.vertices_s[t[2]]);
    items.push_back({Kernel::Triangle_3(a, b, c), CGAL::collinear(a, b, c)});
  }
  const auto count = static_cast<std::uint32_t>(items.size());
  // Built at the first search: with good starts few points need one (3 of
  // 31k on a simulated scan), and none may.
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
  // Each point's start distance is its own: they are found on `threads`
  // threads, each over whole runs of points, the same values for any count.
  // No hint: an infinite start, so the point is searched from triangle 0.
  std::vector<double> start_sq(points.size());
  const auto startsOf = [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const std::uint32_t h = (*hints)[i];
      start_sq[i] = h < count ? items[h].squaredDistance(toPoint(points[i]))
                              : std::numeric_limits<double>::infinity();
    }
  };
  const std::size_t workers =
      std::clamp<std::size_t>(threads, 1, std::max<std::size_t>(1, points.size() / 4096));
  std::vector<std::thread> pool;
  for (std::size_t w = 1; w < workers; ++w) {
    pool.emplace_back(startsOf, w * points.size() / workers, (w + 1) * points.size() / workers);
  }
  startsOf(0, points.size() / workers);
  for (auto& t : pool) t.join();
  // A search only from a start above the largest so far (0, a kept vertex,
  // cannot be the maximum; NaN never counts).
  const auto measure = [&](std::uint32_t i) {
    if (!(start_sq[i] > worst)) return;
    const Point p = toPoint(points[i]);
    std::uint32_t hint = (*hints)[i];
    double start = start_sq[i];
    if (hint >= count) {
      hint = 0;
      start = items[0].squaredDistance(p);
      if (!(start > worst)) return;
    }
    worst = std::max(worst, search(p, start, hint, worst));
  };
  // The kFirst farthest starts (a min-heap of them), farthest first, where
  // a heap of all points cost 16 bytes a point and ~30 instructions.
  std::vector<std::pair<double, std::uint32_t>> first;
  first.reserve(kFirst + 1);
  const auto farther = std::greater<std::pair<double, std::uint32_t>>();
  for (std::uint32_t i = 0; i < points.size(); ++i) {
    if (!(start_sq[i] > 0)) continue;  // also keeps NaN out of the heap's order
    if (first.size() == kFirst && start_sq[i] <= first.front().first) continue;
    first.emplace_back(start_sq[i], i);
    std::push_heap(first.begin(), first.end(), farther);
    if (first.size() > kFirst) {
      std::pop_heap(first.begin(), first.end(), farther);
      first.pop_back();
    }
  }
  std::sort_heap(first.begin(), first.end(), farther);
  for (const auto& [start, i] : first) {
    if (start <= worst) break;
    measure(i);
    start_sq[i] = 0;  // done
  }
  for (std::uint32_t i = 0; i < points.size(); ++i) {
    if (start_sq[i] > worst) measure(i);
  }
  return worst;
}

}  // namespace

double measureMaxError(const std::vector<Eigen::Vector3f>& points, const Mesh& mesh) {
  if (points.empty()) return 0.0;
  if (mesh.triangles.empty()) return std::numeric_limits<double>::infinity();
  return std::sqrt(maxSquaredError(points, mesh, nullptr, 1));
}

double measureMaxErrorFrom(const std::vector<Eigen::Vector3f>& points, const Mesh& mesh,
                           const std::vector<std::uint32_t>& hints, unsigned threads) {
  if (points.empty()) return 0.0;
  if (mesh.triangles.empty()) return std::numeric_limits<double>::infinity();
  return std::sqrt(
      maxSquaredError(points, mesh, hints.size() == points.size() ? &hints : nullptr, threads));
}

}  // namespace ta::meshing
