// The strip passes (decimate_strips.hpp): the layouts, one pass over the
// strips of a layout, and the renumbering for the pass over the whole mesh.
#include "decimate_strips.hpp"

#include <algorithm>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <utility>
#include <vector>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "decimate_index.hpp"
#include "decimator.hpp"
#include "parallel_chunks.hpp"

namespace ta::meshing::detail {
namespace {

// Strips of about this many vertices: a strip's Decimator (about 200 bytes
// a vertex) then works within the cache, which on one thread makes the
// strips 2-3x faster than one pass over a 500k-point mesh; smaller ones
// leave more seams to the passes after (16384 measured 2-4 % faster than
// 8192 at 500k; 4096 and 32768 slower; the sweep is in the history of
// docs/BENCHMARKS.md, `git log -p`).
constexpr std::size_t kStripVertices = 16384;
constexpr std::size_t kMinStrips = 8;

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
    const std::size_t lo =
        k > 0 ? std::max(c - std::min(c, half), (centers[k - 1] + c) / 2) : c - std::min(c, half);
    const std::size_t hi =
        k + 1 < centers.size() ? std::min(c + half, (c + centers[k + 1]) / 2) : c + half;
    cut(lo, true);
    cut(hi, false);
  }
  layout.begins.push_back(static_cast<std::uint32_t>(n));
  return layout;
}

// Removed points, each with the index of the triangle it is assigned to.
using Assigned = std::vector<std::pair<std::uint32_t, std::uint32_t>>;

// v's rank in `list`, which is sorted and holds it.
std::uint32_t rankIn(const std::vector<std::uint32_t>& list, std::uint32_t v) {
  const auto at = std::lower_bound(list.begin(), list.end(), v);
  assert(at != list.end() && *at == v);
  return static_cast<std::uint32_t>(at - list.begin());
}

void sortUnique(std::vector<std::uint32_t>& list) {
  std::sort(list.begin(), list.end());
  list.erase(std::unique(list.begin(), list.end()), list.end());
}

// A strip's sub-mesh numbering (StripPassRun::number): the strip's live
// vertices in vertex order, the other strips' vertices of its seam
// triangles in vertex order (all of them the live ones, DecimatorSeed::live),
// then the removed points its triangles and records refer to, the strip's
// and then the others', in vertex order. Later passes' strips are mostly
// removed points that none refers to: they are left out.
struct StripNumbering {
  std::uint32_t begin = 0, end = 0;                         // the strip, [begin, end)
  const std::vector<std::uint8_t>* alive = nullptr;         // per global vertex: on a triangle
  std::vector<std::uint32_t> ids;                           // per local vertex, its global index
  std::vector<std::uint32_t> outside_live, outside_points;  // sorted, global
  std::vector<std::uint32_t> local_of;  // per vertex of the strip, its local index
  std::uint32_t count = 0;              // the strip's live vertices: [0, count)
  std::uint32_t live_count = 0;         // and the seam triangles' others: [count, live_count)
  std::uint32_t points_from = 0;        // the others' removed points: [points_from, ids.size())

  bool inside(std::uint32_t v) const { return v >= begin && v < end; }
  std::uint32_t local(std::uint32_t v) const {
    if (inside(v)) return local_of[v - begin];
    return (*alive)[v] ? count + rankIn(outside_live, v) : points_from + rankIn(outside_points, v);
  }
  std::uint32_t global(std::uint32_t l) const { return ids[l]; }
  // v's local index, or kNone if the strip numbers it not.
  std::uint32_t find(std::uint32_t v) const {
    std::uint32_t l = kNone;
    if (inside(v)) {
      l = local_of[v - begin];
    } else {
      const auto& list = (*alive)[v] ? outside_live : outside_points;
      const auto at = std::lower_bound(list.begin(), list.end(), v);
      if (at != list.end() && *at == v)
        l = static_cast<std::uint32_t>(at - list.begin()) + ((*alive)[v] ? count : points_from);
    }
    return l < ids.size() && ids[l] == v ? l : kNone;
  }
};

// A strip's result, in global numbering; a first pass's also the quadrics
// of its live vertices, in order.
struct StripResult {
  std::vector<Quadric> quadrics;
  StripPiece piece;
};

// How many of a strip's vertices are alive, and how many of them it keeps.
struct StripBudget {
  std::size_t own_alive = 0;
  std::size_t keep = 0;
};

// One stripPass: the partition of the triangles into strips and seams, what
// earlier passes left handed to the strips, and the strips' results, merged
// into the seed for the next pass. runStrip runs on several threads at once,
// each strip writing only its own parts (stripPass tells why that holds).
class StripPassRun {
 public:
  StripPassRun(const StripPassInput& input, DecimatorSeed& in)
      : input_(input),
        in_(in),
        n_(input.vertices.size()),
        strips_(input.layout.begins.size() - 1),
        seeded_(!in.kept_quadrics.empty()) {}

  DecimatorSeed run(std::vector<Triangle>& triangles_out);

 private:
  void partition();
  void handOut();
  void runStrip(std::size_t s);
  void passThrough(std::size_t s, StripResult& r);
  void decimateStrip(std::size_t s, StripResult& r);
  StripNumbering number(std::size_t s) const;
  Mesh subMesh(std::size_t s, const StripNumbering& num) const;
  DecimatorSeed stripSeed(std::size_t s, const StripNumbering& num);
  StripBudget budget(std::size_t s) const;
  DecimatorSeed merge(std::vector<Triangle>& triangles_out);
  void mergeQuadrics(DecimatorSeed& out);

  // Only the strip's live vertices that are not frozen can move or be moved
  // onto, and only their quadrics are read: the others' stay zero in the
  // strip and are not written back.
  bool movable(const StripNumbering& num, std::uint32_t l) const {
    return l < num.count && !seam_[num.ids[l]];
  }

  const StripPassInput& input_;
  DecimatorSeed& in_;
  const std::size_t n_, strips_;
  const bool seeded_;  // a later pass: in_.kept_quadrics holds the quadrics

  std::vector<std::uint32_t> strip_of_;                 // per vertex
  std::vector<std::uint8_t> seam_, alive_;              // per vertex: on a seam triangle, on any
  std::vector<std::vector<std::uint32_t>> own_, halo_;  // per strip: its triangles, its seam ones
  std::vector<std::uint32_t> seam_triangles_;
  std::vector<std::uint32_t> place_;  // index among its strip's own, or kNone: a seam triangle

  std::vector<Assigned> strip_assigned_;  // indices among the strip's own triangles
  Assigned seam_assigned_;
  std::vector<BoundaryRecords> strip_between_;
  BoundaryRecords kept_between_;  // records of seam edges, kept as they are

  std::vector<StripResult> results_;
};

DecimatorSeed StripPassRun::run(std::vector<Triangle>& triangles_out) {
  partition();
  handOut();
  results_.resize(strips_);
  forEachIndex(strips_, input_.threads, [this](std::size_t s) { runStrip(s); });
#if defined(__GLIBC__)
  // The workers' strips were freed into their own malloc arenas, where the
  // rest of the pipeline (on this thread) cannot reuse them: give them back.
  if (input_.threads > 1 && strips_ > 1) malloc_trim(0);
#endif
  return merge(triangles_out);
}

// Each triangle to the strip that holds all its vertices, or to the seams.
void StripPassRun::partition() {
  const std::vector<std::uint32_t>& begins = input_.layout.begins;
  const std::vector<Triangle>& triangles = input_.triangles;
  strip_of_.resize(n_);
  for (std::size_t s = 0; s < strips_; ++s) {
    std::fill(strip_of_.begin() + begins[s], strip_of_.begin() + begins[s + 1], s);
  }
  seam_.assign(n_, 0);
  alive_.assign(n_, 0);
  own_.resize(strips_);
  halo_.resize(strips_);
  place_.resize(triangles.size());
  for (std::uint32_t t = 0; t < triangles.size(); ++t) {
    const Triangle& tri = triangles[t];
    for (const auto v : tri) alive_[v] = 1;
    const std::size_t s0 = strip_of_[tri[0]], s1 = strip_of_[tri[1]], s2 = strip_of_[tri[2]];
    if (s0 == s1 && s1 == s2) {
      place_[t] = static_cast<std::uint32_t>(own_[s0].size());
      own_[s0].push_back(t);
      continue;
    }
    place_[t] = kNone;
    seam_triangles_.push_back(t);
    for (const auto v : tri) seam_[v] = 1;
    halo_[s0].push_back(t);
    if (s1 != s0) halo_[s1].push_back(t);
    if (s2 != s0 && s2 != s1) halo_[s2].push_back(t);
  }
}

// What earlier passes left, handed to the strip whose triangles and edges it
// concerns; the rest (on seam triangles and edges) stays as it is.
void StripPassRun::handOut() {
  strip_assigned_.resize(strips_);
  for (const auto& [p, t] : in_.assigned) {
    if (place_[t] != kNone) {
      strip_assigned_[strip_of_[input_.triangles[t][0]]].emplace_back(p, place_[t]);
    } else {
      seam_assigned_.emplace_back(p, t);
    }
  }
  strip_between_.resize(strips_);
  for (auto& record : in_.between) {
    const auto a = static_cast<std::uint32_t>(record.first >> 32),
               b = static_cast<std::uint32_t>(record.first);
    if (strip_of_[a] == strip_of_[b])
      strip_between_[strip_of_[a]].insert(std::move(record));
    else
      kept_between_.insert(std::move(record));
  }
  in_.between.clear();
  in_.assigned.clear();
}

void StripPassRun::runStrip(std::size_t s) {
  StripResult& r = results_[s];
  if (own_[s].empty() && halo_[s].empty()) {  // no live vertex here
    r.piece.between = std::move(strip_between_[s]);
    return;
  }
  const std::vector<std::uint8_t>& active = input_.layout.active;
  if (!active.empty() && !active[s]) return passThrough(s, r);
  decimateStrip(s, r);
}

// Its points stay on its triangles (indices among its own, as place_ gave
// them), its records and quadrics as they are.
void StripPassRun::passThrough(std::size_t s, StripResult& r) {
  assert(seeded_);
  r.piece.triangles.reserve(own_[s].size());
  for (const auto t : own_[s]) r.piece.triangles.push_back(input_.triangles[t]);
  r.piece.assigned = std::move(strip_assigned_[s]);
  r.piece.between = std::move(strip_between_[s]);
}

void StripPassRun::decimateStrip(std::size_t s, StripResult& r) {
  const StripNumbering num = number(s);
  Mesh local = subMesh(s, num);
  DecimatorSeed strip_seed = stripSeed(s, num);
  const StripBudget budget_s = budget(s);
  Decimator decimator(local, input_.bound_m, std::move(strip_seed));
  if (budget_s.keep < budget_s.own_alive) {
    decimator.run(decimator.aliveCount() - budget_s.own_alive + budget_s.keep);
  }
  // Seeded quadrics of the vertices that could not change stay as they are
  // (movable); a first pass hands on all its own.
  StripPiece& piece = r.piece;
  decimator.extractStrip(own_[s].size(), num.count, piece, [&](std::uint32_t l) -> Quadric* {
    if (!seeded_) return &r.quadrics.emplace_back();
    return movable(num, l) ? &in_.kept_quadrics[num.ids[l]] : nullptr;
  });
  // Back to global numbering.
  for (auto& tri : piece.triangles) {
    for (auto& v : tri) v = num.global(v);
  }
  for (auto& a : piece.assigned) a.first = num.global(a.first);
  BoundaryRecords between;
  between.swap(piece.between);
  for (auto& [key, list] : between) {
    for (auto& v : list) v = num.global(v);
    const auto a = num.global(static_cast<std::uint32_t>(key >> 32)),
               b = num.global(static_cast<std::uint32_t>(key));
    piece.between.emplace(edgeKey(a, b), std::move(list));
  }
}

StripNumbering StripPassRun::number(std::size_t s) const {
  StripNumbering num;
  num.begin = input_.layout.begins[s];
  num.end = input_.layout.begins[s + 1];
  num.alive = &alive_;
  const std::uint32_t begin = num.begin, end = num.end;
  num.local_of.assign(end - begin, 0);  // first a mark: a removed point referred to
  const auto refer = [&](std::uint32_t v) {
    if (num.inside(v))
      num.local_of[v - begin] = 1;
    else
      num.outside_points.push_back(v);
  };
  for (const auto t : halo_[s]) {
    for (const auto v : input_.triangles[t]) {
      if (!num.inside(v)) num.outside_live.push_back(v);
    }
  }
  for (const auto& a : strip_assigned_[s]) refer(a.first);
  for (const auto& record : strip_between_[s]) {
    for (const auto v : record.second) refer(v);
  }
  sortUnique(num.outside_live);
  sortUnique(num.outside_points);
  for (std::uint32_t v = begin; v < end; ++v) {
    if (alive_[v]) {
      num.local_of[v - begin] = static_cast<std::uint32_t>(num.ids.size());
      num.ids.push_back(v);
    }
  }
  num.count = static_cast<std::uint32_t>(num.ids.size());
  num.ids.insert(num.ids.end(), num.outside_live.begin(), num.outside_live.end());
  num.live_count = static_cast<std::uint32_t>(num.ids.size());
  for (std::uint32_t v = begin; v < end; ++v) {
    if (!alive_[v] && num.local_of[v - begin] != 0) {
      num.local_of[v - begin] = static_cast<std::uint32_t>(num.ids.size());
      num.ids.push_back(v);
    }
  }
  num.points_from = static_cast<std::uint32_t>(num.ids.size());
  num.ids.insert(num.ids.end(), num.outside_points.begin(), num.outside_points.end());
  return num;
}

// The strip's sub-mesh: its vertices in `num`'s order, its own triangles and
// then the seam triangles around it.
Mesh StripPassRun::subMesh(std::size_t s, const StripNumbering& num) const {
  Mesh local;
  local.vertices_s.reserve(num.ids.size());
  for (const auto v : num.ids) local.vertices_s.push_back(input_.vertices[v]);
  local.triangles.reserve(own_[s].size() + halo_[s].size());
  for (const auto& list : {&own_[s], &halo_[s]}) {
    for (const auto t : *list) {
      const Triangle& tri = input_.triangles[t];
      local.triangles.push_back({num.local(tri[0]), num.local(tri[1]), num.local(tri[2])});
    }
  }
  return local;
}

// The strip's Decimator's seed: the seam vertices frozen, and what earlier
// passes left on its triangles and edges, in its numbering.
DecimatorSeed StripPassRun::stripSeed(std::size_t s, const StripNumbering& num) {
  DecimatorSeed strip_seed;
  strip_seed.facing_sign = in_.facing_sign;
  strip_seed.cone_check = in_.cone_check;
  strip_seed.cos_max_incidence = in_.cos_max_incidence;
  if (in_.reference_edges != nullptr) {
    strip_seed.local_edges =
        renumberEdges(*in_.reference_edges, num.ids, [&](std::uint32_t v) { return num.find(v); });
  }
  strip_seed.live = num.live_count;
  strip_seed.frozen.assign(num.live_count, 1);
  for (std::uint32_t l = 0; l < num.count; ++l) strip_seed.frozen[l] = seam_[num.ids[l]];
  if (!in_.keep.empty()) {
    strip_seed.kept_here.assign(num.live_count, 0);
    for (std::uint32_t l = 0; l < num.count; ++l) strip_seed.kept_here[l] = in_.kept(num.ids[l]);
  }
  if (seeded_) {
    strip_seed.quadrics.resize(num.live_count);
    for (std::uint32_t l = 0; l < num.count; ++l) {
      if (movable(num, l)) strip_seed.quadrics[l] = in_.kept_quadrics[num.ids[l]];
    }
  }
  strip_seed.assigned = std::move(strip_assigned_[s]);
  for (auto& a : strip_seed.assigned) a.first = num.local(a.first);
  for (auto& [key, list] : strip_between_[s]) {
    for (auto& v : list) v = num.local(v);
    const auto a = num.local(static_cast<std::uint32_t>(key >> 32)),
               b = num.local(static_cast<std::uint32_t>(key));
    strip_seed.between.emplace(edgeKey(a, b), std::move(list));
  }
  strip_between_[s].clear();
  return strip_seed;
}

// Keep every frozen vertex and (1 - target_ratio) of the strip's other input
// points (removed ones included: earlier passes took those).
StripBudget StripPassRun::budget(std::size_t s) const {
  const std::uint32_t begin = input_.layout.begins[s], end = input_.layout.begins[s + 1];
  std::size_t inputs = 0, own_alive = 0, frozen = 0;
  for (std::uint32_t v = begin; v < end; ++v) {
    inputs += in_.used[v] != 0;
    own_alive += alive_[v] != 0;
    frozen += alive_[v] && (seam_[v] || in_.kept(v));
  }
  const auto keep =
      frozen + static_cast<std::size_t>(std::ceil(
                   static_cast<double>(inputs - frozen) * (1.0 - input_.target_ratio) - 1e-9));
  return {own_alive, keep};
}

// The seed for the next pass: the strips' live triangles in strip order,
// then the seam triangles, with their points and records.
DecimatorSeed StripPassRun::merge(std::vector<Triangle>& triangles_out) {
  DecimatorSeed out;
  out.facing_sign = in_.facing_sign;
  out.cone_check = in_.cone_check;
  out.cos_max_incidence = in_.cos_max_incidence;
  out.reference_edges = in_.reference_edges;
  out.used = std::move(in_.used);
  out.keep = std::move(in_.keep);
  out.kept_quadrics = std::move(in_.kept_quadrics);
  out.between = std::move(kept_between_);
  if (!seeded_) mergeQuadrics(out);
  std::vector<Triangle> merged;
  for (auto& r : results_) {
    const auto offset = static_cast<std::uint32_t>(merged.size());
    merged.insert(merged.end(), r.piece.triangles.begin(), r.piece.triangles.end());
    for (const auto& [p, t] : r.piece.assigned) out.assigned.emplace_back(p, offset + t);
    for (auto& record : r.piece.between) out.between.insert(std::move(record));
    r = {};
  }
  // Seam triangles keep their points; place_ becomes their new index.
  for (const auto t : seam_triangles_) {
    place_[t] = static_cast<std::uint32_t>(merged.size());
    merged.push_back(input_.triangles[t]);
  }
  for (const auto& [p, t] : seam_assigned_) out.assigned.emplace_back(p, place_[t]);
  triangles_out = std::move(merged);  // input_.triangles is read no more: it may be triangles_out
  return out;
}

// A first pass's quadrics: the strips' live vertices are the mesh's now,
// each strip's in order and the strips in vertex order, so their quadrics
// concatenate.
void StripPassRun::mergeQuadrics(DecimatorSeed& out) {
  std::size_t count = 0;
  for (const auto& r : results_) count += r.quadrics.size();
  LargeVector<Quadric> quadrics;
  quadrics.reserve(count);
  for (auto& r : results_) {
    quadrics.insert(quadrics.end(), r.quadrics.begin(), r.quadrics.end());
    std::vector<Quadric>().swap(r.quadrics);
  }
  std::vector<std::uint8_t> live(n_, 0);
  for (const auto& r : results_) {
    for (const auto& t : r.piece.triangles) {
      for (const auto v : t) live[v] = 1;
    }
  }
  for (const auto t : seam_triangles_) {
    for (const auto v : input_.triangles[t]) live[v] = 1;
  }
  out.kept_quadrics.assign(live, std::move(quadrics));
}

}  // namespace

// decimate_strips.hpp tells the plan and why.
std::vector<StripLayout> stripPlan(std::size_t n) {
  // `count` equal runs of [0, n) (fewer when n is smaller: no empty run).
  const auto equalRuns = [n](std::size_t count) {
    StripLayout layout;
    layout.begins = {0};
    for (std::size_t s = 1; s <= count; ++s) {
      const std::size_t at = (s * n) / count;
      if (at > layout.begins.back() && at < n)
        layout.begins.push_back(static_cast<std::uint32_t>(at));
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

DecimatorSeed stripPass(const StripPassInput& input, DecimatorSeed in,
                        std::vector<Triangle>& triangles_out) {
  return StripPassRun(input, in).run(triangles_out);
}

void liveFirst(const std::vector<Eigen::Vector3f>& vertices, std::vector<Triangle> triangles,
               DecimatorSeed& seed, Mesh& mesh) {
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
    between.emplace(edgeKey(local_of[key >> 32], local_of[static_cast<std::uint32_t>(key)]),
                    std::move(list));
  }
  seed.between = std::move(between);
  seed.frozen.clear();
  if (!seed.keep.empty()) {
    seed.kept_here.resize(live);
    for (std::size_t l = 0; l < live; ++l) seed.kept_here[l] = seed.keep[ids[l]];
  }
  seed.live = live;
  if (seed.reference_edges != nullptr) {
    seed.local_edges =
        renumberEdges(*seed.reference_edges, ids, [&](std::uint32_t v) { return local_of[v]; });
  }
}

EdgeLists edgeLists(const std::vector<Triangle>& triangles, std::size_t n) {
  // Each vertex's triangles first (one id a corner), then each vertex's
  // list from its fan, in fan order: every triangle (v, b, c) gives b, with
  // c opposite (it holds v -> b), and c (it holds c -> v). An interior edge
  // comes from both of its triangles, so each neighbour's first sight makes
  // its entry; a second triangle holding v -> b (a non-manifold edge)
  // leaves b no opposite.
  std::vector<std::uint32_t> fan_at(n + 1, 0);
  for (const auto& t : triangles) {
    for (const auto v : t) ++fan_at[v + 1];
  }
  for (std::size_t v = 0; v < n; ++v) fan_at[v + 1] += fan_at[v];
  std::vector<std::uint32_t> fan(fan_at[n]);
  {
    std::vector<std::uint32_t> fill(fan_at.begin(), fan_at.end() - 1);
    for (std::uint32_t t = 0; t < triangles.size(); ++t) {
      for (const auto v : triangles[t]) fan[fill[v]++] = t;
    }
  }
  constexpr std::uint32_t kTwice = kNone - 1;
  EdgeLists out;
  out.offsets.assign(n + 1, 0);
  // A vertex has as many neighbours as triangles, one more on a boundary.
  out.neighbours.reserve(fan.size() + n);
  out.opposite.reserve(fan.size() + n);
  std::vector<std::uint32_t> seen_by(n, kNone), entry(n, 0);
  const auto sight = [&](std::uint32_t v, std::uint32_t w) {
    if (seen_by[w] == v) return entry[w];
    seen_by[w] = v;
    entry[w] = static_cast<std::uint32_t>(out.neighbours.size());
    out.neighbours.push_back(w);
    out.opposite.push_back(kNone);
    return entry[w];
  };
  for (std::uint32_t v = 0; v < n; ++v) {
    for (std::uint32_t f = fan_at[v]; f != fan_at[v + 1]; ++f) {
      const Triangle& t = triangles[fan[f]];
      const int k = t[0] == v ? 0 : t[1] == v ? 1 : 2;
      const std::uint32_t b = t[(k + 1) % 3], c = t[(k + 2) % 3];
      std::uint32_t& o = out.opposite[sight(v, b)];
      o = o == kNone ? c : kTwice;
      sight(v, c);
    }
    out.offsets[v + 1] = static_cast<std::uint32_t>(out.neighbours.size());
  }
  for (auto& o : out.opposite) {
    if (o == kTwice) o = kNone;
  }
  return out;
}

}  // namespace ta::meshing::detail
