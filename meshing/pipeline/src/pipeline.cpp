#include "ta/meshing/pipeline.hpp"

#include <algorithm>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <deque>
#include <functional>
#include <unordered_map>
#include <vector>

#include "point_triangle.hpp"
#include "ta/meshing/surface_proof.hpp"

namespace ta::meshing {
namespace {

class StageClock {
 public:
  explicit StageClock(MeshingReport& report)
      : report_(report), start_(Clock::now()), last_(start_) {}

  void lap(const char* stage) {
    const auto now = Clock::now();
    report_.stages.push_back({stage, std::chrono::duration<double>(now - last_).count()});
    report_.total_seconds = std::chrono::duration<double>(now - start_).count();
    last_ = now;
  }

 private:
  using Clock = std::chrono::steady_clock;
  MeshingReport& report_;
  Clock::time_point start_, last_;
};

// The intensity and colour of each full-resolution vertex: the point it is
// (vertex i was triangulation vertex kept_index[i], input point
// source_index[that]).
void carryAttributes(const PointCloud& cloud, const std::vector<std::uint32_t>& source_index,
                     const std::vector<std::uint32_t>& kept_index, Mesh& full_resolution) {
  const std::size_t n = full_resolution.vertices_s.size();
  if (cloud.hasIntensity()) {
    full_resolution.intensity.resize(n);
    for (std::size_t i = 0; i < kept_index.size(); ++i)
      full_resolution.intensity[i] = cloud.intensity[source_index[kept_index[i]]];
  }
  if (cloud.hasColour()) {
    full_resolution.colour.resize(n);
    full_resolution.colour_bits = cloud.colour_bits;
    for (std::size_t i = 0; i < kept_index.size(); ++i)
      full_resolution.colour[i] = cloud.colour[source_index[kept_index[i]]];
  }
}

MeshedScan finishStatistics(MeshedScan& out, const Scan& scan, const MeshingParams& params,
                            StageClock& clock) {
  // The final mesh's intensity and colour, from the full-resolution vertex
  // each of its vertices is (decimation collapses onto vertices, never
  // moves them, and duplicates were merged).
  carryVertexAttributes(out.full_resolution, out.mesh);
  // The levels' likewise: they are checkpoints of the same decimation.
  for (MeshLevel& level : out.levels) carryVertexAttributes(out.full_resolution, level.mesh);
  out.statistics = computeStatistics(out.mesh, out.full_resolution, scan.meta.T_WS,
                                     scan.meta.sensor, params.statistics, params.threads);
  clock.lap("statistics");
  return std::move(out);
}

// A level's bound: its promise less the share kept for Draco.
double levelBoundM(const LevelParams& levels, std::size_t i) {
  return levels.max_error_m[i] * (1.0 - levels.reserved_share);
}

// A level's decimation leaves the proof through the finer mesh (the
// level below, or the scan's mesh) room: it works to at most this share of
// its bound less the finer mesh's. Decimated up to that difference, a
// level's points lie as far from it as the proof has room for, and its
// triangles there go to the tight passes (31k, callgrind, levels on against
// off: 2.60x at (42, 15) and 1.90x on the bench scan without this share,
// 1.48x and 1.55x with it).
constexpr double kLevelViaRoom = 0.8;

// Each level's decimation bound: kLevelDecimationShare of its bound, and
// at most kLevelViaRoom of what its bound leaves over the finer mesh's,
// where that is still over the finer level's decimation bound.
std::vector<double> levelDecimationBounds(const MeshingParams& params) {
  std::vector<double> out;
  double finer_m = params.decimation.max_error_m - params.decimation.reserved_error_m;
  double finer_decimation_m = finer_m;
  for (std::size_t i = 0; i < params.levels.max_error_m.size(); ++i) {
    const double bound_m = levelBoundM(params.levels, i);
    const double share_m = bound_m * kLevelDecimationShare;
    const double room_m = kLevelViaRoom * (bound_m - finer_m);
    out.push_back(room_m > finer_decimation_m ? std::min(share_m, room_m) : share_m);
    finer_m = bound_m;
    finer_decimation_m = out.back();
  }
  return out;
}

// A mesh whose direction (b) is proven: every point of it within error_m
// of the reference surface.
struct Proven {
  const Mesh* mesh;
  double error_m;
  SurfaceReferenceIndex* index;  // of `mesh`, shared by the proofs against it
};

// Proving a coarse level against the full-resolution surface costs seconds
// (each of its large triangles meets thousands of reference triangles
// within its bound, and the proof subdivides it until the slack between
// its corners' distances and the bound covers a piece); against a finer
// proven mesh, whose triangles are few and as large as its own, a
// thousandth of it. The triangle inequality: a point within d of a surface
// within e of the reference is within d + e of it. A finer mesh serves
// when its own error is under this share of the level's bound, which
// leaves the other half to the distance between the two.
constexpr double kViaErrorShare = 0.5;

// A level's triangles go through the proofs cheapest first. Most prove
// through a finer mesh at once, with few pieces a triangle (kFirstPieces:
// one that does not in 8 seldom does in 64, and costs the step all 64; at
// (35, 12), 31k, the 1.00 m level's first step took 209M instructions with
// 64 and 80M with 8); the few that do not lie over a hole of it or past its
// boundary, where only the proof's tight pass (every reference triangle
// within the bound of them) sees the nearest part. They go to it at once,
// with at most kViaMaxPieces pieces and no halving past the bound for a
// tighter figure (skip_first_pass on, tight_figures off: the same step
// took 552M instructions with the first pass again and tight figures, 107M
// without).
// Against the full-resolution surface that pass costs a hundred times as
// much (its triangles are a centimetre across, the level's metres), and
// whether a scan needs it is chance: 31k scans from three places on the
// site took 1.4x, 10.8x and 43x the ingest without levels that way. So a
// level with a finer mesh to go through never goes to the full-resolution
// surface's tight pass: what the finer meshes leave is split, then left
// out, else the level is the finer mesh itself (proveThrough, meshScan).
constexpr std::size_t kFirstPieces = 8;
// The full-resolution surface's cheap step (for what the splits leave, or
// for a level without a finer mesh) keeps the proof's pieces: with 8 it
// leaves more to be left out.
constexpr std::size_t kFullFirstPieces = 64;
constexpr std::size_t kViaMaxPieces = 128;

// Whether every vertex of `coarse` is one of `fine`'s (the proof walks from
// its corners' fans in the reference).
bool verticesWithin(const Mesh& coarse, const Mesh& fine) {
  std::vector<Eigen::Vector3f> sorted = fine.vertices_s;
  const auto less = [](const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  };
  std::sort(sorted.begin(), sorted.end(), less);
  return std::all_of(coarse.vertices_s.begin(), coarse.vertices_s.end(), [&](const auto& v) {
    return std::binary_search(sorted.begin(), sorted.end(), v, less);
  });
}

// `mesh` with only the listed triangles (the same vertices).
Mesh withTriangles(const Mesh& mesh, const std::vector<std::uint32_t>& triangles) {
  Mesh out;
  out.vertices_s = mesh.vertices_s;
  out.triangles.reserve(triangles.size());
  for (const auto t : triangles) out.triangles.push_back(mesh.triangles[t]);
  return out;
}

// Where no proof through the finer meshes holds a level's triangle,
// putting back there one vertex of the finer mesh, the one farthest from
// the triangle, splits it into smaller ones that may prove: a local undo of
// the collapses that made it, for a triangle or two more. Pieces left are
// split again, at most kSplitDepth deep; a split is kept only if all its
// pieces prove.
constexpr int kSplitDepth = 8;
// Triangles no step proves and no split settles, when at most this many,
// are left out of the level where every full-resolution point still lies
// within its bound without them: a triangle a collapse stretched over a
// shadow hole the finer meshes keep open.
constexpr std::size_t kMaxDropped = 8;
constexpr std::uint32_t kNoTriangle = 0xffffffffu;

// Splits triangle t of `level` (vertices at input positions, facing the
// sensor) at a vertex x of `finer` whose ray from S's origin passes through
// it, the farthest from it that allows: into three that share x, or, where x
// lies by an edge, into two at x and the triangle across that edge (if
// any) too (the edge bent through x). Every new triangle faces the sensor with the
// decimation's margin. The triangles rewritten or appended (t first) are
// pushed on `touched`, and those rewritten with what they were on `journal`;
// false, and nothing changed, where no vertex allows.
bool splitAtFarthest(Mesh& level, std::uint32_t t, const Mesh& finer,
                     std::vector<std::uint32_t>& touched,
                     std::vector<std::pair<std::uint32_t, Triangle>>& journal) {
  using V3 = Eigen::Vector3d;
  const Triangle tri = level.triangles[t];
  const V3 p[3] = {level.vertices_s[tri[0]].cast<double>(), level.vertices_s[tri[1]].cast<double>(),
                   level.vertices_s[tri[2]].cast<double>()};
  V3 d[3];
  for (int i = 0; i < 3; ++i) d[i] = p[i].normalized();
  const double facing = d[0].dot(d[1].cross(d[2])) < 0 ? -1.0 : 1.0;
  // The decimation's rule for a triangle of directions (planTriangles):
  // positive with a margin, so that it cannot flip under rounding.
  const auto faces = [&](const V3& a, const V3& b, const V3& c) {
    const double e =
        std::max({(a - b).squaredNorm(), (b - c).squaredNorm(), (c - a).squaredNorm()});
    return a.dot(b.cross(c)) * facing > 1e-6 * e;
  };
  const auto dirOf = [&](std::uint32_t v) {
    return level.vertices_s[v].cast<double>().normalized();
  };
  // The vertices of `finer` in t's cone, not its corners, farthest first.
  std::vector<std::pair<double, std::uint32_t>> inside;
  for (std::uint32_t v = 0; v < finer.vertices_s.size(); ++v) {
    const Eigen::Vector3f& xf = finer.vertices_s[v];
    if (xf == level.vertices_s[tri[0]] || xf == level.vertices_s[tri[1]] ||
        xf == level.vertices_s[tri[2]])
      continue;
    const V3 x = xf.cast<double>();
    const V3 dx = x.normalized();
    bool in = true;
    for (int i = 0; i < 3 && in; ++i) in = d[i].dot(d[(i + 1) % 3].cross(dx)) * facing >= 0;
    if (in) inside.emplace_back(detail::pointTriangleDistanceSq(x, p[0], p[1], p[2]), v);
  }
  std::sort(inside.begin(), inside.end(), std::greater<>());
  for (const auto& [sq, v] : inside) {
    const V3 dx = finer.vertices_s[v].cast<double>().normalized();
    const bool room[3] = {faces(d[0], d[1], dx), faces(d[1], d[2], dx), faces(d[2], d[0], dx)};
    const auto x = static_cast<std::uint32_t>(level.vertices_s.size());
    if (room[0] && room[1] && room[2]) {
      level.vertices_s.push_back(finer.vertices_s[v]);
      journal.emplace_back(t, tri);
      level.triangles[t] = {tri[0], tri[1], x};
      touched.push_back(t);
      for (const Triangle& more : {Triangle{tri[1], tri[2], x}, Triangle{tri[2], tri[0], x}}) {
        touched.push_back(static_cast<std::uint32_t>(level.triangles.size()));
        level.triangles.push_back(more);
      }
      return true;
    }
    if (room[0] + room[1] + room[2] != 2) continue;  // by a corner
    const int i = !room[0] ? 0 : !room[1] ? 1 : 2;
    const std::uint32_t a = tri[i], b = tri[(i + 1) % 3], c = tri[(i + 2) % 3];
    // The triangle across edge a -> b holds it as b -> a.
    std::uint32_t n = kNoTriangle, far = 0;
    for (std::uint32_t k = 0; k < level.triangles.size() && n == kNoTriangle; ++k) {
      const Triangle& o = level.triangles[k];
      for (int j = 0; j < 3; ++j) {
        if (o[j] == b && o[(j + 1) % 3] == a) {
          n = k;
          far = o[(j + 2) % 3];
        }
      }
    }
    const V3 da = dirOf(a), db = dirOf(b), dc = dirOf(c);
    if (!faces(da, dx, dc) || !faces(dx, db, dc)) continue;
    if (n == kNoTriangle) {
      // A boundary edge: bent through x, a vertex of the finer mesh's own
      // boundary there (it lies by the edge, inside).
      level.vertices_s.push_back(finer.vertices_s[v]);
      journal.emplace_back(t, tri);
      level.triangles[t] = {a, x, c};
      touched.push_back(t);
      touched.push_back(static_cast<std::uint32_t>(level.triangles.size()));
      level.triangles.push_back({x, b, c});
      return true;
    }
    const V3 df = dirOf(far);
    if (!faces(db, dx, df) || !faces(dx, da, df)) continue;
    level.vertices_s.push_back(finer.vertices_s[v]);
    journal.emplace_back(t, tri);
    journal.emplace_back(n, level.triangles[n]);
    level.triangles[t] = {a, x, c};
    level.triangles[n] = {b, x, far};
    touched.push_back(t);
    touched.push_back(n);
    for (const Triangle& more : {Triangle{x, b, c}, Triangle{x, a, far}}) {
      touched.push_back(static_cast<std::uint32_t>(level.triangles.size()));
      level.triangles.push_back(more);
    }
    return true;
  }
  return false;
}

// Direction (b) of `level` to bound_m, triangle by triangle. With finer
// meshes to go through (those of `finer`, finest first, whose error
// kViaErrorShare allows and that hold the level's vertices), coarsest
// first, each without the proof's tight pass and kFirstPieces pieces, then
// with it and kViaMaxPieces; the triangles left are split at the coarsest
// finer mesh's vertices where the pieces then prove (splitAtFarthest); then
// `full_resolution`'s cheap step; and at most kMaxDropped left after that
// are left out. Without one, through `full_resolution` itself, the
// cheap step then the tight one with the proof's whole budget. A point of
// the level lies in some triangle, and that triangle's figure (its proof's
// bound plus the error of the mesh it was proven against, 0 for the
// full-resolution surface) bounds its distance to the full-resolution
// surface, so the largest figure is the level's. Where a split was made or
// a triangle left out, direction (a) is measured again over the
// full-resolution points, exactly, and must stay within bound_m (the
// report's bound_m is raised to it where the measure passes its own).
// Fills the level's surface figures and returns true when every triangle
// is proven so, else false (nothing changed but the report's
// surface_proof_seconds).
bool proveThrough(const std::vector<Proven>& finer, const Mesh& full_resolution,
                  SurfaceReferenceIndex& full_index, MeshLevel& level, double bound_m,
                  unsigned threads) {
  const auto start = std::chrono::steady_clock::now();
  std::vector<Proven> references;
  for (auto it = finer.rbegin(); it != finer.rend(); ++it) {
    if (!(it->error_m > 0) || it->error_m > kViaErrorShare * bound_m) continue;
    if (verticesWithin(level.mesh, *it->mesh)) references.push_back(*it);
  }
  const bool via_finer = !references.empty();
  if (!via_finer) references.push_back({&full_resolution, 0.0, &full_index});
  struct Step {
    Proven via;
    bool tight;
    std::size_t max_pieces;
  };
  std::vector<Step> chain;
  for (const Proven& via : references) {
    chain.push_back({via, false, via_finer ? kFirstPieces : kFullFirstPieces});
    chain.push_back(
        {via, true, via_finer ? kViaMaxPieces : SurfaceProofParams{}.max_pieces_per_triangle});
  }
  const Mesh as_decimated = via_finer ? level.mesh : Mesh{};
  std::vector<std::uint32_t> open(level.mesh.triangles.size());
  for (std::uint32_t t = 0; t < open.size(); ++t) open[t] = t;
  // The level's figures, of the triangles proven so far.
  struct Figures {
    double proven_m = 0, attained_m = 0, reference_error_m = 0;
    void add(const Figures& o) {
      proven_m = std::max(proven_m, o.proven_m);
      attained_m = std::max(attained_m, o.attained_m);
      reference_error_m = std::max(reference_error_m, o.reference_error_m);
    }
  };
  Figures level_figures;
  // Proves the triangles of `list` by `step` into `figures`; those it does
  // not are left.
  const auto prove = [&](const Step& step, std::vector<std::uint32_t>& list, Figures& figures) {
    const Proven& via = step.via;
    SurfaceProofParams proof_params;
    proof_params.bound_m = bound_m - via.error_m;
    proof_params.threads = threads;
    proof_params.max_pieces_per_triangle = step.max_pieces;
    proof_params.retry_unproven = step.tight;
    // A finer mesh's tight step takes what its cheap one left; against the
    // full-resolution surface, the tight step's first pass has the whole
    // budget the cheap step had not.
    proof_params.skip_first_pass = step.tight && via_finer;
    proof_params.tight_figures = false;
    const bool whole = list.size() == level.mesh.triangles.size();
    const SurfaceProof proof =
        proveSurfaceBound(whole ? level.mesh : withTriangles(level.mesh, list), *via.mesh,
                          proof_params, nullptr, via.index);
    std::vector<std::uint32_t> still;
    bool any = false;
    for (std::size_t i = 0; i < list.size(); ++i) {
      const double b = proof.triangle_bounds_m[i];
      if (b <= proof_params.bound_m) {
        figures.proven_m = std::max(figures.proven_m, b + via.error_m);
        any = true;
      } else {
        still.push_back(list[i]);
      }
    }
    if (any) {
      figures.reference_error_m = std::max(figures.reference_error_m, via.error_m);
      figures.attained_m = std::max(figures.attained_m, proof.attained_m);
    }
    list = std::move(still);
  };
  // Splits open triangle t and proves the pieces by `step`; pieces left are
  // split again, while `depth` allows. Kept only if every piece proves.
  std::vector<std::pair<std::uint32_t, Triangle>> journal;
  std::vector<std::uint32_t> touched;
  std::size_t splits = 0;
  const std::function<bool(const Step&, std::uint32_t, int, Figures&)> settle =
      [&](const Step& step, std::uint32_t t, int depth, Figures& figures) {
        if (depth == 0) return false;
        touched.clear();
        if (!splitAtFarthest(level.mesh, t, *references.front().mesh, touched, journal))
          return false;
        std::vector<std::uint32_t> pieces = touched;
        prove(step, pieces, figures);
        for (const auto u : pieces) {
          if (!settle(step, u, depth - 1, figures)) return false;
        }
        return true;
      };
  // Settles the open triangles, each by its own splits; where one does not
  // settle, the mesh is put back as it was and the triangle stays open.
  const auto settleOpen = [&](const Step& step, int depth) {
    // Open triangles rewritten by another's split (the one across its edge)
    // are proven with that split's pieces.
    std::vector<std::uint8_t> is_open(level.mesh.triangles.size(), 0);
    for (const auto t : open) is_open[t] = 1;
    for (const auto t : open) {
      if (!is_open[t]) continue;
      const std::size_t vertices = level.mesh.vertices_s.size();
      const std::size_t triangles = level.mesh.triangles.size();
      journal.clear();
      Figures figures;
      if (settle(step, t, depth, figures)) {
        level_figures.add(figures);
        splits += level.mesh.vertices_s.size() - vertices;
        // The journal names pieces of deeper splits too: appended ones.
        is_open.resize(level.mesh.triangles.size(), 0);
        for (const auto& [u, was] : journal) is_open[u] = 0;
        continue;
      }
      for (auto it = journal.rbegin(); it != journal.rend(); ++it)
        level.mesh.triangles[it->first] = it->second;
      level.mesh.vertices_s.resize(vertices);
      level.mesh.triangles.resize(triangles);
    }
    open.clear();
    for (std::uint32_t t = 0; t < is_open.size(); ++t) {
      if (is_open[t]) open.push_back(t);
    }
  };
  for (std::size_t s = 0; s < chain.size() && !open.empty(); ++s) {
    prove(chain[s], open, level_figures);
  }
  std::size_t dropped = 0;
  if (via_finer && !open.empty()) {
    settleOpen({references.front(), true, kViaMaxPieces}, kSplitDepth);
    // The full-resolution surface's cheap step, for the few the splits
    // leave: a triangle on a finer mesh's boundary, past which the
    // full-resolution surface goes on. After the splits, which settle most
    // for less: a large triangle's walk there meets thousands of triangles
    // (at (8, 30), 31k, 403M instructions for two the splits then settled
    // for 47M).
    if (!open.empty())
      prove({{&full_resolution, 0.0, &full_index}, false, kFullFirstPieces}, open, level_figures);
    if (open.size() <= kMaxDropped) {
      std::vector<std::uint8_t> drop(level.mesh.triangles.size(), 0);
      for (const auto t : open) drop[t] = 1;
      std::vector<Triangle> kept;
      kept.reserve(level.mesh.triangles.size() - open.size());
      for (std::uint32_t t = 0; t < drop.size(); ++t) {
        if (!drop[t]) kept.push_back(level.mesh.triangles[t]);
      }
      level.mesh.triangles = std::move(kept);
      compactVertices(level.mesh);
      dropped = open.size();
      open.clear();
    }
  }
  level.report.surface_proof_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - start).count();
  const auto give_up = [&] {
    if (via_finer) level.mesh = as_decimated;
    return false;
  };
  if (!open.empty() || level.mesh.triangles.empty()) return give_up();
  if (splits > 0 || dropped > 0) {
    // The points direction (a) is promised for: the vertices some
    // full-resolution triangle uses.
    std::vector<std::uint8_t> used(full_resolution.vertices_s.size(), 0);
    for (const auto& t : full_resolution.triangles)
      for (const auto v : t) used[v] = 1;
    std::vector<Eigen::Vector3f> points;
    for (std::size_t v = 0; v < used.size(); ++v)
      if (used[v]) points.push_back(full_resolution.vertices_s[v]);
    const double measured = measureMaxError(points, level.mesh);
    DecimationReport& r = level.report;
    if (!(measured <= bound_m)) return give_up();
    r.measured_max_error_m = measured;
    r.bound_m = std::max(r.bound_m, measured > r.bound_m ? bound_m : 0.0);
    r.vertices_after = level.mesh.vertices_s.size();
    r.triangles_after = level.mesh.triangles.size();
    r.achieved_ratio =
        1.0 - static_cast<double>(r.vertices_after) / static_cast<double>(r.vertices_before);
    level.restored_vertices = splits;
    level.dropped_triangles = dropped;
  }
  level.report.surface_error_proven_m = level_figures.proven_m;
  level.report.surface_error_attained_m =
      std::min(level_figures.attained_m, level_figures.proven_m);
  level.report.surface_triangles_unproven = 0;
  level.reference_error_m = level_figures.reference_error_m;
  return true;
}

}  // namespace

Status enforceSurface(const Mesh& reference, Mesh& mesh, DecimationReport& report,
                      const DecimationParams& decimation, double proof_bound_m,
                      std::vector<DecimationLevel>* levels, int refine_rounds,
                      SurfaceReferenceIndex* index) {
  SurfaceProofParams proof_params;
  proof_params.bound_m = proof_bound_m;
  proof_params.threads = decimation.threads;
  proof_params.refine_rounds = refine_rounds;
  const auto proof_start = std::chrono::steady_clock::now();
  // A repair leaves most triangles as they were: their proofs are kept,
  // and the reference's index is built once.
  SurfaceProofCache proven;
  SurfaceReferenceIndex own_index;
  if (index == nullptr) index = &own_index;
  SurfaceProof proof = proveSurfaceBound(mesh, reference, proof_params, &proven, index);
  std::vector<std::uint8_t> keep;
  int repairs = 0;
  const std::size_t vertices_before = report.vertices_before;
  while (!proof.unproven_triangles.empty()) {
    keep.resize(reference.vertices_s.size(), 0);
    // The few vertices under the worst points first; where those are kept
    // already, every one under the unproven triangles; then all.
    bool grew = false;
    for (const auto* list : {&proof.restore_first, &proof.restore_vertices}) {
      for (const auto v : *list) {
        grew = grew || !keep[v];
        keep[v] = 1;
      }
      if (grew) break;
    }
    if (!grew || repairs == kMaxSurfaceRepairs) std::fill(keep.begin(), keep.end(), 1);
    ++repairs;
    // The kept vertices hold the last mesh's own: remove all the others it
    // can, so the parts that held come out as sparse as before rather than
    // squeezed to make room for the kept ones.
    const auto kept = static_cast<double>(std::count(keep.begin(), keep.end(), 1));
    const double inputs = static_cast<double>(std::max<std::size_t>(vertices_before, 1));
    DecimationParams again = decimation;
    again.target_ratio = std::clamp(1.0 - kept / inputs, 0.0, decimation.target_ratio);
    if (levels && !levels->empty()) {
      TA_ASSIGN_OR_RETURN(report, decimate(reference, mesh, again, keep, *levels));
    } else {
      TA_ASSIGN_OR_RETURN(report, decimate(reference, mesh, again, keep));
    }
    proof = proveSurfaceBound(mesh, reference, proof_params, &proven, index);
    if (repairs > kMaxSurfaceRepairs) break;  // everything kept: the reference itself
  }
  // A repair decimates toward a target of its own: the report says whether
  // the scan's target was met.
  if (repairs > 0) {
    report.stopped_by_bound = report.achieved_ratio < decimation.target_ratio - 1e-9;
  }
  report.surface_error_proven_m = proof.proven_m;
  report.surface_error_attained_m = proof.attained_m;
  report.surface_triangles_unproven = proof.unproven_triangles.size();
  report.surface_repairs = repairs;
  report.surface_kept_vertices = static_cast<std::size_t>(std::count(keep.begin(), keep.end(), 1));
  report.surface_proof_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - proof_start).count();
  return {};
}

bool levelFits(const MeshingParams& params, double max_error_m) {
  // The level's working bound must stay over the decimation's.
  return std::isfinite(max_error_m) && max_error_m <= 10 &&
         max_error_m * (1.0 - params.levels.reserved_share) * kLevelDecimationShare >
             params.decimation.max_error_m - params.decimation.reserved_error_m;
}

Status validateMeshingParams(const MeshingParams& params) {
  TA_RETURN_IF_ERROR(validateCropParams(params.crop, "crop"));
  TA_RETURN_IF_ERROR(validateShadowParams(params.shadow, "shadow"));
  TA_RETURN_IF_ERROR(validateDecimationParams(params.decimation, "decimation"));
  TA_RETURN_IF_ERROR(validateStatisticsParams(params.statistics, "statistics"));
  if (params.threads < 1 || params.threads > 256)
    return Error::invalid("threads", "must be within [1, 256]");
  // Each round proves at most 32 triangles again; past a few hundred rounds
  // that is most of a large mesh, and no figure gets tighter for it.
  if (params.surface_refine_rounds < 0 || params.surface_refine_rounds > 1000)
    return Error::invalid("surface_refine_rounds", "must be within [0, 1000]");
  const auto& levels = params.levels;
  if (!std::isfinite(levels.target_ratio) || levels.target_ratio < 0 || levels.target_ratio >= 1)
    return Error::invalid("levels.target_ratio", "must be within [0, 1)");
  if (!std::isfinite(levels.reserved_share) || levels.reserved_share < 0 ||
      levels.reserved_share > 0.5)
    return Error::invalid("levels.reserved_share", "must be within [0, 0.5]");
  double below = params.decimation.max_error_m;
  for (const double e : levels.max_error_m) {
    if (!std::isfinite(e) || !(e > below) || !levelFits(params, e))
      return Error::invalid("levels.max_error_m",
                            "must ascend, each over decimation.max_error_m, at most 10 m");
    below = e;
  }
  return {};
}

Result<MeshedScan> meshScan(const Scan& scan, const MeshingParams& params) {
  TA_RETURN_IF_ERROR(validateMeshingParams(params));
  TA_RETURN_IF_ERROR(validateSensorInfo(scan.meta.sensor, "sensor"));
  TA_RETURN_IF_ERROR(validatePose(scan.meta.T_WS, "pose"));
  MeshedScan out;
  StageClock clock(out.report);

  CropParams crop = params.crop;
  crop.max_range_m = std::min(crop.max_range_m, scan.meta.sensor.max_range_m);
  TA_ASSIGN_OR_RETURN(Triangulation triangulation,
                      triangulateScan(scan.cloud, crop, params.threads));
  out.report.triangulation = triangulation.report;
  // Only the intensity and colour map vertices back to input points; without
  // them, drop the map before the decimation, the stage that needs the most
  // memory.
  const bool with_attributes = scan.cloud.hasIntensity() || scan.cloud.hasColour();
  if (!with_attributes) std::vector<std::uint32_t>().swap(triangulation.source_index);
  clock.lap("triangulate");

  std::vector<std::uint32_t> kept_index;
  out.report.shadow = removeShadowTriangles(
      triangulation.mesh, params.shadow, with_attributes ? &kept_index : nullptr, params.threads);
  if (triangulation.mesh.triangles.empty()) {
    return Error::invalid("shadow", "no triangle is left after the shadow filter (" +
                                        std::to_string(out.report.shadow.triangles_before) +
                                        " removed)");
  }
  clock.lap("shadow");

  out.full_resolution = std::move(triangulation.mesh);
  if (with_attributes) {
    carryAttributes(scan.cloud, triangulation.source_index, kept_index, out.full_resolution);
  }
  DecimationParams decimation = params.decimation;
  decimation.threads = params.threads;
  decimation.surface_check = decimation.surface_check || params.prove_surface;
  decimation.surface_check_incidence_deg = params.shadow.max_incidence_deg;
  std::vector<DecimationLevel> levels(params.levels.max_error_m.size());
  const std::vector<double> level_bounds = levelDecimationBounds(params);
  for (std::size_t i = 0; i < levels.size(); ++i) {
    levels[i].bound_m = level_bounds[i];
    levels[i].target_ratio = params.levels.target_ratio;
  }
  TA_ASSIGN_OR_RETURN(out.report.decimation,
                      decimate(out.full_resolution, out.mesh, decimation, {}, levels));
  clock.lap("decimate");

  // The full-resolution surface's index, for every proof against it.
  SurfaceReferenceIndex full_index;
  if (params.prove_surface) {
    TA_RETURN_IF_ERROR(enforceSurface(out.full_resolution, out.mesh, out.report.decimation,
                                      decimation, out.report.decimation.bound_m, nullptr,
                                      params.surface_refine_rounds, &full_index));
    clock.lap("surface_proof");
  }
  if (!levels.empty()) {
    // Each level is proven through the coarsest finer mesh already proven
    // close enough (the triangle inequality), what that leaves through the
    // finer ones, and the rest against the reference (proveThrough).
    std::vector<Proven> finer;
    std::deque<SurfaceReferenceIndex> finer_index;  // `finer` points into it
    out.levels.reserve(levels.size());              // and into this
    if (params.prove_surface) {
      finer.push_back(
          {&out.mesh, out.report.decimation.surface_error_proven_m, &finer_index.emplace_back()});
    }
    for (std::size_t i = 0; i < levels.size(); ++i) {
      MeshLevel& level = out.levels.emplace_back();
      level.max_error_m = params.levels.max_error_m[i];
      level.mesh = std::move(levels[i].mesh);
      level.report = levels[i].report;
      if (!params.prove_surface) continue;
      const double bound_m = levelBoundM(params.levels, i);
      if (!proveThrough(finer, out.full_resolution, full_index, level, bound_m, params.threads)) {
        // The finer mesh itself, proven within its own bound, under this
        // one: a repair against the full-resolution surface takes seconds.
        const MeshLevel* below = i == 0 ? nullptr : &out.levels[i - 1];
        const DecimationReport& from = below ? below->report : out.report.decimation;
        level.mesh = below ? below->mesh : out.mesh;
        DecimationReport& r = level.report;
        r.measured_max_error_m = from.measured_max_error_m;
        r.vertices_after = from.vertices_after;
        r.triangles_after = from.triangles_after;
        r.achieved_ratio = from.achieved_ratio;
        r.stopped_by_bound = true;
        r.surface_error_proven_m = from.surface_error_proven_m;
        r.surface_error_attained_m = from.surface_error_attained_m;
        r.surface_triangles_unproven = 0;
        level.reference_error_m = below ? below->reference_error_m : 0;
        level.restored_vertices = below ? below->restored_vertices : 0;
        level.dropped_triangles = below ? below->dropped_triangles : 0;
        level.finer_copy = true;
      }
      finer.push_back(
          {&level.mesh, level.report.surface_error_proven_m, &finer_index.emplace_back()});
    }
    clock.lap("levels");
  }
  return finishStatistics(out, scan, params, clock);
}

}  // namespace ta::meshing
