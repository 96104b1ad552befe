// Error-bounded decimation by half-edge collapses (decimate.hpp).
//
// Bookkeeping that makes the bound a guarantee rather than a hope:
//  - every removed vertex is an input point that must stay within the bound;
//    it is assigned to one live triangle and its distance to that triangle is
//    kept <= bound. A collapse of v onto u rewrites only the triangles around
//    v, so only the points assigned to them (and v itself) can change: they
//    are re-assigned among the new triangles around u, and the collapse is
//    refused if any of them would end farther than the bound;
//  - a boundary edge remembers the input boundary vertices it replaced; a
//    boundary collapse is refused unless all of them lie within the bound of
//    the new edge. That bounds the move of the outer boundary and of every
//    hole in both directions (the old polyline lies in the bound's tube
//    around the new edge, and so the new edge lies within the bound of it);
//  - a collapse must keep every new triangle facing the sensor (its direction
//    triangle positively oriented on the unit sphere), so the mesh stays a
//    fold-free picture of what the sensor saw, and keep the link condition,
//    so it stays manifold.
// The order of collapses comes from quadric error metrics (Garland and
// Heckbert 1997), which are cheap; the exact check above runs only on the
// collapse about to be taken. A vertex whose every collapse fails waits until
// a neighbouring collapse changes its triangles.
//
// The collapses run in passes (decimate, stripPass): first over strips of
// consecutive vertices, each strip its own Decimator with the vertices of
// the triangles that cross into other strips frozen, so strips share nothing
// they write and run on any number of threads; the strip layout depends on
// the vertex count alone, so the output is the same bytes for any thread
// count. Small strips also keep each Decimator's arrays in the cache. A
// strip pass, then a pass over bands around its seams alone (the vertices
// between them passed through untouched, frozen where they meet a band),
// on large meshes a pass over fewer, larger strips (stripPlan), then one
// pass over the whole mesh with nothing frozen, each starting from
// the points, boundary records and quadrics the one before left: the
// bookkeeping above carries through, so the bound stays a guarantee.
#include "ta/meshing/decimate.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <span>
#include <string>
#include <unordered_map>
#include <vector>

#include <Eigen/Geometry>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "decimate_fans.hpp"
#include "decimate_index.hpp"
#include "decimate_measure.hpp"
#include "decimate_quadric.hpp"
#include "decimate_queue.hpp"
#include "decimate_seed.hpp"
#include "large_vector.hpp"
#include "parallel_chunks.hpp"

namespace ta {
namespace {

using namespace detail;  // the parts split out so far


// Squared distance from p to triangle abc (Ericson, Real-Time Collision
// Detection, 5.1.5), exact up to rounding for any triangle, degenerate ones
// included.
double pointTriangleDistanceSq(const V3& p, const V3& a, const V3& b, const V3& c) {
  const V3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return ap.squaredNorm();
  const V3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return bp.squaredNorm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return (ap - v * ab).squaredNorm();
  }
  const V3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return cp.squaredNorm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return (ap - w * ac).squaredNorm();
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return (bp - w * (c - b)).squaredNorm();
  }
  const double denom = va + vb + vc;
  if (!(std::abs(denom) > 0)) {
    // Degenerate triangle with p "inside" by rounding: fall back to its edges.
    auto seg = [&](const V3& s0, const V3& s1) {
      const V3 d = s1 - s0;
      const double len2 = d.squaredNorm();
      const double t = len2 > 0 ? std::clamp((p - s0).dot(d) / len2, 0.0, 1.0) : 0.0;
      return (p - (s0 + t * d)).squaredNorm();
    };
    return std::min({seg(a, b), seg(b, c), seg(c, a)});
  }
  const double v = vb / denom, w = vc / denom;
  return (ap - ab * v - ac * w).squaredNorm();
}

double pointSegmentDistanceSq(const V3& p, const V3& a, const V3& b) {
  const V3 d = b - a;
  const double len2 = d.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(d) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + t * d)).squaredNorm();
}

enum class VertexState : std::uint8_t { kInterior, kBoundary, kLocked, kDead };

constexpr std::size_t kSmallRing = 255;  // fans classify counts in 8 bits

class Decimator {
 public:
  // The working bound sits a hair under the promised one, so rounding in the
  // independent measurement can never push a point over it.
  Decimator(Mesh& mesh, double bound_m, DecimatorSeed seed)
      : mesh_(mesh),
        bound_sq_(std::pow(bound_m * (1.0 - 1e-6), 2)),
        live_(seed.live > 0 ? seed.live : mesh.vertices_s.size()),
        tris_(mesh.triangles),
        fan_(degrees(mesh, live_)),
        queue_(live_) {
    const std::size_t n = mesh.vertices_s.size();
    assert(live_ <= n);
    hot_.resize(n);
    state_.assign(live_, VertexState::kDead);
    point_next_.assign(n, kNone);
    for (std::size_t i = 0; i < n; ++i) {
      const Eigen::Vector3f& p = mesh.vertices_s[i];
      hot_[i].x = p.x();
      hot_[i].y = p.y();
      hot_[i].z = p.z();
    }
    for (std::size_t i = 0; i < n; ++i) {
      const V3 p = pos(static_cast<std::uint32_t>(i));
      const double len = p.norm();
      const Eigen::Vector3f d = len > 0 ? Eigen::Vector3f((p / len).cast<float>()) : Eigen::Vector3f(1, 0, 0);
      hot_[i].dx = d.x();
      hot_[i].dy = d.y();
      hot_[i].dz = d.z();
    }
    tri_alive_.assign(tris_.size(), 1);
    tri_head_.assign(tris_.size(), kNone);
    mark_.assign(live_, 0);
    frozen_ = std::move(seed.frozen);
    if (!frozen_.empty() && frozen_.size() != live_) frozen_.assign(live_, 0);
    // A triangle that names a vertex twice gives it the same corner twice
    // (its first slot), which keeps that vertex locked (see classify).
    for (std::uint32_t t = 0; t < tris_.size(); ++t) {
      for (const auto v : tris_[t]) fan_.push(v, t << 2 | static_cast<std::uint32_t>(cornerOf(tris_[t], v)));
    }
    // Which way "facing the sensor" turns on the sphere, found once for the
    // whole mesh (facesNegative) so every strip and the last pass agree.
    assert(seed.facing_sign == 1.0 || seed.facing_sign == -1.0);
    facing_sign_ = seed.facing_sign;

    const bool seeded_quadrics = seed.quadrics.size() == live_;
    if (seeded_quadrics) {
      quadric_ = std::move(seed.quadrics);
    } else {
      quadric_.resize(live_);
      for (const auto& t : tris_) {
        const V3 nrm = (pos(t[1]) - pos(t[0])).cross(pos(t[2]) - pos(t[0]));
        const double len = nrm.norm();
        if (!(len > 0)) continue;
        const V3 unit = nrm / len;
        const double d = -unit.dot(pos(t[0]));
        for (const auto v : t) quadric_[v].addPlane(unit, d, 1.0);
      }
    }
    if (seed.used.size() == n) {
      used_ = std::move(seed.used);
    } else {
      used_.assign(n, 0);
      for (std::uint32_t v = 0; v < live_; ++v) used_[v] = !fan_.empty(v);
    }
    for (std::uint32_t v = 0; v < live_; ++v) {
      const bool alive = !fan_.empty(v);
      state_[v] = alive ? classify(v) : VertexState::kDead;
      alive_ += alive;
    }
    for (std::uint32_t v = 0; v < n; ++v) inputs_ += used_[v] != 0;
    // Boundary edges hold their own line in the quadrics (an edge-aligned
    // plane perpendicular to the face) so collapses prefer to keep outlines.
    // (An interior vertex has none: classify found every next to be a prev.)
    // Seeded quadrics have theirs already.
    for (std::uint32_t v = 0; v < live_ && !seeded_quadrics; ++v) {
      if (state_[v] == VertexState::kDead || state_[v] == VertexState::kInterior) continue;
      ring(v, ring_a_);
      for (std::size_t k = 0; k < ring_a_.size(); ++k) {
        if (!ring_a_.hasPrev(ring_a_.next[k])) addBoundaryQuadric(v, ring_a_.next[k], triOf(fan_[v][k]));
      }
    }
    // Q_v(p_v) is read only for collapse targets: live vertices not frozen.
    for (std::uint32_t v = 0; v < live_; ++v) {
      if (state_[v] == VertexState::kInterior || state_[v] == VertexState::kBoundary) {
        hot_[v].self_cost = quadric_[v].eval(pos(v));
      }
    }
    // The earlier pass's removed points, each on the list of its triangle.
    for (const auto& [p, t] : seed.assigned) {
      point_next_[p] = tri_head_[t];
      tri_head_[t] = p;
    }
    between_ = std::move(seed.between);
    // hot_ holds the positions until writeBack puts them back.
    std::vector<Eigen::Vector3f>().swap(mesh_.vertices_s);
  }

  // Collapses until at most target_vertices remain or no collapse keeps the
  // bound. Returns whether the target was reached.
  bool run(std::size_t target_vertices) {
    for (std::uint32_t v = 0; v < live_; ++v) push(v);
    while (alive_ > target_vertices && !queue_.empty()) {
      const std::uint32_t v = queue_.top();
      queue_.remove(v);
      // A refused vertex waits, out of the queue, until its triangles change.
      tryCollapse(v, queue_.onto(v));
    }
    return alive_ <= target_vertices;
  }

  // The vertices some triangle uses: the input points the bound is for.
  std::size_t inputCount() const { return inputs_; }
  // Vertices alive now, and those of them not frozen.
  std::size_t aliveCount() const { return alive_; }
  std::size_t movableCount() const {
    std::size_t n = 0;
    for (std::uint32_t v = 0; v < state_.size(); ++v) n += state_[v] != VertexState::kDead && (frozen_.empty() || !frozen_[v]);
    return n;
  }

  // A strip's result, in its own numbering: the live triangles among the
  // first `own` (the strip's; the rest are seam triangles, which no collapse
  // here can touch: all their vertices are frozen), each removed point with
  // the index in `triangles` of the triangle it is assigned to, the boundary
  // records, and the quadrics of the first `own_vertices` vertices still
  // live, in order, each to where quadric_out(v) points (nowhere: nullptr).
  template <typename QuadricOut>
  void extractStrip(std::size_t own, std::size_t own_vertices, std::vector<Triangle>& triangles,
                    std::vector<std::pair<std::uint32_t, std::uint32_t>>& assigned, BoundaryRecords& between,
                    QuadricOut quadric_out) {
    triangles.clear();
    assigned.clear();
    for (std::size_t t = 0; t < tris_.size(); ++t) {
      assert(t < own || tri_alive_[t]);
      if (t >= own || !tri_alive_[t]) continue;
      const auto index = static_cast<std::uint32_t>(triangles.size());
      triangles.push_back(tris_[t]);
      for (std::uint32_t p = tri_head_[t]; p != kNone; p = point_next_[p]) assigned.emplace_back(p, index);
    }
    between = std::move(between_);
    between_.clear();
    assert(own_vertices <= live_);
    for (std::uint32_t v = 0; v < own_vertices; ++v) {
      if (fan_.empty(v)) continue;
      if (Quadric* q = quadric_out(v)) *q = quadric_[v];
    }
  }

  // Compacts the mesh. `points` receives the input points, in vertex order;
  // `hints`, for each of them, a triangle of the final mesh near it: one of
  // its own if it is kept, else the one its point is assigned to (kNone if
  // none). What only the collapses needed is freed first, so the mesh and
  // these lists are never held on top of it.
  void writeBack(std::vector<Eigen::Vector3f>& points, std::vector<std::uint32_t>& hints) {
    LargeVector<Quadric>().swap(quadric_);
    LargeVector<std::uint64_t>().swap(mark_);
    queue_.release();
    between_.clear();
    std::vector<std::uint32_t> new_index(tris_.size(), kNone);
    std::uint32_t kept = 0;
    for (std::size_t t = 0; t < tris_.size(); ++t) {
      if (tri_alive_[t]) new_index[t] = kept++;
    }
    std::vector<std::uint32_t> near(hot_.size(), kNone);
    for (std::uint32_t t = 0; t < tris_.size(); ++t) {
      if (!tri_alive_[t]) continue;
      for (std::uint32_t p = tri_head_[t]; p != kNone; p = point_next_[p]) near[p] = new_index[t];
    }
    LargeVector<std::uint32_t>().swap(tri_head_);
    LargeVector<std::uint32_t>().swap(point_next_);
    std::vector<VertexState>().swap(state_);
    hints.clear();
    hints.reserve(inputs_);
    points.clear();
    points.reserve(inputs_);
    for (std::uint32_t v = 0; v < hot_.size(); ++v) {
      if (!used_[v]) continue;
      hints.push_back(v >= live_ || fan_.empty(v) ? near[v] : new_index[triOf(fan_[v].front())]);
      points.emplace_back(hot_[v].x, hot_[v].y, hot_[v].z);
    }
    std::vector<std::uint32_t>().swap(near);
    fan_.release();
    for (std::size_t t = 0; t < tris_.size(); ++t) {
      if (tri_alive_[t]) tris_[new_index[t]] = tris_[t];
    }
    tris_.resize(kept);
    // The positions, held in hot_ while the collapses ran, back in the mesh.
    mesh_.vertices_s.resize(hot_.size());
    for (std::size_t v = 0; v < hot_.size(); ++v) mesh_.vertices_s[v] = {hot_[v].x, hot_[v].y, hot_[v].z};
    LargeVector<Hot>().swap(hot_);
    compactVertices(mesh_);
  }

 private:
  static std::vector<std::uint32_t> degrees(const Mesh& mesh, std::size_t live) {
    std::vector<std::uint32_t> degree(live, 0);
    for (const auto& t : mesh.triangles) {
      for (const auto v : t) {
        assert(v < live);
        ++degree[v];
      }
    }
    return degree;
  }

  V3 pos(std::uint32_t v) const { return {hot_[v].x, hot_[v].y, hot_[v].z}; }
  V3 dir(std::uint32_t v) const { return {hot_[v].dx, hot_[v].dy, hot_[v].dz}; }

  double orient(std::uint32_t a, std::uint32_t b, std::uint32_t c) const { return dir(a).dot(dir(b).cross(dir(c))); }

  std::uint32_t nextOf(std::uint32_t corner) const { return tris_[triOf(corner)][nextSlot(slotOf(corner))]; }
  std::uint32_t prevOf(std::uint32_t corner) const { return tris_[triOf(corner)][prevSlot(slotOf(corner))]; }

  // The corners of v's triangles, in fan order: for each, the vertex after
  // and before v in its winding. Directed edge v->next and prev->v belong to
  // that triangle. Kept as two plain arrays: the searches below are over
  // a handful of values.
  struct Ring {
    std::vector<std::uint32_t> next, prev;  // grown to the largest fan seen; n in use
    std::size_t n = 0;
    std::size_t size() const { return n; }
    bool hasNext(std::uint32_t x) const { return std::find(next.begin(), next.begin() + n, x) != next.begin() + n; }
    bool hasPrev(std::uint32_t x) const { return std::find(prev.begin(), prev.begin() + n, x) != prev.begin() + n; }
  };
  void ring(std::uint32_t v, Ring& out) const {
    const auto f = fan_[v];
    if (out.next.size() < f.size()) {
      out.next.resize(2 * f.size());
      out.prev.resize(2 * f.size());
    }
    out.n = f.size();
    for (std::size_t k = 0; k < f.size(); ++k) {
      const Triangle& t = tris_[triOf(f[k])];
      const std::uint32_t s = slotOf(f[k]);
      out.next[k] = t[nextSlot(s)];
      out.prev[k] = t[prevSlot(s)];
    }
  }

  void addBoundaryQuadric(std::uint32_t a, std::uint32_t b, std::uint32_t t) {
    const Triangle& tri = tris_[t];
    const V3 face = (pos(tri[1]) - pos(tri[0])).cross(pos(tri[2]) - pos(tri[0]));
    const V3 edge = pos(b) - pos(a);
    V3 m = edge.cross(face);
    const double len = m.norm();
    if (!(len > 0)) return;
    m /= len;
    const double d = -m.dot(pos(a));
    quadric_[a].addPlane(m, d, 1.0);
    quadric_[b].addPlane(m, d, 1.0);
  }

  // Interior: the triangles around v close into one disk. Boundary: one open
  // fan. Anything else (two fans meeting at v, inconsistent winding) is left
  // as it is. In terms of the corners: locked if two share a next, or a next
  // is the prev of two; interior if every next is some corner's prev and the
  // links close into one cycle; boundary if exactly one next is no prev and
  // one prev no next.
  VertexState classify(std::uint32_t v) {
    if (!frozen_.empty() && frozen_[v]) return fan_.empty(v) ? VertexState::kDead : VertexState::kLocked;
    ring(v, ring_a_);
    const std::size_t n = ring_a_.size();
    if (n == 0) return VertexState::kDead;
    if (n > kSmallRing) return classifyLarge();
    const std::uint32_t* next = ring_a_.next.data();
    const std::uint32_t* prev = ring_a_.prev.data();
    // Per neighbour, in its mark: how often it is a prev (bits 0-7), whether
    // it is a next (bit 8), and the corner it is the prev of (bits 16-31).
    const std::uint64_t stamp = std::uint64_t{freshMark()} << 32;
    const auto tally = [&](std::uint32_t x) -> std::uint32_t {
      const std::uint64_t m = mark_[x];
      return (m & ~std::uint64_t{0xffffffff}) == stamp ? static_cast<std::uint32_t>(m) : 0;
    };
    for (std::size_t k = 0; k < n; ++k) {
      const std::uint32_t t = tally(prev[k]);
      mark_[prev[k]] = stamp | (((t & 0xff) + 1) | static_cast<std::uint32_t>(k) << 16);
    }
    std::uint32_t succ[kSmallRing];  // the corner whose prev is corner k's next
    int out_boundary = 0;
    std::size_t last = 0;  // the corner whose next is no prev, if there is one
    for (std::size_t k = 0; k < n; ++k) {
      const std::uint32_t t = tally(next[k]);
      if ((t & 0x100) != 0 || (t & 0xff) > 1) return VertexState::kLocked;  // a repeated next, or a next twice a prev
      if ((t & 0xff) == 0) {
        ++out_boundary;
        last = k;
      }
      succ[k] = t >> 16;
      mark_[next[k]] = stamp | (t | 0x100);
    }
    if (out_boundary == 0) {
      // Every next is exactly one prev, so the prevs are the nexts: no prev
      // lacks a next either. One closed cycle, not two: following next ->
      // prev links from the first corner must visit every corner before it
      // returns.
      std::size_t steps = 0, at = 0;
      do {
        at = succ[at];
        ++steps;
      } while (at != 0 && steps <= n);
      return steps == n && at == 0 ? VertexState::kInterior : VertexState::kLocked;
    }
    if (out_boundary > 1) return VertexState::kLocked;
    int in_boundary = 0;
    std::size_t first = 0;  // the corner whose prev is no next
    for (std::size_t k = 0; k < n; ++k) {
      if ((tally(prev[k]) & 0x100) == 0) {
        ++in_boundary;
        first = k;
      }
    }
    if (in_boundary != 1) return VertexState::kLocked;
    // One open fan, not an open fan beside closed ones: the chain from the
    // first corner must reach the last through every corner. (A lone triangle
    // hanging off a vertex inside a closed disk would otherwise pass for a
    // boundary, and a collapse along it could leave the triangle's far
    // vertex with no triangle at all.)
    std::size_t steps = 1, at = first;
    while (at != last && steps < n) {
      at = succ[at];
      ++steps;
    }
    return at == last && steps == n ? VertexState::kBoundary : VertexState::kLocked;
  }

  // classify for large fans, the same tests by plain pairs (ring_a_ holds
  // the ring).
  VertexState classifyLarge() const {
    const std::size_t n = ring_a_.size();
    const std::uint32_t* next = ring_a_.next.data();
    const std::uint32_t* prev = ring_a_.prev.data();
    int out_boundary = 0, in_boundary = 0;
    for (std::size_t i = 0; i < n; ++i) {
      int next_as_prev = 0, prev_as_next = 0, next_dup = 0;
      for (std::size_t j = 0; j < n; ++j) {
        next_as_prev += prev[j] == next[i];
        prev_as_next += next[j] == prev[i];
        next_dup += next[j] == next[i];
      }
      if (next_as_prev > 1 || prev_as_next > 1 || next_dup > 1) return VertexState::kLocked;
      out_boundary += next_as_prev == 0;
      in_boundary += prev_as_next == 0;
    }
    if (out_boundary == 0 && in_boundary == 0) {
      std::size_t steps = 0, at = 0;
      do {
        const std::uint32_t x = next[at];
        std::size_t found = n;
        for (std::size_t k = 0; k < n; ++k) {
          if (prev[k] == x) found = k;
        }
        at = found;
        ++steps;
      } while (at != 0 && at != n && steps <= n);
      return steps == n && at == 0 ? VertexState::kInterior : VertexState::kLocked;
    }
    if (out_boundary != 1 || in_boundary != 1) return VertexState::kLocked;
    // One open fan through every corner, as in classify.
    std::size_t at = n;
    for (std::size_t k = 0; k < n; ++k) {
      bool prev_is_next = false;
      for (std::size_t j = 0; j < n; ++j) prev_is_next |= next[j] == prev[k];
      if (!prev_is_next) at = k;
    }
    std::size_t steps = 1;
    for (;;) {
      std::size_t found = n;
      for (std::size_t k = 0; k < n; ++k) {
        if (prev[k] == next[at]) found = k;
      }
      if (found == n) break;
      at = found;
      if (++steps > n) break;
    }
    return steps == n ? VertexState::kBoundary : VertexState::kLocked;
  }

  // Neighbours of v that v may collapse onto, by the cheap rules, cheapest
  // first by the quadric cost.
  void candidates(std::uint32_t v, std::vector<std::pair<double, std::uint32_t>>& out) {
    out.clear();
    if (state_[v] != VertexState::kInterior && state_[v] != VertexState::kBoundary) return;
    ring(v, ring_b_);
    const bool boundary = state_[v] == VertexState::kBoundary;
    for (std::size_t k = 0; k < ring_b_.size(); ++k) {
      for (const std::uint32_t u : {ring_b_.next[k], ring_b_.prev[k]}) {
        if (state_[u] == VertexState::kLocked || state_[u] == VertexState::kDead) continue;
        if (std::any_of(out.begin(), out.end(), [u](const auto& p) { return p.second == u; })) continue;
        // A boundary vertex moves only along its boundary: edge uv must have
        // a triangle on one side only.
        if (boundary && ring_b_.hasNext(u) == ring_b_.hasPrev(u)) continue;
        out.emplace_back(std::max(0.0, quadric_[v].eval(pos(u)) + hot_[u].self_cost), u);
      }
    }
    std::sort(out.begin(), out.end());
  }

  // Queues v under its cheapest collapse, or not at all if it has none.
  // Cost of v -> u: (Q_v + Q_u)(p_u) = Q_v(p_u) + Q_u(p_u).
  void push(std::uint32_t v) {
    if (state_[v] != VertexState::kInterior && state_[v] != VertexState::kBoundary) {
      queue_.remove(v);
      return;
    }
    double best = std::numeric_limits<double>::infinity();
    std::uint32_t best_u = kNone;
    const Quadric& q = quadric_[v];
    const auto consider = [&](std::uint32_t u) {
      if (state_[u] == VertexState::kLocked || state_[u] == VertexState::kDead) return;
      const double cost = q.eval(pos(u)) + hot_[u].self_cost;
      if (cost < best) {
        best = cost;
        best_u = u;
      }
    };
    if (state_[v] == VertexState::kInterior) {
      // Around an interior vertex every neighbour is some corner's next.
      for (const auto corner : fan_[v]) consider(nextOf(corner));
    } else {
      // A boundary vertex moves only along its boundary: onto the next of
      // the corner whose next has no triangle behind it, or the prev of the
      // corner whose prev has none.
      ring(v, ring_b_);
      for (std::size_t k = 0; k < ring_b_.size(); ++k) {
        if (!ring_b_.hasPrev(ring_b_.next[k])) consider(ring_b_.next[k]);
        if (!ring_b_.hasNext(ring_b_.prev[k])) consider(ring_b_.prev[k]);
      }
    }
    if (best_u != kNone) queue_.set(v, best, best_u);
    else queue_.remove(v);
  }

  // push(w) for a neighbour w of a collapse of v onto u, when that
  // collapse changed no vertex's state: only w's candidates v (gone) and u
  // (a new neighbour, or one whose cost changed with Q_u) differ from when
  // w was queued, so unless w's collapse was onto one of them, the best of
  // the rest is still the one queued and only u needs evaluating. The same
  // choice as push(w) but for exact ties, taken by push in fan order.
  void repush(std::uint32_t w, std::uint32_t v, std::uint32_t u) {
    if (w == u || state_[w] != VertexState::kInterior || !queue_.queued(w)) return push(w);
    const std::uint32_t onto = queue_.onto(w);
    if (onto == v || onto == u || state_[onto] == VertexState::kLocked) return push(w);
    if (state_[u] != VertexState::kInterior && state_[u] != VertexState::kBoundary) return;
    const double cost = quadric_[w].eval(pos(u)) + hot_[u].self_cost;
    if (VertexQueue::clampedCost(cost) < queue_.cost(w)) queue_.set(w, cost, u);
  }

  // The queued collapse first; if the exact check refuses it, the others in
  // order of cost.
  bool tryCollapse(std::uint32_t v, std::uint32_t first) {
    if (checkCollapse(v, first)) {
      applyCollapse(v, first);
      return true;
    }
    candidates(v, scratch_candidates_);
    for (const auto& c : scratch_candidates_) {  // nothing below refills it before we return
      if (c.second == first) continue;
      if (checkCollapse(v, c.second)) {
        applyCollapse(v, c.second);
        return true;
      }
    }
    return false;
  }

  // A stamp no mark holds yet: a mark is (stamp << 32) | what its user
  // records, and counts only with the current stamp.
  std::uint32_t freshMark() {
    if (stamp_ == std::numeric_limits<std::uint32_t>::max()) {
      std::fill(mark_.begin(), mark_.end(), 0);
      stamp_ = 0;
    }
    return ++stamp_;
  }

  // Exact test of collapsing v onto u; on success leaves its plan in the
  // scratch members for applyCollapse.
  bool checkCollapse(std::uint32_t v, std::uint32_t u) {
    // Link condition: the common neighbours of u and v are exactly the
    // vertices opposite edge uv. nv_ receives v's distinct neighbours.
    const std::uint64_t stamp = std::uint64_t{freshMark()} << 32;
    const std::uint64_t in_u = stamp | 1, in_v = stamp | 2;  // in_v: already in nv_
    for (const auto corner : fan_[u]) {
      mark_[nextOf(corner)] = in_u;
      mark_[prevOf(corner)] = in_u;
    }
    nv_.clear();
    std::size_t common = 0, shared = 0;
    for (const auto corner : fan_[v]) {
      const std::uint32_t a = nextOf(corner), b = prevOf(corner);
      shared += a == u || b == u;
      for (const std::uint32_t w : {a, b}) {
        if (mark_[w] == in_v) continue;
        common += mark_[w] == in_u && w != v;
        mark_[w] = in_v;
        nv_.push_back(w);
      }
    }
    if (common != shared) return false;

    // The new triangles around u: v's triangles without u, v replaced by u.
    new_tris_.clear();
    for (const auto corner : fan_[v]) {
      const std::uint32_t t = triOf(corner);
      Triangle nt = tris_[t];
      if (nt[0] == u || nt[1] == u || nt[2] == u) {
        // Triangle t dies. Refused if its third vertex would die with it (all
        // its triangles have u and v): that vertex would leave the mesh
        // unmeasured. classify keeps such fans locked; this is the backstop.
        const std::uint32_t w = nt[nextSlot(slotOf(corner))] == u ? nt[prevSlot(slotOf(corner))]
                                                                   : nt[nextSlot(slotOf(corner))];
        if (w != u && w != v && orphaned(w, u, v)) return false;
        continue;
      }
      nt[slotOf(corner)] = u;
      const V3 d0 = dir(nt[0]), d1 = dir(nt[1]), d2 = dir(nt[2]);
      const double o = d0.dot(d1.cross(d2)) * facing_sign_;
      const double e = std::max({(d0 - d1).squaredNorm(), (d1 - d2).squaredNorm(), (d2 - d0).squaredNorm()});
      // Positive with a margin: slivers this thin would flip under rounding.
      if (!(o > 1e-6 * e)) return false;
      new_tris_.push_back({t,
                           {d0.cross(d1) * facing_sign_, d1.cross(d2) * facing_sign_, d2.cross(d0) * facing_sign_},
                           {pos(nt[0]), pos(nt[1]), pos(nt[2])}});
    }
    if (new_tris_.empty()) return false;

    // Every point assigned to v's triangles, and v itself, within the bound.
    points_.clear();
    points_.push_back(v);
    for (const auto corner : fan_[v]) {
      for (std::uint32_t p = tri_head_[triOf(corner)]; p != kNone; p = point_next_[p]) points_.push_back(p);
    }
    assign_.resize(points_.size());
    for (std::size_t i = 0; i < points_.size(); ++i) {
      const std::uint32_t p = points_[i];
      const V3 pp = pos(p);
      const V3 d = dir(p);
      std::size_t best = kNone;
      // First the triangle the point projects into from the sensor: nearly
      // always the nearest, and cheap to find.
      for (std::size_t k = 0; k < new_tris_.size(); ++k) {
        const NewTriangle& nt = new_tris_[k];
        if (nt.edge[0].dot(d) >= 0 && nt.edge[1].dot(d) >= 0 && nt.edge[2].dot(d) >= 0) {
          best = k;
          break;
        }
      }
      double best_sq = std::numeric_limits<double>::infinity();
      if (best != kNone) {
        const NewTriangle& nt = new_tris_[best];
        best_sq = pointTriangleDistanceSq(pp, nt.p[0], nt.p[1], nt.p[2]);
      }
      if (!(best_sq <= bound_sq_)) {
        for (std::size_t k = 0; k < new_tris_.size(); ++k) {
          const NewTriangle& nt = new_tris_[k];
          const double dsq = pointTriangleDistanceSq(pp, nt.p[0], nt.p[1], nt.p[2]);
          if (dsq < best_sq) {
            best_sq = dsq;
            best = k;
          }
        }
        if (!(best_sq <= bound_sq_)) return false;
      }
      assign_[i] = new_tris_[best].id;
    }

    // A boundary collapse replaces edges a->v->b by the chord a->b: the input
    // boundary vertices it stands for must lie within the bound of the chord.
    chord_.active = false;
    if (state_[v] == VertexState::kBoundary) {
      std::uint32_t next = kNone, prev = kNone;
      ring(v, ring_a_);
      for (std::size_t k = 0; k < ring_a_.size(); ++k) {
        if (!ring_a_.hasPrev(ring_a_.next[k])) next = ring_a_.next[k];
        if (!ring_a_.hasNext(ring_a_.prev[k])) prev = ring_a_.prev[k];
      }
      if (next == kNone || prev == kNone || next == prev) return false;
      chord_.active = true;
      chord_.from = u == next ? prev : u;
      chord_.to = u == next ? u : next;
      chord_.between.clear();
      const auto append = [this](std::uint32_t a, std::uint32_t b) {
        const auto it = between_.find(edgeKey(a, b));
        if (it != between_.end()) chord_.between.insert(chord_.between.end(), it->second.begin(), it->second.end());
      };
      append(prev, v);
      chord_.between.push_back(v);
      append(v, next);
      const V3 a = pos(chord_.from);
      const V3 b = pos(chord_.to);
      for (const auto p : chord_.between) {
        if (!(pointSegmentDistanceSq(pos(p), a, b) <= bound_sq_)) {
          chord_.active = false;
          return false;
        }
      }
      chord_.prev = prev;
      chord_.next = next;
    }
    return true;
  }

  // Whether every triangle of w has both u and v: a collapse of v onto u
  // would leave w with none. Such triangles are all {u, v, w}, in one
  // winding or the other, so three or more would repeat a triangle, and a
  // repeated triangle repeats a next in u's and v's rings: classify locks
  // both, and no collapse of v onto u is ever checked. So a fan of three or
  // more answers without its corners being read (a cache miss: nothing else
  // in the check reads w's fan).
  bool orphaned(std::uint32_t w, std::uint32_t u, std::uint32_t v) const {
    if (fan_.size(w) > 2) return false;
    for (const auto corner : fan_[w]) {
      const Triangle& t = tris_[triOf(corner)];
      const bool has_u = t[0] == u || t[1] == u || t[2] == u;
      const bool has_v = t[0] == v || t[1] == v || t[2] == v;
      if (!has_u || !has_v) return false;
    }
    return true;
  }

  void applyCollapse(std::uint32_t v, std::uint32_t u) {
    // The pushes at the end read each neighbour's quadric, two cache lines
    // the check did not touch: ask for them all now, so that the misses
    // overlap each other and the edits below.
    for (const auto w : nv_) {
      __builtin_prefetch(&quadric_[w].q[0]);
      __builtin_prefetch(&quadric_[w].q[9]);
    }
    // Two interior vertices joined under the link condition leave u with a
    // closed disk: its ring is u's and v's rings spliced at the two
    // vertices opposite uv, each of them once (that is the link condition).
    const bool joins_interiors = state_[u] == VertexState::kInterior && state_[v] == VertexState::kInterior;
    // Triangles on edge uv die; the others move from v to u. Only u and the
    // vertices opposite uv can change state (interior, boundary, locked): the
    // others keep their edges, renamed.
    reclassify_.clear();
    reclassify_.push_back(u);
    const VertexState u_was = state_[u];
    // v's fan stays where it is while u's grows, by the triangles that move
    // to u (checkCollapse's new_tris_; the others die, and leave u's fan).
    fan_.reserve(u, new_tris_.size());
    for (const auto corner : fan_[v]) {
      const std::uint32_t t = triOf(corner);
      Triangle& tri = tris_[t];
      tri_head_[t] = kNone;
      if (tri[0] == u || tri[1] == u || tri[2] == u) {
        tri_alive_[t] = 0;
        for (const auto w : tri) {
          if (w == v) continue;
          if (w != u) reclassify_.push_back(w);
          fan_.erase(w, t);
        }
      } else {
        tri[slotOf(corner)] = u;
        fan_.push(u, corner);
      }
    }
    for (std::size_t i = 0; i < points_.size(); ++i) {
      point_next_[points_[i]] = tri_head_[assign_[i]];
      tri_head_[assign_[i]] = points_[i];
    }
    if (chord_.active) {
      between_.erase(edgeKey(chord_.prev, v));
      between_.erase(edgeKey(v, chord_.next));
      auto& slot = between_[edgeKey(chord_.from, chord_.to)];
      slot.swap(chord_.between);
    }
    quadric_[u] += quadric_[v];
    hot_[u].self_cost = quadric_[u].eval(pos(u));
    fan_.clear(v);
    state_[v] = VertexState::kDead;
    --alive_;
    // Whether any vertex's state changed (v's aside): then the neighbours'
    // candidates may have changed beyond v and u, and each is pushed afresh.
    bool states_changed = false;
    for (std::size_t i = 0; i < reclassify_.size(); ++i) {
      const std::uint32_t w = reclassify_[i];
      const VertexState was = i == 0 ? u_was : state_[w];
      if (i == 0 && joins_interiors) {
        assert(classify(w) == VertexState::kInterior);
        continue;
      }
      // An interior vertex opposite uv that lost one triangle keeps a
      // closed ring: its ring was a simple cycle through u and v side by
      // side, the collapse deletes v from it and renames nothing else, so
      // it is a simple cycle still and classify would find it interior.
      if (i > 0 && state_[w] == VertexState::kInterior && fan_[w].size() >= 3 &&
          std::count(reclassify_.begin(), reclassify_.end(), w) == 1) {
        assert(classify(w) == VertexState::kInterior);
        continue;
      }
      state_[w] = classify(w);
      states_changed |= state_[w] != was;
    }

    for (const auto w : nv_) {
      if (state_[w] == VertexState::kDead) continue;
      if (states_changed) push(w);
      else repush(w, v, u);
    }
  }

  struct NewTriangle {
    std::uint32_t id;
    V3 edge[3];  // inward normals of the edges' great circles: p is inside if all dot >= 0
    V3 p[3];     // corner positions
  };
  struct Chord {
    bool active = false;
    std::uint32_t from = kNone, to = kNone;
    std::vector<std::uint32_t> between;
    std::uint32_t prev = kNone, next = kNone;
  };

  Mesh& mesh_;
  double bound_sq_;
  std::size_t live_;  // DecimatorSeed::live: the per-vertex state below covers [0, live_)
  double facing_sign_ = -1.0;
  std::vector<Triangle>& tris_;  // the mesh's own triangles, edited in place
  std::vector<std::uint8_t> tri_alive_;
  LargeVector<std::uint32_t> tri_head_;    // first point assigned to a triangle
  Fans fan_;  // corners around each vertex
  LargeVector<Quadric> quadric_;
  // What the sweep reads of a vertex, side by side in one record (32 bytes,
  // aligned so that it never straddles a cache line, where separate arrays
  // cost a miss each): its position; its unit direction, as float (float
  // rounding, 6e-8, is far below the orientation margin, 1e-6 of a
  // triangle's angular size); and Q_v(p_v), part of every collapse onto v.
  struct alignas(32) Hot {
    float x = 0, y = 0, z = 0;
    float dx = 1, dy = 0, dz = 0;
    double self_cost = 0;
  };
  LargeVector<Hot> hot_;
  std::vector<VertexState> state_;  // beside hot_: 64 vertices a cache line
  // Once a vertex is removed, the next point assigned to the same triangle.
  LargeVector<std::uint32_t> point_next_;
  std::vector<std::uint8_t> used_;  // the input points: vertices some triangle used
  std::vector<std::uint8_t> frozen_;  // per vertex, or empty: DecimatorSeed::frozen
  LargeVector<std::uint64_t> mark_;  // per-vertex scratch marks, see freshMark
  std::uint32_t stamp_ = 0;
  BoundaryRecords between_;  // boundary edge -> replaced vertices
  VertexQueue queue_;
  std::size_t alive_ = 0;
  std::size_t inputs_ = 0;  // vertices some triangle used, before any collapse

  std::vector<std::pair<double, std::uint32_t>> scratch_candidates_;
  Ring ring_a_, ring_b_;
  std::vector<std::uint32_t> reclassify_;
  std::vector<std::uint32_t> nv_;
  std::vector<NewTriangle> new_tris_;
  std::vector<std::uint32_t> points_;
  std::vector<std::uint32_t> assign_;
  Chord chord_;
};

// Which way "facing the sensor" turns on the sphere for the whole mesh
// (DecimatorSeed::facing_sign) is the sign most input triangles have
// (triangulateScan winds them negative; accept either): this is t's vote.
// det(a, b, c) of the positions has the sign of det of the unit directions
// the Decimator uses (each is a positive multiple), so the vote needs no
// normalization; only triangles within rounding of edge-on could vote
// differently, and a mesh of triangulateScan has all one sign.
bool facesNegative(const Mesh& mesh, const Triangle& t) {
  const V3 a = mesh.vertices_s[t[0]].cast<double>(), b = mesh.vertices_s[t[1]].cast<double>(),
           c = mesh.vertices_s[t[2]].cast<double>();
  return a.dot(b.cross(c)) < 0;
}

// A strip pass (decimate) over the mesh of `vertices` and `triangles`, whose
// triangles after it go to `triangles_out` (which may be `triangles`). The
// mesh's vertices are cut into runs of consecutive indices, `begins` (strip s
// is [begins[s], begins[s + 1])), which depend on the vertex count alone, never
// on the thread count. Scans come in raster order, so a run is a band of whole
// rows (all azimuths, a 360-degree pan's wrap-around included): compact in
// memory and in angle, and cut from its neighbours by one row of triangles. A
// triangle with all three vertices in one strip belongs to that strip; the
// others are seam triangles. Each strip is decimated by its own Decimator over
// a sub-mesh of its triangles plus the seam triangles around it, with every
// vertex of a seam triangle frozen. So a collapse of v onto u there (neither
// frozen, so all the triangles of both are the strip's) reads and writes only
// the strip's own triangles, its vertices' quadrics, the points assigned to its
// triangles and the boundary records of its edges; no seam triangle and no
// frozen vertex changes, and strips run side by side without sharing anything
// they write. The sub-mesh also holds, as vertices without triangles, the
// removed points its triangles and records refer to.
//
// Each strip keeps all its frozen vertices and (1 - target_ratio) of its
// other input points, so the seams' share of the removals is left to the
// next pass. `in` carries what earlier passes did (removed points with their
// triangles, boundary records, quadrics; a first pass has none of the three
// and computes the quadrics); triangles_out and the returned seed carry it on:
// the strips' live triangles in strip order, then the seam triangles.
//
// A strip with `active[s]` 0 (active empty: all run) is passed through: its
// vertices are left as they are, its triangles and what they carry kept,
// and the vertices of the seam triangles beside it frozen in its
// neighbours. Later passes run only on bands around the earlier seams.
DecimatorSeed stripPass(const std::vector<Eigen::Vector3f>& vertices, const std::vector<Triangle>& triangles,
                        std::vector<Triangle>& triangles_out, DecimatorSeed in, const std::vector<std::uint32_t>& begins,
                        const std::vector<std::uint8_t>& active, double bound_m, double target_ratio,
                        unsigned threads) {
  const std::size_t n = vertices.size(), strips = begins.size() - 1;
  std::vector<std::uint32_t> strip_of(n);
  for (std::size_t s = 0; s < strips; ++s) std::fill(strip_of.begin() + begins[s], strip_of.begin() + begins[s + 1], s);
  const bool seeded = !in.kept_quadrics.empty();

  std::vector<std::uint8_t> seam(n, 0), alive(n, 0);
  std::vector<std::vector<std::uint32_t>> own(strips), halo(strips);
  std::vector<std::uint32_t> seam_triangles;
  std::vector<std::uint32_t> place(triangles.size());  // index among its strip's own, or kNone: a seam triangle
  for (std::uint32_t t = 0; t < triangles.size(); ++t) {
    const Triangle& tri = triangles[t];
    for (const auto v : tri) alive[v] = 1;
    const std::size_t s0 = strip_of[tri[0]], s1 = strip_of[tri[1]], s2 = strip_of[tri[2]];
    if (s0 == s1 && s1 == s2) {
      place[t] = static_cast<std::uint32_t>(own[s0].size());
      own[s0].push_back(t);
      continue;
    }
    place[t] = kNone;
    seam_triangles.push_back(t);
    for (const auto v : tri) seam[v] = 1;
    halo[s0].push_back(t);
    if (s1 != s0) halo[s1].push_back(t);
    if (s2 != s0 && s2 != s1) halo[s2].push_back(t);
  }
  // What earlier passes left, handed to the strip whose triangles and edges
  // it concerns; the rest (on seam triangles and edges) stays as it is.
  std::vector<std::vector<std::pair<std::uint32_t, std::uint32_t>>> strip_assigned(strips);
  std::vector<std::pair<std::uint32_t, std::uint32_t>> seam_assigned;
  for (const auto& [p, t] : in.assigned) {
    if (place[t] != kNone) strip_assigned[strip_of[triangles[t][0]]].emplace_back(p, place[t]);
    else seam_assigned.emplace_back(p, t);
  }
  std::vector<BoundaryRecords> strip_between(strips);
  BoundaryRecords kept_between;
  for (auto& record : in.between) {
    const auto a = static_cast<std::uint32_t>(record.first >> 32), b = static_cast<std::uint32_t>(record.first);
    if (strip_of[a] == strip_of[b]) strip_between[strip_of[a]].insert(std::move(record));
    else kept_between.insert(std::move(record));
  }
  in.between.clear();
  in.assigned.clear();

  struct StripResult {
    std::vector<Quadric> quadrics;                                  // a first pass's: its live vertices', in order
    std::vector<Triangle> triangles;                                // global vertex indices
    std::vector<std::pair<std::uint32_t, std::uint32_t>> assigned;  // global point, index into triangles
    BoundaryRecords between;                                        // global keys and vertices
  };
  std::vector<StripResult> results(strips);
  const auto work = [&](std::size_t s) {
    StripResult& r = results[s];
    if (own[s].empty() && halo[s].empty()) {  // no live vertex here
      r.between = std::move(strip_between[s]);
      return;
    }
    if (!active.empty() && !active[s]) {
      // Passed through: its points stay on its triangles (indices among its
      // own, as place gave them), its records and quadrics as they are.
      assert(seeded);
      r.triangles.reserve(own[s].size());
      for (const auto t : own[s]) r.triangles.push_back(triangles[t]);
      r.assigned = std::move(strip_assigned[s]);
      r.between = std::move(strip_between[s]);
      return;
    }
    const std::uint32_t begin = begins[s], end = begins[s + 1];
    const auto inside = [&](std::uint32_t v) { return v >= begin && v < end; };
    // The sub-mesh's vertices: the strip's live ones in vertex order, the
    // other strips' vertices of its seam triangles in vertex order (all of
    // them the live ones, DecimatorSeed::live), then the removed points its
    // triangles and records refer to, the strip's and then the others', in
    // vertex order. Later passes' strips are mostly removed points that none
    // refers to: they are left out.
    std::vector<std::uint32_t> ids, outside_live, outside_points;
    std::vector<std::uint32_t> local_of(end - begin, 0);  // first a mark: a removed point referred to
    const auto refer = [&](std::uint32_t v) {
      if (inside(v)) local_of[v - begin] = 1;
      else outside_points.push_back(v);
    };
    for (const auto t : halo[s]) {
      for (const auto v : triangles[t]) {
        if (!inside(v)) outside_live.push_back(v);
      }
    }
    for (const auto& a : strip_assigned[s]) refer(a.first);
    for (const auto& record : strip_between[s]) {
      for (const auto v : record.second) refer(v);
    }
    const auto sortUnique = [](std::vector<std::uint32_t>& list) {
      std::sort(list.begin(), list.end());
      list.erase(std::unique(list.begin(), list.end()), list.end());
    };
    sortUnique(outside_live);
    sortUnique(outside_points);
    for (std::uint32_t v = begin; v < end; ++v) {
      if (alive[v]) {
        local_of[v - begin] = static_cast<std::uint32_t>(ids.size());
        ids.push_back(v);
      }
    }
    const auto count = static_cast<std::uint32_t>(ids.size());
    ids.insert(ids.end(), outside_live.begin(), outside_live.end());
    const auto live_count = static_cast<std::uint32_t>(ids.size());
    for (std::uint32_t v = begin; v < end; ++v) {
      if (!alive[v] && local_of[v - begin] != 0) {
        local_of[v - begin] = static_cast<std::uint32_t>(ids.size());
        ids.push_back(v);
      }
    }
    const auto points_from = static_cast<std::uint32_t>(ids.size());
    ids.insert(ids.end(), outside_points.begin(), outside_points.end());
    const auto rankIn = [](const std::vector<std::uint32_t>& list, std::uint32_t v) {
      const auto at = std::lower_bound(list.begin(), list.end(), v);
      assert(at != list.end() && *at == v);
      return static_cast<std::uint32_t>(at - list.begin());
    };
    const auto localOf = [&](std::uint32_t v) {
      if (inside(v)) return local_of[v - begin];
      return alive[v] ? count + rankIn(outside_live, v) : points_from + rankIn(outside_points, v);
    };
    const auto globalOf = [&](std::uint32_t l) { return ids[l]; };
    const std::size_t local_n = ids.size();
    Mesh local;
    local.vertices_s.reserve(local_n);
    for (const auto v : ids) local.vertices_s.push_back(vertices[v]);
    local.triangles.reserve(own[s].size() + halo[s].size());
    for (const auto& list : {&own[s], &halo[s]}) {
      for (const auto t : *list) {
        const Triangle& tri = triangles[t];
        local.triangles.push_back({localOf(tri[0]), localOf(tri[1]), localOf(tri[2])});
      }
    }
    DecimatorSeed strip_seed;
    strip_seed.facing_sign = in.facing_sign;
    strip_seed.live = live_count;
    strip_seed.frozen.assign(live_count, 1);
    for (std::uint32_t l = 0; l < count; ++l) strip_seed.frozen[l] = seam[ids[l]];
    // Only the strip's live vertices that are not frozen can move or be
    // moved onto, and only their quadrics are read: the others' stay zero
    // here and are not written back.
    const auto movable = [&](std::uint32_t l) { return l < count && !seam[ids[l]]; };
    if (seeded) {
      strip_seed.quadrics.resize(live_count);
      for (std::uint32_t l = 0; l < count; ++l) {
        if (movable(l)) strip_seed.quadrics[l] = in.kept_quadrics[ids[l]];
      }
    }
    strip_seed.assigned = std::move(strip_assigned[s]);
    for (auto& a : strip_seed.assigned) a.first = localOf(a.first);
    for (auto& [key, list] : strip_between[s]) {
      for (auto& v : list) v = localOf(v);
      const auto a = localOf(static_cast<std::uint32_t>(key >> 32)), b = localOf(static_cast<std::uint32_t>(key));
      strip_seed.between.emplace(edgeKey(a, b), std::move(list));
    }
    strip_between[s].clear();

    // Keep every frozen vertex and (1 - target_ratio) of the strip's other
    // input points (removed ones included: earlier passes took those).
    std::size_t inputs = 0, own_alive = 0, frozen = 0;
    for (std::uint32_t v = begin; v < end; ++v) {
      inputs += in.used[v] != 0;
      own_alive += alive[v] != 0;
      frozen += alive[v] && seam[v];
    }
    const auto keep = frozen + static_cast<std::size_t>(std::ceil(
                                   static_cast<double>(inputs - frozen) * (1.0 - target_ratio) - 1e-9));
    Decimator decimator(local, bound_m, std::move(strip_seed));
    if (keep < own_alive) decimator.run(decimator.aliveCount() - own_alive + keep);
    BoundaryRecords between;
    // Seeded quadrics of the vertices that could not change stay as they
    // are (movable above); a first pass hands on all its own.
    decimator.extractStrip(own[s].size(), count, r.triangles, r.assigned, between, [&](std::uint32_t l) -> Quadric* {
      if (!seeded) return &r.quadrics.emplace_back();
      return movable(l) ? &in.kept_quadrics[ids[l]] : nullptr;
    });
    for (auto& tri : r.triangles) {
      for (auto& v : tri) v = globalOf(v);
    }
    for (auto& a : r.assigned) a.first = globalOf(a.first);
    for (auto& [key, list] : between) {
      for (auto& v : list) v = globalOf(v);
      const auto a = globalOf(static_cast<std::uint32_t>(key >> 32)), b = globalOf(static_cast<std::uint32_t>(key));
      r.between.emplace(edgeKey(a, b), std::move(list));
    }
  };

  forEachIndex(strips, threads, work);
#if defined(__GLIBC__)
  // The workers' strips were freed into their own malloc arenas, where the
  // rest of the pipeline (on this thread) cannot reuse them: give them back.
  if (threads > 1 && strips > 1) malloc_trim(0);
#endif

  DecimatorSeed out;
  out.facing_sign = in.facing_sign;
  out.used = std::move(in.used);
  out.kept_quadrics = std::move(in.kept_quadrics);
  out.between = std::move(kept_between);
  if (!seeded) {
    // The strips' live vertices are the mesh's now, each strip's in order
    // and the strips in vertex order: their quadrics concatenate.
    std::size_t count = 0;
    for (const auto& r : results) count += r.quadrics.size();
    LargeVector<Quadric> quadrics;
    quadrics.reserve(count);
    for (auto& r : results) {
      quadrics.insert(quadrics.end(), r.quadrics.begin(), r.quadrics.end());
      std::vector<Quadric>().swap(r.quadrics);
    }
    std::vector<std::uint8_t> live(n, 0);
    for (const auto& r : results) {
      for (const auto& t : r.triangles) {
        for (const auto v : t) live[v] = 1;
      }
    }
    for (const auto t : seam_triangles) {
      for (const auto v : triangles[t]) live[v] = 1;
    }
    out.kept_quadrics.assign(live, std::move(quadrics));
  }
  std::vector<Triangle> merged;
  for (auto& r : results) {
    const auto offset = static_cast<std::uint32_t>(merged.size());
    merged.insert(merged.end(), r.triangles.begin(), r.triangles.end());
    for (const auto& [p, t] : r.assigned) out.assigned.emplace_back(p, offset + t);
    for (auto& record : r.between) out.between.insert(std::move(record));
    r = {};
  }
  // Seam triangles keep their points; place becomes their new index.
  for (const auto t : seam_triangles) {
    place[t] = static_cast<std::uint32_t>(merged.size());
    merged.push_back(triangles[t]);
  }
  for (const auto& [p, t] : seam_assigned) out.assigned.emplace_back(p, place[t]);
  triangles_out = std::move(merged);  // triangles is read no more: it may be triangles_out
  return out;
}

// Strips of about this many vertices: a strip's Decimator (about 200 bytes
// a vertex) then works within the cache, which on one thread makes the
// strips 2-3x faster than one pass over a 500k-point mesh; smaller ones
// leave more seams to the passes after (16384 measured 2-4 % faster than
// 8192 at 500k; 4096 and 32768 slower; docs/BENCHMARKS.md).
constexpr std::size_t kStripVertices = 16384;
constexpr std::size_t kMinStrips = 8;

// A strip pass's layout: strip s is [begins[s], begins[s + 1]); active[s]
// whether it runs (stripPass).
struct StripLayout {
  std::vector<std::uint32_t> begins;
  std::vector<std::uint8_t> active;
};

// Bands [c - half, c + half) around each of `centers` (ascending, inside
// (0, n)), run, and the runs between them passed through. Bands that would
// overlap meet halfway.
StripLayout bandLayout(std::size_t n, const std::vector<std::size_t>& centers, std::size_t half) {
  StripLayout layout;
  const auto cut = [&](std::size_t at, bool run) {
    at = std::min(at, n);
    if (layout.begins.empty() || at > layout.begins.back()) {
      if (at == n) return;
      layout.begins.push_back(static_cast<std::uint32_t>(at));
      layout.active.push_back(run);
    } else {
      layout.active.back() = run;  // an empty run: the new one starts here instead
    }
  };
  cut(0, false);
  for (std::size_t k = 0; k < centers.size(); ++k) {
    const std::size_t c = centers[k];
    const std::size_t lo = k > 0 ? std::max(c - std::min(c, half), (centers[k - 1] + c) / 2) : c - std::min(c, half);
    const std::size_t hi = k + 1 < centers.size() ? std::min(c + half, (c + centers[k + 1]) / 2) : c + half;
    cut(lo, true);
    cut(hi, false);
  }
  layout.begins.push_back(static_cast<std::uint32_t>(n));
  return layout;
}

// The strip passes: about n / kStripVertices strips (at least kMinStrips),
// equal runs; then bands of half a strip centred on the first pass's seams,
// the rest (decimated already, to the target) passed through: the band
// edges run through the middles of the first pass's strips, so the seams
// they leave hold few vertices. Then, if that is fewer strips than the
// first pass, an eighth as many (at least kMinStrips) whole strips, each
// pooling the budget of several first-pass strips, so that rough ones which
// the bound stopped short are made up for by smooth ones near them, in the
// cache rather than in the pass over the whole mesh (decimate), which takes
// what is left. (The bands instead of whole strips in the second pass save
// ~15 % of the decimation's instructions at 31k points; at 500k points,
// leaving out the third pass saves instructions too, but moves its ~24k
// collapses to the whole-mesh pass, which is serial and out of cache:
// slower, on two threads by ~15 %. At 31k the third pass would have the
// first pass's strips again, and gains nothing.)
std::vector<StripLayout> stripPlan(std::size_t n) {
  // `count` equal runs of [0, n) (fewer when n is smaller: no empty run).
  const auto equalRuns = [n](std::size_t count) {
    StripLayout layout;
    layout.begins = {0};
    for (std::size_t s = 1; s <= count; ++s) {
      const std::size_t at = (s * n) / count;
      if (at > layout.begins.back() && at < n) layout.begins.push_back(static_cast<std::uint32_t>(at));
    }
    layout.begins.push_back(static_cast<std::uint32_t>(n));
    return layout;
  };
  const std::size_t fine = std::max(kMinStrips, (n + kStripVertices - 1) / kStripVertices);
  std::vector<StripLayout> plan;
  plan.push_back(equalRuns(fine));
  std::vector<std::size_t> seams;
  for (std::size_t s = 1; s < fine; ++s) seams.push_back((s * n) / fine);
  plan.push_back(bandLayout(n, seams, n / (4 * fine)));
  const std::size_t coarse = std::max(kMinStrips, fine / 8);
  if (coarse < fine) plan.push_back(equalRuns(coarse));
  return plan;
}

// The mesh for the last pass, of `vertices` and `triangles`, renumbered:
// the live vertices (some triangle uses them) first, then the removed input
// points, each in vertex order;
// vertices neither (no input point) are dropped. The seed follows, its
// quadrics cut to the live vertices (DecimatorSeed::live). The live
// vertices keep their order, so the collapses, whose ties go by vertex
// index, and the final mesh (compactVertices) are the same as without it.
void liveFirst(const std::vector<Eigen::Vector3f>& vertices, std::vector<Triangle> triangles, DecimatorSeed& seed,
               Mesh& mesh) {
  const std::size_t n = vertices.size();
  std::vector<std::uint32_t> local_of(n, kNone);
  std::vector<std::uint8_t> alive(n, 0);
  for (const auto& t : triangles) {
    for (const auto v : t) alive[v] = 1;
  }
  std::vector<std::uint32_t> ids;
  for (std::uint32_t v = 0; v < n; ++v) {
    if (alive[v]) {
      local_of[v] = static_cast<std::uint32_t>(ids.size());
      ids.push_back(v);
    }
  }
  const std::size_t live = ids.size();
  for (std::uint32_t v = 0; v < n; ++v) {
    if (!alive[v] && seed.used[v]) {
      local_of[v] = static_cast<std::uint32_t>(ids.size());
      ids.push_back(v);
    }
  }
  mesh.vertices_s.resize(ids.size());
  std::vector<std::uint8_t> used(ids.size());
  for (std::size_t l = 0; l < ids.size(); ++l) {
    mesh.vertices_s[l] = vertices[ids[l]];
    used[l] = seed.used[ids[l]];
  }
  seed.used = std::move(used);
  for (auto& t : triangles) {
    for (auto& v : t) v = local_of[v];
  }
  mesh.triangles = std::move(triangles);
  if (!seed.kept_quadrics.empty()) {
    seed.quadrics.resize(live);
    for (std::size_t l = 0; l < live; ++l) seed.quadrics[l] = seed.kept_quadrics[ids[l]];
    seed.kept_quadrics = {};
  }
  for (auto& a : seed.assigned) a.first = local_of[a.first];
  BoundaryRecords between;
  between.reserve(seed.between.size());
  for (auto& [key, list] : seed.between) {
    for (auto& v : list) v = local_of[v];
    between.emplace(edgeKey(local_of[key >> 32], local_of[static_cast<std::uint32_t>(key)]), std::move(list));
  }
  seed.between = std::move(between);
  seed.frozen.clear();
  seed.live = live;
}

}  // namespace

Status validateDecimationParams(const DecimationParams& params, const std::string& where) {
  if (!std::isfinite(params.target_ratio) || params.target_ratio < 0 || params.target_ratio >= 1) {
    return Error::invalid(where + ".target_ratio", "must be within [0, 1)");
  }
  // Below a micrometre the bound is lost in the rounding of float vertices
  // and of the measurement itself.
  if (!std::isfinite(params.max_error_m) || params.max_error_m < 1e-6 || params.max_error_m > 10) {
    return Error::invalid(where + ".max_error_m", "must be within [1e-6, 10] m");
  }
  if (!std::isfinite(params.reserved_error_m) || params.reserved_error_m < 0 ||
      params.reserved_error_m >= params.max_error_m) {
    return Error::invalid(where + ".reserved_error_m", "must be within [0, max_error_m)");
  }
  if (params.threads < 1 || params.threads > 256) return Error::invalid(where + ".threads", "must be within [1, 256]");
  return {};
}

Result<DecimationReport> decimate(const Mesh& input, Mesh& output, const DecimationParams& params) {
  if (&input == &output) return decimate(output, params);
  output = Mesh{};
  TA_RETURN_IF_ERROR(validateDecimationParams(params));
  // Corners pack a triangle index in 30 bits (triOf), and the fans' array
  // (at most 15 corners a triangle) takes 32-bit offsets: 2^27 triangles is
  // 1.5 GiB of indices, far past any scan.
  if (input.triangles.size() >= (std::size_t{1} << 27) || input.vertices_s.size() >= kNone) {
    return Error::invalid("decimate", "too many triangles or vertices");
  }
  // One walk over the triangles checks them, finds the input points (the
  // vertices some triangle uses) and counts the votes of facesNegative.
  const std::size_t n = input.vertices_s.size();
  std::vector<std::uint8_t> used(n, 0);
  std::size_t negative = 0;
  for (const auto& t : input.triangles) {
    for (const auto v : t) {
      if (v >= n) return Error::invalid("decimate", "a triangle refers to a missing vertex");
      if (!input.vertices_s[v].allFinite()) return Error::invalid("decimate", "a vertex is not finite");
      used[v] = 1;
    }
    negative += facesNegative(input, t);
  }
  DecimationReport report;
  report.bound_m = params.max_error_m - params.reserved_error_m;
  report.triangles_before = input.triangles.size();
  if (input.triangles.empty()) return report;
  // The points the bound is promised for, the vertices some triangle uses,
  // come back from writeBack with a final triangle near each: a start for
  // the measurement.
  std::vector<Eigen::Vector3f> input_points;
  std::vector<std::uint32_t> hints;
  {
    // Strips first, each toward the target with its seams frozen, then the
    // whole mesh with the seams free, from where the strips left it. The
    // strip passes read the input's vertices and write triangles of their
    // own; the last pass's mesh is the output.
    DecimatorSeed seed;
    seed.facing_sign = 2 * negative >= input.triangles.size() ? -1.0 : 1.0;
    seed.used = std::move(used);
    std::vector<Triangle> triangles;
    bool first = true;
    for (const auto& layout : stripPlan(n)) {
      seed = stripPass(input.vertices_s, first ? input.triangles : triangles, triangles, std::move(seed),
                       layout.begins, layout.active, report.bound_m, params.target_ratio, params.threads);
      first = false;
    }
    if (first) triangles = input.triangles;
    liveFirst(input.vertices_s, std::move(triangles), seed, output);
    Decimator decimator(output, report.bound_m, std::move(seed));
    report.vertices_before = decimator.inputCount();
    const auto target_vertices = static_cast<std::size_t>(
        std::ceil(static_cast<double>(report.vertices_before) * (1.0 - params.target_ratio) - 1e-9));
    report.stopped_by_bound = !decimator.run(target_vertices);
    decimator.writeBack(input_points, hints);
  }
  report.vertices_after = output.vertices_s.size();
  report.triangles_after = output.triangles.size();
  report.achieved_ratio =
      1.0 - static_cast<double>(report.vertices_after) / static_cast<double>(report.vertices_before);
  report.measured_max_error_m = measureMaxErrorFrom(input_points, output, hints, params.threads);
  if (!(report.measured_max_error_m <= report.bound_m)) {
    char detail[128];
    std::snprintf(detail, sizeof detail, "measured max error %.9g m exceeds the bound %.9g m",
                  report.measured_max_error_m, report.bound_m);
    return Error::internal("decimate", detail);
  }
  return report;
}

Result<DecimationReport> decimate(Mesh& mesh, const DecimationParams& params) {
  Mesh input = std::move(mesh);
  auto report = decimate(input, mesh, params);
  if (!report.ok()) mesh = std::move(input);
  return report;
}

}  // namespace ta
