// The collapse engine (decimator.hpp): set-up, the topology of a vertex's
// ring, the queue, the exact check of a collapse, its apply step, and the
// write-back. decimate.cpp tells why the bookkeeping keeps the bound.
#include "decimator.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <limits>
#include <utility>
#include <vector>

#include "point_triangle.hpp"

namespace ta::meshing::detail {
namespace {

constexpr std::size_t kSmallRing = 255;  // fans classify counts in 8 bits

// classifyRing for large fans, the same tests by plain pairs.
VertexState classifyLarge(const Ring& ring) {
  const std::size_t n = ring.size();
  const std::uint32_t* next = ring.next.data();
  const std::uint32_t* prev = ring.prev.data();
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

// Decimator::classify by v's ring: up to kSmallRing corners in one pass over
// it with `marks`, more by classifyLarge. In terms of the corners: locked if
// two share a next, or a next is the prev of two; interior if every next is
// some corner's prev and the links close into one cycle; boundary if exactly
// one next is no prev and one prev no next.
VertexState classifyRing(const Ring& ring, Marks& marks) {
  const std::size_t n = ring.size();
  if (n == 0) return VertexState::kDead;
  if (n > kSmallRing) return classifyLarge(ring);
  const std::uint32_t* next = ring.next.data();
  const std::uint32_t* prev = ring.prev.data();
  // Per neighbour, in its mark: how often it is a prev (bits 0-7), whether
  // it is a next (bit 8), and the corner it is the prev of (bits 16-31).
  const std::uint64_t stamp = std::uint64_t{marks.fresh()} << 32;
  const auto tally = [&](std::uint32_t x) -> std::uint32_t {
    const std::uint64_t m = marks[x];
    return (m & ~std::uint64_t{0xffffffff}) == stamp ? static_cast<std::uint32_t>(m) : 0;
  };
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t t = tally(prev[k]);
    marks[prev[k]] = stamp | (((t & 0xff) + 1) | static_cast<std::uint32_t>(k) << 16);
  }
  std::uint32_t succ[kSmallRing];  // the corner whose prev is corner k's next
  int out_boundary = 0;
  std::size_t last = 0;  // the corner whose next is no prev, if there is one
  for (std::size_t k = 0; k < n; ++k) {
    const std::uint32_t t = tally(next[k]);
    if ((t & 0x100) != 0 || (t & 0xff) > 1)
      return VertexState::kLocked;  // a repeated next, or a next twice a prev
    if ((t & 0xff) == 0) {
      ++out_boundary;
      last = k;
    }
    succ[k] = t >> 16;
    marks[next[k]] = stamp | (t | 0x100);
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

}  // namespace

// Set-up ---------------------------------------------------------------------

Decimator::Decimator(Mesh& mesh, double bound_m, DecimatorSeed seed)
    : mesh_(mesh),
      bound_sq_(std::pow(bound_m * (1.0 - 1e-6), 2)),
      surface_sq_(std::pow(std::max(bound_m - kSurfaceMarginM, 0.0), 2)),
      live_(seed.live > 0 ? seed.live : mesh.vertices_s.size()),
      tris_(mesh.triangles),
      fan_(degrees(mesh, live_)),
      queue_(live_) {
  const std::size_t n = mesh.vertices_s.size();
  assert(live_ <= n);
  loadVertices(mesh.vertices_s);
  state_.assign(live_, VertexState::kDead);
  tri_alive_.assign(tris_.size(), 1);
  points_on_.reset(n, tris_.size());
  marks_.reset(live_);
  frozen_ = std::move(seed.frozen);
  cone_check_ = seed.cone_check;
  kept_ = std::move(seed.kept_here);
  if (!kept_.empty() && kept_.size() != live_) kept_.assign(live_, 0);
  cos_max_incidence_ = seed.cos_max_incidence;
  if (cone_check_ && seed.local_edges.offsets.size() == n + 1) edges_ = std::move(seed.local_edges);
  if (!frozen_.empty() && frozen_.size() != live_) frozen_.assign(live_, 0);
  buildFans();
  // Which way "facing the sensor" turns on the sphere, found once for the
  // whole mesh (facesNegative) so every strip and the last pass agree.
  assert(seed.facing_sign == 1.0 || seed.facing_sign == -1.0);
  facing_sign_ = seed.facing_sign;

  const bool seeded_quadrics = seed.quadrics.size() == live_;
  if (seeded_quadrics) {
    quadric_ = std::move(seed.quadrics);
  } else {
    planeQuadrics();
  }
  if (seed.used.size() == n) {
    used_ = std::move(seed.used);
  } else {
    used_.assign(n, 0);
    for (std::uint32_t v = 0; v < live_; ++v) used_[v] = !fan_.empty(v);
  }
  classifyAll();
  for (std::uint32_t v = 0; v < n; ++v) inputs_ += used_[v] != 0;
  // Seeded quadrics have their boundary lines already (boundaryQuadrics).
  if (!seeded_quadrics) boundaryQuadrics();
  // Q_v(p_v) is read only for collapse targets: live vertices not frozen.
  for (std::uint32_t v = 0; v < live_; ++v) {
    if (state_[v] == VertexState::kInterior || state_[v] == VertexState::kBoundary) {
      hot_[v].self_cost = quadric_[v].eval(pos(v));
    }
  }
  // The earlier pass's removed points, each on the list of its triangle.
  for (const auto& [p, t] : seed.assigned) points_on_.add(p, t);
  between_ = std::move(seed.between);
  // hot_ holds the positions until writeBack puts them back.
  std::vector<Eigen::Vector3f>().swap(mesh_.vertices_s);
}

std::vector<std::uint32_t> Decimator::degrees(const Mesh& mesh, std::size_t live) {
  std::vector<std::uint32_t> degree(live, 0);
  for (const auto& t : mesh.triangles) {
    for (const auto v : t) {
      assert(v < live);
      ++degree[v];
    }
  }
  return degree;
}

// hot_: the positions, and the unit directions from the sensor.
void Decimator::loadVertices(const std::vector<Eigen::Vector3f>& vertices) {
  const std::size_t n = vertices.size();
  hot_.resize(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& p = vertices[i];
    hot_[i].x = p.x();
    hot_[i].y = p.y();
    hot_[i].z = p.z();
  }
  for (std::size_t i = 0; i < n; ++i) {
    const V3 p = pos(static_cast<std::uint32_t>(i));
    const double len = p.norm();
    const Eigen::Vector3f d =
        len > 0 ? Eigen::Vector3f((p / len).cast<float>()) : Eigen::Vector3f(1, 0, 0);
    hot_[i].dx = d.x();
    hot_[i].dy = d.y();
    hot_[i].dz = d.z();
  }
}

// Every triangle's corners into the fans of its vertices.
void Decimator::buildFans() {
  // A triangle that names a vertex twice gives it the same corner twice
  // (its first slot), which keeps that vertex locked (see classify).
  for (std::uint32_t t = 0; t < tris_.size(); ++t) {
    for (const auto v : tris_[t])
      fan_.push(v, t << 2 | static_cast<std::uint32_t>(cornerOf(tris_[t], v)));
  }
}

// The quadrics of the face planes, each plane on its three vertices.
void Decimator::planeQuadrics() {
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

// Every live vertex's state, and the count of those alive.
void Decimator::classifyAll() {
  for (std::uint32_t v = 0; v < live_; ++v) {
    const bool alive = !fan_.empty(v);
    state_[v] = alive ? classify(v) : VertexState::kDead;
    alive_ += alive;
  }
}

// Boundary edges hold their own line in the quadrics (an edge-aligned plane
// perpendicular to the face) so collapses prefer to keep outlines. (An
// interior vertex has none: classify found every next to be a prev.)
void Decimator::boundaryQuadrics() {
  for (std::uint32_t v = 0; v < live_; ++v) {
    if (state_[v] == VertexState::kDead || state_[v] == VertexState::kInterior) continue;
    ring(v, ring_a_);
    for (std::size_t k = 0; k < ring_a_.size(); ++k) {
      if (!ring_a_.hasPrev(ring_a_.next[k]))
        addBoundaryQuadric(v, ring_a_.next[k], triOf(fan_[v][k]));
    }
  }
}

void Decimator::addBoundaryQuadric(std::uint32_t a, std::uint32_t b, std::uint32_t t) {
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

// Topology -------------------------------------------------------------------

// Interior: the triangles around v close into one disk. Boundary: one open
// fan. Anything else (two fans meeting at v, inconsistent winding) is left as
// it is; so is a frozen vertex.
VertexState Decimator::classify(std::uint32_t v) {
  if (!frozen_.empty() && frozen_[v])
    return fan_.empty(v) ? VertexState::kDead : VertexState::kLocked;
  ring(v, ring_a_);
  return classifyRing(ring_a_, marks_);
}

// The queue ------------------------------------------------------------------

bool Decimator::run(std::size_t target_vertices) {
  for (std::uint32_t v = 0; v < live_; ++v) push(v);
  while (alive_ > target_vertices && !queue_.empty()) {
    const std::uint32_t v = queue_.top();
    queue_.remove(v);
    // A refused vertex waits, out of the queue, until its triangles change.
    tryCollapse(v, queue_.onto(v));
  }
  return alive_ <= target_vertices;
}

void Decimator::raiseBound(double bound_m) {
  const double bound_sq = std::pow(bound_m * (1.0 - 1e-6), 2);
  assert(bound_sq >= bound_sq_);
  bound_sq_ = bound_sq;
  raised_ = true;
  surface_sq_ = std::pow(std::max(bound_m - kSurfaceMarginM, 0.0), 2);
}

std::size_t Decimator::movableCount() const {
  std::size_t n = 0;
  for (std::uint32_t v = 0; v < state_.size(); ++v)
    n += state_[v] != VertexState::kDead && (frozen_.empty() || !frozen_[v]);
  return n;
}

// Neighbours of v that v may collapse onto, by the cheap rules, cheapest
// first by the quadric cost.
void Decimator::candidates(std::uint32_t v, std::vector<std::pair<double, std::uint32_t>>& out) {
  out.clear();
  if (state_[v] != VertexState::kInterior && state_[v] != VertexState::kBoundary) return;
  if (kept(v)) return;
  ring(v, ring_b_);
  const bool boundary = state_[v] == VertexState::kBoundary;
  for (std::size_t k = 0; k < ring_b_.size(); ++k) {
    for (const std::uint32_t u : {ring_b_.next[k], ring_b_.prev[k]}) {
      if (state_[u] == VertexState::kLocked || state_[u] == VertexState::kDead) continue;
      if (std::any_of(out.begin(), out.end(), [u](const auto& p) { return p.second == u; }))
        continue;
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
void Decimator::push(std::uint32_t v) {
  if ((state_[v] != VertexState::kInterior && state_[v] != VertexState::kBoundary) || kept(v)) {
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
  if (best_u != kNone)
    queue_.set(v, best, best_u);
  else
    queue_.remove(v);
}

// push(w) for a neighbour w of a collapse of v onto u, when that collapse
// changed no vertex's state: only w's candidates v (gone) and u (a new
// neighbour, or one whose cost changed with Q_u) differ from when w was
// queued, so unless w's collapse was onto one of them, the best of the rest
// is still the one queued and only u needs evaluating. The same choice as
// push(w) but for exact ties, taken by push in fan order.
void Decimator::repush(std::uint32_t w, std::uint32_t v, std::uint32_t u) {
  if (w == u || state_[w] != VertexState::kInterior || !queue_.queued(w)) return push(w);
  const std::uint32_t onto = queue_.onto(w);
  if (onto == v || onto == u || state_[onto] == VertexState::kLocked) return push(w);
  if (state_[u] != VertexState::kInterior && state_[u] != VertexState::kBoundary) return;
  const double cost = quadric_[w].eval(pos(u)) + hot_[u].self_cost;
  if (VertexQueue::clampedCost(cost) < queue_.cost(w)) queue_.set(w, cost, u);
}

// The queued collapse first; if the exact check refuses it, the others in
// order of cost.
bool Decimator::tryCollapse(std::uint32_t v, std::uint32_t first) {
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

// The collapse check ---------------------------------------------------------

// Exact test of collapsing v onto u; on success leaves its plan in plan_ for
// applyCollapse.
bool Decimator::checkCollapse(std::uint32_t v, std::uint32_t u) {
  // Each test only answers, so their order changes nothing but the cost:
  // the walks of the new sides and the chord first, as they refuse about
  // as many collapses as the points do for far less than re-filing a fan's
  // points (past the first bound, where a fan holds hundreds, 30 times less).
  return checkLink(v, u) && planTriangles(v, u) && (edges_.empty() || checkCrossings(u)) &&
         checkChord(v, u) && assignPoints(v);
}

// Link condition: the common neighbours of u and v are exactly the vertices
// opposite edge uv. plan_.neighbours receives v's distinct neighbours.
bool Decimator::checkLink(std::uint32_t v, std::uint32_t u) {
  const std::uint64_t stamp = std::uint64_t{marks_.fresh()} << 32;
  const std::uint64_t in_u = stamp | 1, in_v = stamp | 2;  // in_v: already in plan_.neighbours
  for (const auto corner : fan_[u]) {
    marks_[nextOf(corner)] = in_u;
    marks_[prevOf(corner)] = in_u;
  }
  plan_.neighbours.clear();
  std::size_t common = 0, shared = 0;
  for (const auto corner : fan_[v]) {
    const std::uint32_t a = nextOf(corner), b = prevOf(corner);
    shared += a == u || b == u;
    for (const std::uint32_t w : {a, b}) {
      if (marks_[w] == in_v) continue;
      common += marks_[w] == in_u && w != v;
      marks_[w] = in_v;
      plan_.neighbours.push_back(w);
    }
  }
  return common == shared;
}

// The new triangles around u: v's triangles without u, v replaced by u, each
// facing the sensor.
bool Decimator::planTriangles(std::uint32_t v, std::uint32_t u) {
  plan_.new_tris.clear();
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
    const double e =
        std::max({(d0 - d1).squaredNorm(), (d1 - d2).squaredNorm(), (d2 - d0).squaredNorm()});
    // Positive with a margin: slivers this thin would flip under rounding.
    if (!(o > 1e-6 * e)) return false;
    if (cone_check_ && !facesEnough(pos(nt[0]), pos(nt[1]), pos(nt[2]))) return false;
    plan_.new_tris.push_back(
        {t,
         {d0.cross(d1) * facing_sign_, d1.cross(d2) * facing_sign_, d2.cross(d0) * facing_sign_},
         {pos(nt[0]), pos(nt[1]), pos(nt[2])},
         {nt[0], nt[1], nt[2]}});
  }
  return !plan_.new_tris.empty();
}

// Every point assigned to v's triangles, and v itself, within the bound of
// one of the new triangles: its triangle in plan_.assign.
bool Decimator::assignPoints(std::uint32_t v) {
  plan_.points.clear();
  plan_.points.push_back(v);
  for (const auto corner : fan_[v]) {
    points_on_.forEach(triOf(corner), [&](std::uint32_t p) { plan_.points.push_back(p); });
  }
  plan_.assign.resize(plan_.points.size());
  plan_.interior.resize(plan_.new_tris.size());
  std::fill(plan_.interior.begin(), plan_.interior.end(), std::nullopt);
  std::size_t last = kNone;
  for (std::size_t i = 0; i < plan_.points.size(); ++i) {
    const std::uint32_t p = plan_.points[i];
    const V3 pp = pos(p);
    const V3 d = dir(p);
    std::size_t best = kNone;
    // First the triangle the point projects into from the sensor: nearly
    // always the nearest, and cheap to find. Past the first bound (the
    // levels, raised_) the one the point before went to is tried first:
    // points come a triangle at a time, hundreds a triangle there. Where a
    // direction lies on a side two cones share, that may pick the other,
    // as right; the mesh at the first bound keeps the plain order.
    if (raised_ && last < plan_.new_tris.size()) {
      const NewTriangle& nt = plan_.new_tris[last];
      if (nt.edge[0].dot(d) >= 0 && nt.edge[1].dot(d) >= 0 && nt.edge[2].dot(d) >= 0) best = last;
    }
    for (std::size_t k = 0; k < plan_.new_tris.size() && best == kNone; ++k) {
      const NewTriangle& nt = plan_.new_tris[k];
      if (nt.edge[0].dot(d) >= 0 && nt.edge[1].dot(d) >= 0 && nt.edge[2].dot(d) >= 0) best = k;
    }
    last = best;
    double best_sq = std::numeric_limits<double>::infinity();
    if (best != kNone) {
      const NewTriangle& nt = plan_.new_tris[best];
      auto& interior = plan_.interior[best];
      if (!interior) interior.emplace(nt.p);
      if (interior->within(pp, nt.p, bound_sq_)) {
        plan_.assign[i] = nt.id;
        continue;
      }
      best_sq = pointTriangleDistanceSq(pp, nt.p[0], nt.p[1], nt.p[2]);
      // The collapse loop's check for direction (b) (DecimatorSeed::cone_check).
      if (cone_check_ && !(best_sq <= bound_sq_)) return false;
    }
    if (!(best_sq <= bound_sq_)) {
      for (std::size_t k = 0; k < plan_.new_tris.size(); ++k) {
        const NewTriangle& nt = plan_.new_tris[k];
        const double dsq = pointTriangleDistanceSq(pp, nt.p[0], nt.p[1], nt.p[2]);
        if (dsq < best_sq) {
          best_sq = dsq;
          best = k;
        }
      }
      if (!(best_sq <= bound_sq_)) return false;
    }
    plan_.assign[i] = plan_.new_tris[best].id;
  }
  return true;
}

// The collapse loop's check of direction (b) where it most often fails:
// where a reference edge crosses a side of a new triangle, the crossing is a
// corner of the overlay's cells (surface_proof.hpp) over the two reference
// triangles at that edge; it must lie within the bound of the edge, or of
// each of them. Only the sides from u to v's ring that are new need it (the others
// are segments the mesh had, checked when they were made), each walked
// through the reference from u to its far end. A cheap part of the proof,
// not the proof: it keeps the repair after the loop rare; where a walk
// cannot go on (the reference's boundary, a strip's edge) the proof decides.
bool Decimator::checkCrossings(std::uint32_t u) {
  // u's neighbours now: their sides at u are unchanged.
  const std::uint64_t stamp = std::uint64_t{marks_.fresh()} << 32;
  for (const auto corner : fan_[u]) {
    marks_[nextOf(corner)] = stamp;
    marks_[prevOf(corner)] = stamp;
  }
  for (const NewTriangle& nt : plan_.new_tris) {
    for (const std::uint32_t w : nt.v) {
      if (w == u || marks_[w] == stamp) continue;
      marks_[w] = stamp;  // each new side once
      if (!checkSide(u, w)) return false;
    }
  }
  return true;
}

bool Decimator::refAdjacent(std::uint32_t x, std::uint32_t y) const {
  for (const std::uint32_t* e = edges_.begin(x); e != edges_.end(x); ++e) {
    if (*e == y) return true;
  }
  return false;
}

bool Decimator::checkSide(std::uint32_t u, std::uint32_t w) {
  if (refAdjacent(u, w)) return true;  // a reference edge: nothing crosses it
  const V3 a = pos(u), b = pos(w);
  const V3 n = a.cross(b);
  // The start: the reference triangle (u, x, y) whose far edge the side
  // crosses ahead of u, x on the positive side of its plane.
  std::uint32_t x = kNone, y = kNone;
  double sx = 0, sy = 0;
  for (std::uint32_t k = edges_.offsets[u]; k != edges_.offsets[u + 1] && x == kNone; ++k) {
    std::uint32_t p = edges_.neighbours[k], q = edges_.opposite[k];
    if (p == kNone || q == kNone) continue;
    double fp = n.dot(pos(p)), fq = n.dot(pos(q));
    if (fp < 0 && fq > 0) {
      std::swap(p, q);
      std::swap(fp, fq);
    }
    if (!(fp > 0 && fq < 0)) continue;
    const V3 pp = pos(p);
    const V3 z = pp + (fp / (fp - fq)) * (pos(q) - pp);
    if (!(a.cross(z).dot(n) > 0)) continue;
    x = p;
    y = q;
    sx = fp;
    sy = fq;
  }
  std::uint32_t prev = u;
  for (int step = 0; step < 64 && x != kNone; ++step) {
    const V3 px = pos(x), py = pos(y);
    const V3 n_xy = px.cross(py);
    const double along = n_xy.dot(b - a);
    if (along == 0) return true;
    const V3 on_side = a + (-n_xy.dot(a) / along) * (b - a);
    const V3 on_edge = px + (sx / (sx - sy)) * (py - px);
    const bool near = (on_side - on_edge).squaredNorm() <= surface_sq_;
    // Across x-y: the triangle on the far side from prev, if the edge has
    // just two and its corner lies beyond x-y from prev.
    const std::uint32_t o1 = edges_.oppositeOf(x, y), o2 = edges_.oppositeOf(y, x);
    std::uint32_t z = o1 == prev ? o2 : o2 == prev ? o1 : kNone;
    if (z != kNone && !(n_xy.dot(pos(z)) * n_xy.dot(pos(prev)) < 0)) z = kNone;
    // The crossing is a corner of the cells over both triangles at x-y:
    // within the bound of each (seen near edge-on, the point on the side
    // lies along the ray past the edge, near the triangles' planes but far
    // from the edge itself).
    if (!near) {
      if (pointTriangleDistanceSq(on_side, pos(prev), px, py) > surface_sq_) return false;
      if (z != kNone && pointTriangleDistanceSq(on_side, px, py, pos(z)) > surface_sq_)
        return false;
    }
    if (z == kNone || z == w) return true;
    const double fz = n.dot(pos(z));
    if (fz == 0) return true;
    if ((fz > 0) == (sx > 0)) {
      prev = x;
      x = z;
      sx = fz;
    } else {
      prev = y;
      y = z;
      sy = fz;
    }
  }
  return true;
}

// A boundary collapse replaces edges a->v->b by the chord a->b: the input
// boundary vertices it stands for must lie within the bound of the chord.
bool Decimator::checkChord(std::uint32_t v, std::uint32_t u) {
  plan_.chord.active = false;
  if (state_[v] != VertexState::kBoundary) return true;
  std::uint32_t next = kNone, prev = kNone;
  ring(v, ring_a_);
  for (std::size_t k = 0; k < ring_a_.size(); ++k) {
    if (!ring_a_.hasPrev(ring_a_.next[k])) next = ring_a_.next[k];
    if (!ring_a_.hasNext(ring_a_.prev[k])) prev = ring_a_.prev[k];
  }
  if (next == kNone || prev == kNone || next == prev) return false;
  plan_.chord.active = true;
  plan_.chord.from = u == next ? prev : u;
  plan_.chord.to = u == next ? u : next;
  plan_.chord.between.clear();
  const auto append = [this](std::uint32_t a, std::uint32_t b) {
    const auto it = between_.find(edgeKey(a, b));
    if (it != between_.end())
      plan_.chord.between.insert(plan_.chord.between.end(), it->second.begin(), it->second.end());
  };
  append(prev, v);
  plan_.chord.between.push_back(v);
  append(v, next);
  const V3 a = pos(plan_.chord.from);
  const V3 b = pos(plan_.chord.to);
  for (const auto p : plan_.chord.between) {
    if (!(pointSegmentDistanceSq(pos(p), a, b) <= bound_sq_)) {
      plan_.chord.active = false;
      return false;
    }
  }
  plan_.chord.prev = prev;
  plan_.chord.next = next;
  return true;
}

// Whether every triangle of w has both u and v: a collapse of v onto u
// would leave w with none. Such triangles are all {u, v, w}, in one
// winding or the other, so three or more would repeat a triangle, and a
// repeated triangle repeats a next in u's and v's rings: classify locks
// both, and no collapse of v onto u is ever checked. So a fan of three or
// more answers without its corners being read (a cache miss: nothing else
// in the check reads w's fan).
bool Decimator::orphaned(std::uint32_t w, std::uint32_t u, std::uint32_t v) const {
  if (fan_.size(w) > 2) return false;
  for (const auto corner : fan_[w]) {
    const Triangle& t = tris_[triOf(corner)];
    const bool has_u = t[0] == u || t[1] == u || t[2] == u;
    const bool has_v = t[0] == v || t[1] == v || t[2] == v;
    if (!has_u || !has_v) return false;
  }
  return true;
}

// The apply step -------------------------------------------------------------

void Decimator::applyCollapse(std::uint32_t v, std::uint32_t u) {
  // The pushes at the end read each neighbour's quadric, two cache lines
  // the check did not touch: ask for them all now, so that the misses
  // overlap each other and the edits below.
  for (const auto w : plan_.neighbours) {
    __builtin_prefetch(&quadric_[w].q[0]);
    __builtin_prefetch(&quadric_[w].q[9]);
  }
  // Two interior vertices joined under the link condition leave u with a
  // closed disk: its ring is u's and v's rings spliced at the two
  // vertices opposite uv, each of them once (that is the link condition).
  const bool joins_interiors =
      state_[u] == VertexState::kInterior && state_[v] == VertexState::kInterior;
  // Triangles on edge uv die; the others move from v to u. Only u and the
  // vertices opposite uv can change state (interior, boundary, locked): the
  // others keep their edges, renamed.
  reclassify_.clear();
  reclassify_.push_back(u);
  const VertexState u_was = state_[u];
  moveTriangles(v, u);
  filePoints();
  if (plan_.chord.active) applyChord(v);
  quadric_[u] += quadric_[v];
  hot_[u].self_cost = quadric_[u].eval(pos(u));
  fan_.clear(v);
  state_[v] = VertexState::kDead;
  --alive_;
  const bool states_changed = reclassifyAround(joins_interiors, u_was);
  for (const auto w : plan_.neighbours) {
    if (state_[w] == VertexState::kDead) continue;
    if (states_changed)
      push(w);
    else
      repush(w, v, u);
  }
}

// v's triangles: those on edge uv die (their other vertices go on
// reclassify_), the others move to u.
void Decimator::moveTriangles(std::uint32_t v, std::uint32_t u) {
  // v's fan stays where it is while u's grows, by the triangles that move
  // to u (checkCollapse's plan_.new_tris; the others die, and leave u's fan).
  fan_.reserve(u, plan_.new_tris.size());
  for (const auto corner : fan_[v]) {
    const std::uint32_t t = triOf(corner);
    Triangle& tri = tris_[t];
    points_on_.clear(t);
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
}

// The points the check assigned, each on the list of its new triangle.
void Decimator::filePoints() {
  for (std::size_t i = 0; i < plan_.points.size(); ++i)
    points_on_.add(plan_.points[i], plan_.assign[i]);
}

// The chord's records replace those of the two edges it replaces.
void Decimator::applyChord(std::uint32_t v) {
  between_.erase(edgeKey(plan_.chord.prev, v));
  between_.erase(edgeKey(v, plan_.chord.next));
  auto& slot = between_[edgeKey(plan_.chord.from, plan_.chord.to)];
  slot.swap(plan_.chord.between);
}

// The new states of reclassify_ (u first, then the vertices opposite uv).
// Returns whether any changed (v's aside): then the neighbours' candidates
// may have changed beyond v and u, and each is pushed afresh.
bool Decimator::reclassifyAround(bool joins_interiors, VertexState u_was) {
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
  return states_changed;
}

// Write-back -----------------------------------------------------------------

void Decimator::writeBack(std::vector<Eigen::Vector3f>& points, std::vector<std::uint32_t>& hints) {
  releaseCollapseState();
  std::vector<std::uint32_t> new_index(tris_.size(), kNone);
  std::uint32_t kept = 0;
  for (std::size_t t = 0; t < tris_.size(); ++t) {
    if (tri_alive_[t]) new_index[t] = kept++;
  }
  std::vector<std::uint32_t> near = nearTriangles(new_index);
  points_on_.release();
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
  for (std::size_t v = 0; v < hot_.size(); ++v)
    mesh_.vertices_s[v] = {hot_[v].x, hot_[v].y, hot_[v].z};
  LargeVector<Hot>().swap(hot_);
  compactVertices(mesh_);
}

void Decimator::snapshot(Mesh& out, std::vector<Eigen::Vector3f>& points,
                         std::vector<std::uint32_t>& hints) const {
  std::vector<std::uint32_t> new_index(tris_.size(), kNone);
  std::uint32_t kept = 0;
  for (std::size_t t = 0; t < tris_.size(); ++t) {
    if (tri_alive_[t]) new_index[t] = kept++;
  }
  const std::vector<std::uint32_t> near = nearTriangles(new_index);
  hints.clear();
  hints.reserve(inputs_);
  points.clear();
  points.reserve(inputs_);
  for (std::uint32_t v = 0; v < hot_.size(); ++v) {
    if (!used_[v]) continue;
    hints.push_back(v >= live_ || fan_.empty(v) ? near[v] : new_index[triOf(fan_[v].front())]);
    points.emplace_back(hot_[v].x, hot_[v].y, hot_[v].z);
  }
  out = Mesh{};
  out.triangles.reserve(kept);
  for (std::size_t t = 0; t < tris_.size(); ++t) {
    if (tri_alive_[t]) out.triangles.push_back(tris_[t]);
  }
  out.vertices_s.resize(hot_.size());
  for (std::size_t v = 0; v < hot_.size(); ++v)
    out.vertices_s[v] = {hot_[v].x, hot_[v].y, hot_[v].z};
  compactVertices(out);
}

// Frees what only the collapses needed.
void Decimator::releaseCollapseState() {
  LargeVector<Quadric>().swap(quadric_);
  marks_.release();
  edges_ = EdgeLists();
  queue_.release();
  between_.clear();
}

// Per vertex, the final index of the triangle its removed point is assigned
// to (kNone: none).
std::vector<std::uint32_t> Decimator::nearTriangles(
    const std::vector<std::uint32_t>& new_index) const {
  std::vector<std::uint32_t> near(hot_.size(), kNone);
  for (std::uint32_t t = 0; t < tris_.size(); ++t) {
    if (!tri_alive_[t]) continue;
    points_on_.forEach(t, [&](std::uint32_t p) { near[p] = new_index[t]; });
  }
  return near;
}

}  // namespace ta::meshing::detail
