#pragma once
// Private to the decimation: the collapse engine, one pass of error-bounded
// half-edge collapses over a mesh (decimate.cpp tells the bookkeeping that
// makes the bound a guarantee; decimator.cpp does it).

#include <Eigen/Core>
#include <algorithm>
#include <cassert>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <optional>
#include <utility>
#include <vector>

#include "decimate_fans.hpp"
#include "decimate_index.hpp"
#include "decimate_quadric.hpp"
#include "decimate_queue.hpp"
#include "decimate_seed.hpp"
#include "large_vector.hpp"
#include "point_triangle.hpp"
#include "ta/core/mesh.hpp"

namespace ta::meshing::detail {

// What a vertex may do: an interior one (a closed disk of triangles) and a
// boundary one (one open fan) may collapse and be collapsed onto; a locked
// one (anything else, or frozen) stays as it is; a dead one has no triangle.
enum class VertexState : std::uint8_t { kInterior, kBoundary, kLocked, kDead };

// The removed points, each on a list of the live triangle it is assigned to
// (the point it must stay within the bound of): a head per triangle and a
// link per point, so a collapse finds the points of the triangles it
// rewrites without a search, and files them anew without an allocation.
class AssignedPoints {
 public:
  // No point assigned yet, among `points` points and `triangles` triangles.
  void reset(std::size_t points, std::size_t triangles) {
    next_.assign(points, kNone);
    head_.assign(triangles, kNone);
  }
  // Puts p at the front of t's list.
  void add(std::uint32_t p, std::uint32_t t) {
    next_[p] = head_[t];
    head_[t] = p;
  }
  // Empties t's list (its points are filed elsewhere by the caller).
  void clear(std::uint32_t t) { head_[t] = kNone; }
  // Calls f(p) for each point on t's list, the last added first.
  template <typename F>
  void forEach(std::uint32_t t, F f) const {
    for (std::uint32_t p = head_[t]; p != kNone; p = next_[p]) f(p);
  }
  void release() {
    LargeVector<std::uint32_t>().swap(head_);
    LargeVector<std::uint32_t>().swap(next_);
  }

 private:
  LargeVector<std::uint32_t> head_;  // first point assigned to a triangle
  LargeVector<std::uint32_t> next_;  // the next point assigned to the same triangle
};

// The corners of a vertex's triangles, in fan order: for each, the vertex
// after and before it in its winding. Directed edge v->next and prev->v
// belong to that triangle. Kept as two plain arrays: the searches below are
// over a handful of values.
struct Ring {
  std::vector<std::uint32_t> next, prev;  // grown to the largest fan seen; n in use
  std::size_t n = 0;
  std::size_t size() const { return n; }
  bool hasNext(std::uint32_t x) const {
    return std::find(next.begin(), next.begin() + n, x) != next.begin() + n;
  }
  bool hasPrev(std::uint32_t x) const {
    return std::find(prev.begin(), prev.begin() + n, x) != prev.begin() + n;
  }
};

// Per-vertex scratch marks that need no clearing between uses: a mark is
// (stamp << 32) | what its user records, and counts only with the current
// stamp.
class Marks {
 public:
  void reset(std::size_t n) { mark_.assign(n, 0); }
  // A stamp no mark holds yet.
  std::uint32_t fresh() {
    if (stamp_ == std::numeric_limits<std::uint32_t>::max()) {
      std::fill(mark_.begin(), mark_.end(), 0);
      stamp_ = 0;
    }
    return ++stamp_;
  }
  std::uint64_t& operator[](std::uint32_t v) { return mark_[v]; }
  void release() { LargeVector<std::uint64_t>().swap(mark_); }

 private:
  LargeVector<std::uint64_t> mark_;
  std::uint32_t stamp_ = 0;
};

// A strip's result (Decimator::extractStrip): its live triangles, each
// removed point with the index in `triangles` of the triangle it is assigned
// to, and the boundary records.
struct StripPiece {
  std::vector<Triangle> triangles;
  std::vector<std::pair<std::uint32_t, std::uint32_t>> assigned;
  BoundaryRecords between;
};

// One pass of collapses over `mesh` (edited in place) that keeps every input
// point within `bound_m` of the mesh: it takes the cheapest collapse by the
// quadrics that passes the exact check (link condition, facing the sensor,
// points and boundary records within the bound) until the target is met or
// none is left; a vertex whose every collapse fails waits until a
// neighbouring collapse changes its triangles. `seed` carries what earlier
// passes did (decimate.cpp, decimate_strips.cpp).
class Decimator {
 public:
  // The working bound sits a hair under the promised one, so rounding in the
  // independent measurement can never push a point over it.
  Decimator(Mesh& mesh, double bound_m, DecimatorSeed seed);

  // Collapses until at most target_vertices remain or no collapse keeps the
  // bound. Returns whether the target was reached.
  bool run(std::size_t target_vertices);

  // Raises the bound (bound_m at least the one given so far) for a run that
  // continues from where the last one stopped: every point filed on a
  // triangle is within the old bound of it, so within the new one, and the
  // bookkeeping carries on unchanged (the levels of detail, decimate.hpp).
  void raiseBound(double bound_m);

  // The mesh as it stands, compacted as writeBack compacts it, into `out`,
  // with the input points and a hint per point as writeBack gives them;
  // nothing is released, so run may continue after it.
  void snapshot(Mesh& out, std::vector<Eigen::Vector3f>& points,
                std::vector<std::uint32_t>& hints) const;

  // The vertices some triangle uses: the input points the bound is for.
  std::size_t inputCount() const { return inputs_; }
  // Vertices alive now, and those of them not frozen.
  std::size_t aliveCount() const { return alive_; }
  std::size_t movableCount() const;

  // A strip's result, in its own numbering: the live triangles among the
  // first `own` (the strip's; the rest are seam triangles, which no collapse
  // here can touch: all their vertices are frozen), each removed point with
  // the index in `out.triangles` of the triangle it is assigned to, the
  // boundary records, and the quadrics of the first `own_vertices` vertices
  // still live, in order, each to where quadric_out(v) points (nowhere:
  // nullptr).
  template <typename QuadricOut>
  void extractStrip(std::size_t own, std::size_t own_vertices, StripPiece& out,
                    QuadricOut quadric_out) {
    out.triangles.clear();
    out.assigned.clear();
    for (std::size_t t = 0; t < tris_.size(); ++t) {
      assert(t < own || tri_alive_[t]);
      if (t >= own || !tri_alive_[t]) continue;
      const auto index = static_cast<std::uint32_t>(out.triangles.size());
      out.triangles.push_back(tris_[t]);
      points_on_.forEach(static_cast<std::uint32_t>(t),
                         [&](std::uint32_t p) { out.assigned.emplace_back(p, index); });
    }
    out.between = std::move(between_);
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
  void writeBack(std::vector<Eigen::Vector3f>& points, std::vector<std::uint32_t>& hints);

 private:
  // A triangle a collapse would make: the one it rewrites, the inward
  // normals of its edges' great circles (a direction d is inside if every
  // edge[i].dot(d) >= 0) and its corner positions.
  struct NewTriangle {
    std::uint32_t id;
    V3 edge[3];
    V3 p[3];
    std::uint32_t v[3];  // its corners' vertices
  };
  // A boundary collapse's chord from -> to, which replaces edges prev->v
  // and v->next, and the input boundary vertices it stands for.
  struct Chord {
    bool active = false;
    std::uint32_t from = kNone, to = kNone;
    std::vector<std::uint32_t> between;
    std::uint32_t prev = kNone, next = kNone;
  };
  // What checkCollapse found for applyCollapse: v's distinct neighbours, the
  // new triangles, the points to file anew (v and those of v's triangles)
  // with the triangle each goes to, and the chord of a boundary collapse.
  struct CollapsePlan {
    std::vector<std::uint32_t> neighbours;
    std::vector<NewTriangle> new_tris;
    // Per new triangle, its InteriorTest, set up on its first point.
    std::vector<std::optional<InteriorTest>> interior;
    std::vector<std::uint32_t> points;
    std::vector<std::uint32_t> assign;
    Chord chord;
  };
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

  // Set-up (decimator.cpp, "Set-up").
  static std::vector<std::uint32_t> degrees(const Mesh& mesh, std::size_t live);
  void loadVertices(const std::vector<Eigen::Vector3f>& vertices);
  void buildFans();
  void planeQuadrics();
  void classifyAll();
  void boundaryQuadrics();
  void addBoundaryQuadric(std::uint32_t a, std::uint32_t b, std::uint32_t t);

  // Topology (decimator.cpp, "Topology").
  VertexState classify(std::uint32_t v);

  // The queue (decimator.cpp, "The queue").
  void candidates(std::uint32_t v, std::vector<std::pair<double, std::uint32_t>>& out);
  void push(std::uint32_t v);
  void repush(std::uint32_t w, std::uint32_t v, std::uint32_t u);
  bool tryCollapse(std::uint32_t v, std::uint32_t first);

  // The check (decimator.cpp, "The collapse check").
  bool checkCollapse(std::uint32_t v, std::uint32_t u);
  bool checkLink(std::uint32_t v, std::uint32_t u);
  bool planTriangles(std::uint32_t v, std::uint32_t u);
  bool assignPoints(std::uint32_t v);
  bool checkCrossings(std::uint32_t u);
  bool checkSide(std::uint32_t u, std::uint32_t w);
  bool refAdjacent(std::uint32_t x, std::uint32_t y) const;
  bool checkChord(std::uint32_t v, std::uint32_t u);
  bool orphaned(std::uint32_t w, std::uint32_t u, std::uint32_t v) const;

  // The apply step (decimator.cpp, "The apply step").
  void applyCollapse(std::uint32_t v, std::uint32_t u);
  void moveTriangles(std::uint32_t v, std::uint32_t u);
  void filePoints();
  void applyChord(std::uint32_t v);
  bool reclassifyAround(bool joins_interiors, VertexState u_was);

  // Write-back (decimator.cpp, "Write-back").
  void releaseCollapseState();
  std::vector<std::uint32_t> nearTriangles(const std::vector<std::uint32_t>& new_index) const;

  V3 pos(std::uint32_t v) const { return {hot_[v].x, hot_[v].y, hot_[v].z}; }
  V3 dir(std::uint32_t v) const { return {hot_[v].dx, hot_[v].dy, hot_[v].dz}; }
  std::uint32_t nextOf(std::uint32_t corner) const {
    return tris_[triOf(corner)][nextSlot(slotOf(corner))];
  }
  std::uint32_t prevOf(std::uint32_t corner) const {
    return tris_[triOf(corner)][prevSlot(slotOf(corner))];
  }
  // v's ring, into `out`.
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

  Mesh& mesh_;
  double bound_sq_;
  // The surface check works this far under the bound: over the proof's
  // rounding margin (kSurfaceProofRoundingMarginM, 1e-7 m) with room for
  // the two computations' own rounding, so what the loop lets through the
  // proof does not refuse by a hair.
  static constexpr double kSurfaceMarginM = 1e-6;
  double surface_sq_;
  bool raised_ = false;  // raiseBound was called: the levels' runs
  std::size_t live_;     // DecimatorSeed::live: the per-vertex state below covers [0, live_)
  double facing_sign_ = -1.0;
  bool cone_check_ = false;         // DecimatorSeed::cone_check
  std::vector<std::uint8_t> kept_;  // per live vertex, or empty: DecimatorSeed::kept_here
  bool kept(std::uint32_t v) const { return !kept_.empty() && kept_[v]; }
  double cos_max_incidence_ = 0;
  // Whether the triangle abc is seen at no more than the shadow filter's
  // largest incidence (DecimatorSeed::cos_max_incidence), measured as the
  // filter does: its normal against the ray to its centroid.
  bool facesEnough(const V3& a, const V3& b, const V3& c) const {
    const V3 normal = (b - a).cross(c - a), centroid = a + b + c;
    const double scale = normal.norm() * centroid.norm();
    return scale > 0 && std::abs(normal.dot(centroid)) >= cos_max_incidence_ * scale;
  }
  std::vector<Triangle>& tris_;  // the mesh's own triangles, edited in place
  std::vector<std::uint8_t> tri_alive_;
  AssignedPoints points_on_;  // the removed points, by triangle
  Fans fan_;                  // corners around each vertex
  LargeVector<Quadric> quadric_;
  LargeVector<Hot> hot_;
  std::vector<VertexState> state_;    // beside hot_: 64 vertices a cache line
  std::vector<std::uint8_t> used_;    // the input points: vertices some triangle used
  std::vector<std::uint8_t> frozen_;  // per vertex, or empty: DecimatorSeed::frozen
  Marks marks_;                       // per-vertex scratch marks
  EdgeLists edges_;                   // DecimatorSeed::local_edges
  BoundaryRecords between_;           // boundary edge -> replaced vertices
  VertexQueue queue_;
  std::size_t alive_ = 0;
  std::size_t inputs_ = 0;  // vertices some triangle used, before any collapse

  std::vector<std::pair<double, std::uint32_t>> scratch_candidates_;
  Ring ring_a_, ring_b_;
  std::vector<std::uint32_t> reclassify_;
  CollapsePlan plan_;
};

}  // namespace ta::meshing::detail
