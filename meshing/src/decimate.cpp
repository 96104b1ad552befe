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
#include "ta/meshing/decimate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstring>
#include <limits>
#include <string>
#include <unordered_map>
#include <vector>

#include <Eigen/Geometry>

#include "decimate_measure.hpp"

namespace ta {
namespace {

using V3 = Eigen::Vector3d;
constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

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

// A symmetric 4x4 quadric, upper triangle.
struct Quadric {
  double q[10] = {0, 0, 0, 0, 0, 0, 0, 0, 0, 0};

  void addPlane(const V3& n, double d, double w) {
    q[0] += w * n.x() * n.x();
    q[1] += w * n.x() * n.y();
    q[2] += w * n.x() * n.z();
    q[3] += w * n.x() * d;
    q[4] += w * n.y() * n.y();
    q[5] += w * n.y() * n.z();
    q[6] += w * n.y() * d;
    q[7] += w * n.z() * n.z();
    q[8] += w * n.z() * d;
    q[9] += w * d * d;
  }
  Quadric& operator+=(const Quadric& o) {
    for (int i = 0; i < 10; ++i) q[i] += o.q[i];
    return *this;
  }
  double eval(const V3& p) const {
    const double x = p.x(), y = p.y(), z = p.z();
    return q[0] * x * x + 2 * q[1] * x * y + 2 * q[2] * x * z + 2 * q[3] * x + q[4] * y * y + 2 * q[5] * y * z +
           2 * q[6] * y + q[7] * z * z + 2 * q[8] * z + q[9];
  }
};

enum class VertexState : std::uint8_t { kInterior, kBoundary, kLocked, kDead };

std::uint64_t edgeKey(std::uint32_t a, std::uint32_t b) { return (std::uint64_t{a} << 32) | b; }

int cornerOf(const Triangle& t, std::uint32_t v) { return t[0] == v ? 0 : (t[1] == v ? 1 : (t[2] == v ? 2 : -1)); }

// A min-queue of vertices keyed by their cheapest collapse, one entry per
// vertex (an indexed binary heap): re-keying replaces the old entry instead
// of leaving a stale one behind, which keeps memory at 16 bytes per vertex.
//
// Costs are compared at 3 significant bits (8 steps per factor of two), and
// equal costs in vertex order. Vertices come in the scan's raster order, so
// a run of similar costs is taken as a sweep across the raster, touching
// memory in order instead of at random: on a 500k-point scan that cuts the
// decimation time by a fifth (4.2 s -> 3.4 s), at the same achieved ratio.
// Collapses whose costs differ by under 10 % are no better than each other
// as far as the bound cares (it is checked exactly anyway).
class VertexQueue {
 public:
  explicit VertexQueue(std::size_t n) : key_(n), onto_(n), where_(n, kNone) { heap_.reserve(n); }

  bool empty() const { return heap_.empty(); }
  std::uint32_t top() const { return heap_.front(); }
  std::uint32_t onto(std::uint32_t v) const { return onto_[v]; }

  void set(std::uint32_t v, double cost, std::uint32_t onto) {
    onto_[v] = onto;
    const std::uint64_t key = keyOf(cost, v);
    if (where_[v] == kNone) {
      key_[v] = key;
      where_[v] = static_cast<std::uint32_t>(heap_.size());
      heap_.push_back(v);
      up(where_[v]);
      return;
    }
    const std::uint64_t old = key_[v];
    key_[v] = key;
    if (key < old) up(where_[v]);
    else down(where_[v]);
  }

  void remove(std::uint32_t v) {
    const std::uint32_t i = where_[v];
    if (i == kNone) return;
    where_[v] = kNone;
    const std::uint32_t last = heap_.back();
    heap_.pop_back();
    if (i == heap_.size()) return;
    heap_[i] = last;
    where_[last] = i;
    up(i);
    down(where_[last]);
  }

 private:
  // Non-negative floats order like their bit patterns; the top 12 bits are
  // the exponent and 3 bits of mantissa.
  static std::uint64_t keyOf(double cost, std::uint32_t v) {
    const float c = static_cast<float>(std::clamp(cost, 0.0, 1e30));
    std::uint32_t bits = 0;
    std::memcpy(&bits, &c, sizeof bits);
    return (std::uint64_t{bits >> 20} << 32) | v;
  }
  void place(std::uint32_t i, std::uint32_t v) {
    heap_[i] = v;
    where_[v] = i;
  }
  void up(std::uint32_t i) {
    const std::uint32_t v = heap_[i];
    while (i > 0) {
      const std::uint32_t parent = (i - 1) / 2;
      if (!(key_[v] < key_[heap_[parent]])) break;
      place(i, heap_[parent]);
      i = parent;
    }
    place(i, v);
  }
  void down(std::uint32_t i) {
    const std::uint32_t v = heap_[i];
    const auto n = static_cast<std::uint32_t>(heap_.size());
    for (;;) {
      std::uint32_t child = 2 * i + 1;
      if (child >= n) break;
      if (child + 1 < n && key_[heap_[child + 1]] < key_[heap_[child]]) ++child;
      if (!(key_[heap_[child]] < key_[v])) break;
      place(i, heap_[child]);
      i = child;
    }
    place(i, v);
  }

  std::vector<std::uint64_t> key_;
  std::vector<std::uint32_t> onto_;
  std::vector<std::uint32_t> where_;  // position in heap_, or kNone
  std::vector<std::uint32_t> heap_;
};

class Decimator {
 public:
  // The working bound sits a hair under the promised one, so rounding in the
  // independent measurement can never push a point over it.
  Decimator(Mesh& mesh, double bound_m)
      : mesh_(mesh),
        bound_sq_(std::pow(bound_m * (1.0 - 1e-6), 2)),
        tris_(mesh.triangles),
        queue_(mesh.vertices_s.size()) {
    const std::size_t n = mesh.vertices_s.size();
    dir_.resize(n);
    for (std::size_t i = 0; i < n; ++i) {
      const V3 p = pos(static_cast<std::uint32_t>(i));
      const double len = p.norm();
      dir_[i] = len > 0 ? Eigen::Vector3f((p / len).cast<float>()) : Eigen::Vector3f(1, 0, 0);
    }
    tri_alive_.assign(tris_.size(), 1);
    tri_head_.assign(tris_.size(), kNone);
    point_next_.assign(n, kNone);
    fan_.resize(n);
    {
      // One allocation per fan, with room for the triangles collapses bring.
      std::vector<std::uint32_t> degree(n, 0);
      for (const auto& t : tris_) {
        for (const auto v : t) ++degree[v];
      }
      for (std::size_t v = 0; v < n; ++v) fan_[v].reserve(degree[v] + 4);
    }
    for (std::uint32_t t = 0; t < tris_.size(); ++t) {
      for (const auto v : tris_[t]) fan_[v].push_back(t);
    }
    // Which way "facing the sensor" turns on the sphere: the sign most input
    // triangles have (triangulateScan winds them negative; accept either).
    std::size_t negative = 0;
    for (const auto& t : tris_) negative += orient(t[0], t[1], t[2]) < 0;
    facing_sign_ = 2 * negative >= tris_.size() ? -1.0 : 1.0;

    quadric_.resize(n);
    for (const auto& t : tris_) {
      const V3 nrm = (pos(t[1]) - pos(t[0])).cross(pos(t[2]) - pos(t[0]));
      const double len = nrm.norm();
      if (!(len > 0)) continue;
      const V3 unit = nrm / len;
      const double d = -unit.dot(pos(t[0]));
      for (const auto v : t) quadric_[v].addPlane(unit, d, 1.0);
    }
    state_.resize(n);
    used_.assign(n, 0);
    for (const auto& t : tris_) {
      for (const auto v : t) used_[v] = 1;
    }
    for (std::uint32_t v = 0; v < n; ++v) {
      state_[v] = used_[v] ? classify(v) : VertexState::kDead;
      if (used_[v]) ++alive_;
    }
    // Boundary edges hold their own line in the quadrics (an edge-aligned
    // plane perpendicular to the face) so collapses prefer to keep outlines.
    for (std::uint32_t v = 0; v < n; ++v) {
      if (state_[v] == VertexState::kDead) continue;
      ring(v, ring_a_);
      for (const auto& c : ring_a_) {
        if (!hasPrev(ring_a_, c.next)) addBoundaryQuadric(v, c.next, c.tri);
      }
    }
    self_cost_.resize(n);
    for (std::uint32_t v = 0; v < n; ++v) self_cost_[v] = quadric_[v].eval(pos(v));
  }

  // Collapses until at most target_vertices remain or no collapse keeps the
  // bound. Returns whether the target was reached.
  bool run(std::size_t target_vertices) {
    for (std::uint32_t v = 0; v < dir_.size(); ++v) push(v);
    while (alive_ > target_vertices && !queue_.empty()) {
      const std::uint32_t v = queue_.top();
      queue_.remove(v);
      // A refused vertex waits, out of the queue, until its triangles change.
      tryCollapse(v, queue_.onto(v));
    }
    return alive_ <= target_vertices;
  }


  // Compacts the mesh. `hints` receives, for each vertex some triangle used
  // before (in order), a triangle of the final mesh near it: one of its own
  // if it is kept, else the one its point is assigned to (kNone if none).
  void writeBack(std::vector<std::uint32_t>& hints) {
    std::vector<std::uint32_t> new_index(tris_.size(), kNone);
    std::uint32_t kept = 0;
    for (std::size_t t = 0; t < tris_.size(); ++t) {
      if (tri_alive_[t]) new_index[t] = kept++;
    }
    std::vector<std::uint32_t> near(dir_.size(), kNone);
    for (std::uint32_t t = 0; t < tris_.size(); ++t) {
      if (!tri_alive_[t]) continue;
      for (std::uint32_t p = tri_head_[t]; p != kNone; p = point_next_[p]) near[p] = new_index[t];
    }
    hints.clear();
    for (std::uint32_t v = 0; v < dir_.size(); ++v) {
      if (!used_[v]) continue;
      hints.push_back(fan_[v].empty() ? near[v] : new_index[fan_[v].front()]);
    }
    for (std::size_t t = 0; t < tris_.size(); ++t) {
      if (tri_alive_[t]) tris_[new_index[t]] = tris_[t];
    }
    tris_.resize(kept);
    compactVertices(mesh_);
  }

 private:

  V3 pos(std::uint32_t v) const { return mesh_.vertices_s[v].cast<double>(); }
  V3 dir(std::uint32_t v) const { return dir_[v].cast<double>(); }

  double orient(std::uint32_t a, std::uint32_t b, std::uint32_t c) const { return dir(a).dot(dir(b).cross(dir(c))); }

  // The corners of v's triangles: for each, the vertex after and before v in
  // its winding. Directed edge v->next and prev->v belong to that triangle.
  struct Corner {
    std::uint32_t tri, next, prev;
  };
  void ring(std::uint32_t v, std::vector<Corner>& out) const {
    out.clear();
    for (const auto t : fan_[v]) {
      const int c = cornerOf(tris_[t], v);
      out.push_back({t, tris_[t][(c + 1) % 3], tris_[t][(c + 2) % 3]});
    }
  }
  static bool hasNext(const std::vector<Corner>& r, std::uint32_t x) {
    return std::any_of(r.begin(), r.end(), [x](const Corner& c) { return c.next == x; });
  }
  static bool hasPrev(const std::vector<Corner>& r, std::uint32_t x) {
    return std::any_of(r.begin(), r.end(), [x](const Corner& c) { return c.prev == x; });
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
  // as it is.
  VertexState classify(std::uint32_t v) {
    ring(v, ring_a_);
    const auto& r = ring_a_;
    if (r.empty()) return VertexState::kDead;
    int out_boundary = 0, in_boundary = 0;
    for (const auto& c : r) {
      int next_as_prev = 0, prev_as_next = 0, next_dup = 0;
      for (const auto& d : r) {
        next_as_prev += d.prev == c.next;
        prev_as_next += d.next == c.prev;
        next_dup += d.next == c.next;
      }
      if (next_as_prev > 1 || prev_as_next > 1 || next_dup > 1) return VertexState::kLocked;
      out_boundary += next_as_prev == 0;
      in_boundary += prev_as_next == 0;
    }
    if (out_boundary == 0 && in_boundary == 0) {
      // One closed cycle, not two: following next -> prev links from the
      // first corner must visit every corner before it returns.
      std::size_t steps = 0, at = 0;
      do {
        const std::uint32_t next = r[at].next;
        std::size_t found = r.size();
        for (std::size_t k = 0; k < r.size(); ++k) {
          if (r[k].prev == next) found = k;
        }
        at = found;
        ++steps;
      } while (at != 0 && at != r.size() && steps <= r.size());
      return steps == r.size() && at == 0 ? VertexState::kInterior : VertexState::kLocked;
    }
    if (out_boundary == 1 && in_boundary == 1) return VertexState::kBoundary;
    return VertexState::kLocked;
  }

  // Neighbours of v that v may collapse onto, by the cheap rules, cheapest
  // first by the quadric cost.
  void candidates(std::uint32_t v, std::vector<std::pair<double, std::uint32_t>>& out) {
    out.clear();
    if (state_[v] != VertexState::kInterior && state_[v] != VertexState::kBoundary) return;
    ring(v, ring_b_);
    const bool boundary = state_[v] == VertexState::kBoundary;
    for (const auto& c : ring_b_) {
      for (const std::uint32_t u : {c.next, c.prev}) {
        if (state_[u] == VertexState::kLocked || state_[u] == VertexState::kDead) continue;
        if (std::any_of(out.begin(), out.end(), [u](const auto& p) { return p.second == u; })) continue;
        // A boundary vertex moves only along its boundary: edge uv must have
        // a triangle on one side only.
        if (boundary && hasNext(ring_b_, u) == hasPrev(ring_b_, u)) continue;
        out.emplace_back(std::max(0.0, quadric_[v].eval(pos(u)) + self_cost_[u]), u);
      }
    }
    std::sort(out.begin(), out.end());
  }

  // Queues v under its cheapest collapse, or not at all if it has none.
  // Cost of v -> u: (Q_v + Q_u)(p_u) = Q_v(p_u) + self_cost_[u].
  void push(std::uint32_t v) {
    if (state_[v] != VertexState::kInterior && state_[v] != VertexState::kBoundary) {
      queue_.remove(v);
      return;
    }
    ring(v, ring_b_);
    double best = std::numeric_limits<double>::infinity();
    std::uint32_t best_u = kNone;
    const auto consider = [&](std::uint32_t u) {
      if (state_[u] == VertexState::kLocked || state_[u] == VertexState::kDead) return;
      const double cost = quadric_[v].eval(pos(u)) + self_cost_[u];
      if (cost < best) {
        best = cost;
        best_u = u;
      }
    };
    if (state_[v] == VertexState::kInterior) {
      // Around an interior vertex every neighbour is some corner's next.
      for (const auto& c : ring_b_) consider(c.next);
    } else {
      // A boundary vertex moves only along its boundary: onto the next of
      // the corner whose next has no triangle behind it, or the prev of the
      // corner whose prev has none.
      for (const auto& c : ring_b_) {
        if (!hasPrev(ring_b_, c.next)) consider(c.next);
        if (!hasNext(ring_b_, c.prev)) consider(c.prev);
      }
    }
    if (best_u != kNone) queue_.set(v, std::max(0.0, best), best_u);
    else queue_.remove(v);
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

  // Exact test of collapsing v onto u; on success leaves its plan in the
  // scratch members for applyCollapse.
  bool checkCollapse(std::uint32_t v, std::uint32_t u) {
    // Link condition: the common neighbours of u and v are exactly the
    // vertices opposite edge uv.
    neighbours(v, nv_);
    neighbours(u, nu_);
    std::size_t common = 0;
    for (const auto x : nv_) common += std::find(nu_.begin(), nu_.end(), x) != nu_.end();
    std::size_t shared = 0;
    for (const auto t : fan_[v]) shared += cornerOf(tris_[t], u) >= 0;
    if (common != shared) return false;

    // The new triangles around u: v's triangles without u, v replaced by u.
    new_tris_.clear();
    for (const auto t : fan_[v]) {
      if (cornerOf(tris_[t], u) >= 0) continue;
      Triangle nt = tris_[t];
      nt[static_cast<std::size_t>(cornerOf(nt, v))] = u;
      const double o = orient(nt[0], nt[1], nt[2]) * facing_sign_;
      const double e = std::max({(dir(nt[0]) - dir(nt[1])).squaredNorm(), (dir(nt[1]) - dir(nt[2])).squaredNorm(),
                                 (dir(nt[2]) - dir(nt[0])).squaredNorm()});
      // Positive with a margin: slivers this thin would flip under rounding.
      if (!(o > 1e-6 * e)) return false;
      new_tris_.push_back({t, nt,
                           {dir(nt[0]).cross(dir(nt[1])) * facing_sign_, dir(nt[1]).cross(dir(nt[2])) * facing_sign_,
                            dir(nt[2]).cross(dir(nt[0])) * facing_sign_}});
    }
    if (new_tris_.empty()) return false;

    // Every point assigned to v's triangles, and v itself, within the bound.
    points_.clear();
    points_.push_back(v);
    for (const auto t : fan_[v]) {
      for (std::uint32_t p = tri_head_[t]; p != kNone; p = point_next_[p]) points_.push_back(p);
    }
    assign_.resize(points_.size());
    for (std::size_t i = 0; i < points_.size(); ++i) {
      const std::uint32_t p = points_[i];
      const V3& pp = pos(p);
      std::size_t best = kNone;
      // First the triangle the point projects into from the sensor: nearly
      // always the nearest, and cheap to find.
      for (std::size_t k = 0; k < new_tris_.size(); ++k) {
        const NewTriangle& nt = new_tris_[k];
        const V3 d = dir(p);
        if (nt.edge[0].dot(d) >= 0 && nt.edge[1].dot(d) >= 0 && nt.edge[2].dot(d) >= 0) {
          best = k;
          break;
        }
      }
      double best_sq = std::numeric_limits<double>::infinity();
      if (best != kNone) {
        const Triangle& nt = new_tris_[best].tri;
        best_sq = pointTriangleDistanceSq(pp, pos(nt[0]), pos(nt[1]), pos(nt[2]));
      }
      if (!(best_sq <= bound_sq_)) {
        for (std::size_t k = 0; k < new_tris_.size(); ++k) {
          const Triangle& nt = new_tris_[k].tri;
          const double d = pointTriangleDistanceSq(pp, pos(nt[0]), pos(nt[1]), pos(nt[2]));
          if (d < best_sq) {
            best_sq = d;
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
      for (const auto& c : ring_a_) {
        if (!hasPrev(ring_a_, c.next)) next = c.next;
        if (!hasNext(ring_a_, c.prev)) prev = c.prev;
      }
      if (next == kNone || prev == kNone || next == prev) return false;
      chord_ = {true, u == next ? prev : u, u == next ? u : next, {}};
      const auto append = [this](std::uint32_t a, std::uint32_t b) {
        const auto it = between_.find(edgeKey(a, b));
        if (it != between_.end()) chord_.between.insert(chord_.between.end(), it->second.begin(), it->second.end());
      };
      append(prev, v);
      chord_.between.push_back(v);
      append(v, next);
      const V3& a = pos(chord_.from);
      const V3& b = pos(chord_.to);
      for (const auto p : chord_.between) {
        if (!(pointSegmentDistanceSq(pos(p), a, b) <= bound_sq_)) return false;
      }
      chord_.prev = prev;
      chord_.next = next;
    }
    return true;
  }

  void applyCollapse(std::uint32_t v, std::uint32_t u) {
    // Triangles on edge uv die; the others move from v to u. Only u and the
    // vertices opposite uv can change state (interior, boundary, locked): the
    // others keep their edges, renamed.
    reclassify_.clear();
    reclassify_.push_back(u);
    for (const auto t : fan_[v]) {
      if (cornerOf(tris_[t], u) >= 0) {
        tri_alive_[t] = 0;
        tri_head_[t] = kNone;
        for (const auto w : tris_[t]) {
          if (w == v) continue;
          if (w != u) reclassify_.push_back(w);
          auto& f = fan_[w];
          f.erase(std::find(f.begin(), f.end(), t));
        }
      } else {
        tris_[t][static_cast<std::size_t>(cornerOf(tris_[t], v))] = u;
        tri_head_[t] = kNone;
        fan_[u].push_back(t);
      }
    }
    for (std::size_t i = 0; i < points_.size(); ++i) {
      point_next_[points_[i]] = tri_head_[assign_[i]];
      tri_head_[assign_[i]] = points_[i];
    }
    if (chord_.active) {
      between_.erase(edgeKey(chord_.prev, v));
      between_.erase(edgeKey(v, chord_.next));
      between_[edgeKey(chord_.from, chord_.to)] = std::move(chord_.between);
    }
    quadric_[u] += quadric_[v];
    self_cost_[u] = quadric_[u].eval(pos(u));
    affected_.swap(nv_);
    fan_[v] = {};
    state_[v] = VertexState::kDead;
    --alive_;
    for (const auto w : reclassify_) state_[w] = classify(w);
    for (const auto w : affected_) {
      if (state_[w] != VertexState::kDead) push(w);
    }
  }

  // The distinct neighbours of v; rings are small, so a linear scan beats
  // sorting.
  void neighbours(std::uint32_t v, std::vector<std::uint32_t>& out) const {
    out.clear();
    for (const auto t : fan_[v]) {
      for (const auto w : tris_[t]) {
        if (w != v && std::find(out.begin(), out.end(), w) == out.end()) out.push_back(w);
      }
    }
  }

  struct NewTriangle {
    std::uint32_t id;
    Triangle tri;
    V3 edge[3];  // inward normals of the edges' great circles: p is inside if all dot >= 0
  };
  struct Chord {
    bool active = false;
    std::uint32_t from = kNone, to = kNone;
    std::vector<std::uint32_t> between;
    std::uint32_t prev = kNone, next = kNone;
  };

  Mesh& mesh_;
  double bound_sq_;
  double facing_sign_ = -1.0;
  // Unit directions as float: 12 bytes a vertex, and float rounding (6e-8)
  // is far below the orientation margin (1e-6 of a triangle's angular size).
  std::vector<Eigen::Vector3f> dir_;
  std::vector<Triangle>& tris_;  // the mesh's own triangles, edited in place
  std::vector<std::uint8_t> tri_alive_;
  std::vector<std::uint32_t> tri_head_;    // first point assigned to a triangle
  std::vector<std::uint32_t> point_next_;  // next point on the same triangle
  std::vector<std::vector<std::uint32_t>> fan_;
  std::vector<Quadric> quadric_;
  std::vector<double> self_cost_;  // Q_v(p_v), part of every collapse onto v
  std::vector<VertexState> state_;
  std::vector<std::uint8_t> used_;
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> between_;  // boundary edge -> replaced vertices
  VertexQueue queue_;
  std::size_t alive_ = 0;

  std::vector<std::pair<double, std::uint32_t>> scratch_candidates_;
  std::vector<Corner> ring_a_, ring_b_;
  std::vector<std::uint32_t> reclassify_;
  std::vector<std::uint32_t> affected_;
  std::vector<std::uint32_t> nv_, nu_;
  std::vector<NewTriangle> new_tris_;
  std::vector<std::uint32_t> points_;
  std::vector<std::uint32_t> assign_;
  Chord chord_;
};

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
  return {};
}

Result<DecimationReport> decimate(Mesh& mesh, const DecimationParams& params) {
  TA_RETURN_IF_ERROR(validateDecimationParams(params));
  for (const auto& t : mesh.triangles) {
    for (const auto v : t) {
      if (v >= mesh.vertices_s.size()) return Error::invalid("decimate", "a triangle refers to a missing vertex");
      if (!mesh.vertices_s[v].allFinite()) return Error::invalid("decimate", "a vertex is not finite");
    }
  }
  DecimationReport report;
  report.bound_m = params.max_error_m - params.reserved_error_m;
  report.triangles_before = mesh.triangles.size();
  // The points the bound is promised for: the vertices some triangle uses.
  std::vector<std::uint8_t> used(mesh.vertices_s.size(), 0);
  for (const auto& t : mesh.triangles) {
    for (const auto v : t) used[v] = 1;
  }
  std::vector<Eigen::Vector3f> input_points;
  input_points.reserve(mesh.vertices_s.size());
  for (std::size_t i = 0; i < used.size(); ++i) {
    if (used[i]) input_points.push_back(mesh.vertices_s[i]);
  }
  report.vertices_before = input_points.size();
  if (report.vertices_before == 0) {
    mesh.vertices_s.clear();
    return report;
  }
  const auto target_vertices = static_cast<std::size_t>(
      std::ceil(static_cast<double>(report.vertices_before) * (1.0 - params.target_ratio) - 1e-9));
  std::vector<std::uint32_t> hints;  // a final triangle near each input point: a start for the measurement
  {
    Decimator decimator(mesh, report.bound_m);
    report.stopped_by_bound = !decimator.run(target_vertices);
    decimator.writeBack(hints);
  }
  report.vertices_after = mesh.vertices_s.size();
  report.triangles_after = mesh.triangles.size();
  report.achieved_ratio =
      1.0 - static_cast<double>(report.vertices_after) / static_cast<double>(report.vertices_before);
  report.measured_max_error_m = measureMaxErrorFrom(input_points, mesh, hints);
  if (!(report.measured_max_error_m <= report.bound_m)) {
    char detail[128];
    std::snprintf(detail, sizeof detail, "measured max error %.9g m exceeds the bound %.9g m",
                  report.measured_max_error_m, report.bound_m);
    return Error::internal("decimate", detail);
  }
  return report;
}

}  // namespace ta
