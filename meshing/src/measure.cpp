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
#include <thread>
#include <utility>
#include <vector>

#include "decimate_measure.hpp"
#include "ta/meshing/decimate.hpp"
#include "triangle_bvh.hpp"

namespace ta {
namespace {

using bvh::Item;
using bvh::Kernel;
using bvh::Point;
using Bvh = bvh::TriangleBvh;


// Searches done by a plain scan before the tree is built (see
// maxSquaredError): a scan costs ~25 instructions a triangle, the tree ~1000.
constexpr std::size_t kScansBeforeTree = 8;

Point toPoint(const Eigen::Vector3f& p) { return {p.x(), p.y(), p.z()}; }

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
  // With good starts only a handful of points need a search (3 of 31k on a
  // simulated scan): the first kScansBeforeTree go through every triangle,
  // culled by its box, far cheaper than building the tree for them. Past
  // that the tree is built. Either way the search is exact.
  std::optional<Bvh> tree;
  std::vector<bvh::Box> boxes;
  std::size_t scans = 0;
  const auto scan = [&](const Point& p, double best, std::uint32_t& hint, double enough) {
    if (boxes.empty()) {
      boxes.resize(count);
      for (std::uint32_t i = 0; i < count; ++i) {
        const auto& t = items[i].triangle;
        for (int k = 0; k < 3; ++k) {
          boxes[i].lo[k] = std::min({t[0][k], t[1][k], t[2][k]});
          boxes[i].hi[k] = std::max({t[0][k], t[1][k], t[2][k]});
        }
      }
    }
    for (std::uint32_t i = 0; i < count; ++i) {
      if (boxes[i].squaredDistance(p) >= best) continue;
      const double d = items[i].squaredDistance(p);
      if (d < best) {
        best = d;
        hint = i;
        if (best <= enough) return best;
      }
    }
    return best;
  };
  const auto search = [&](const Point& p, double start, std::uint32_t& hint, double enough) {
    if (!tree && scans < kScansBeforeTree) {
      ++scans;
      return scan(p, start, hint, enough);
    }
    if (!tree) {
      std::vector<bvh::Box>().swap(boxes);
      tree.emplace(items);
    }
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
  // Each point's start distance is its own: they are found on `threads`
  // threads, each over whole runs of points, the same values for any count.
  std::vector<double> start_sq(points.size());
  const auto startsOf = [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) {
      const std::uint32_t h = (*hints)[i];
      start_sq[i] = h < count ? items[h].squaredDistance(toPoint(points[i])) : std::numeric_limits<double>::infinity();
    }
  };
  const std::size_t workers = std::clamp<std::size_t>(threads, 1, std::max<std::size_t>(1, points.size() / 4096));
  std::vector<std::thread> pool;
  for (std::size_t w = 1; w < workers; ++w) {
    pool.emplace_back(startsOf, w * points.size() / workers, (w + 1) * points.size() / workers);
  }
  startsOf(0, points.size() / workers);
  for (auto& t : pool) t.join();
  std::vector<std::pair<double, std::uint32_t>> starts;
  starts.reserve(points.size());
  for (std::uint32_t i = 0; i < points.size(); ++i) {
    if (start_sq[i] > 0) starts.emplace_back(start_sq[i], i);  // 0 (a kept vertex) cannot be the maximum; NaN never counts
  }
  std::vector<double>().swap(start_sq);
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
  return std::sqrt(maxSquaredError(points, mesh, nullptr, 1));
}

double measureMaxErrorFrom(const std::vector<Eigen::Vector3f>& points, const Mesh& mesh,
                           const std::vector<std::uint32_t>& hints, unsigned threads) {
  if (points.empty()) return 0.0;
  if (mesh.triangles.empty()) return std::numeric_limits<double>::infinity();
  return std::sqrt(maxSquaredError(points, mesh, hints.size() == points.size() ? &hints : nullptr, threads));
}

}  // namespace ta
