// The proof of direction (b) (surface_proof.hpp): each final triangle's
// footprint overlaid on the reference triangles, a convex bound per cell.
#include "ta/meshing/surface_proof.hpp"

#include <Eigen/Core>
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <optional>
#include <unordered_map>
#include <vector>

#include "parallel_chunks.hpp"
#include "surface_proof_index.hpp"
#include "surface_proof_sides.hpp"
#include "surface_proof_triangle.hpp"

namespace ta::meshing {
namespace {

using surface_index::at;
using surface_index::Fans;
using surface_index::kInf;
using surface_index::kNone;
using surface_index::LazyBoxes;
using surface_index::pointTriangleDistance;
using surface_index::referenceVertices;
using surface_index::TriangleProof;
using surface_index::TriangleResult;
using surface_index::Vec3;

// A triangle's corners as reference vertex ids, turned to start at the
// smallest (the winding kept).
struct CornerKey {
  std::array<std::uint32_t, 3> v;
  explicit CornerKey(const std::array<std::uint32_t, 3>& c) {
    const int k = c[0] <= c[1] && c[0] <= c[2] ? 0 : (c[1] <= c[2] ? 1 : 2);
    v = {c[k], c[(k + 1) % 3], c[(k + 2) % 3]};
  }
  bool operator==(const CornerKey&) const = default;
};

struct CornerKeyHash {
  std::size_t operator()(const CornerKey& k) const {
    return (std::uint64_t{k.v[0]} * 0x9E3779B97F4A7C15ull) ^
           (std::uint64_t{k.v[1]} * 0xC2B2AE3D27D4EB4Full) ^
           (std::uint64_t{k.v[2]} * 0x165667B1ull);
  }
};

}  // namespace

struct SurfaceProofCache::Entries {
  std::unordered_map<CornerKey, TriangleResult, CornerKeyHash> proven;
  std::size_t hits = 0;
};

class SurfaceProofCacheAccess {
 public:
  static SurfaceProofCache::Entries& of(SurfaceProofCache& cache) { return *cache.entries_; }
};

SurfaceProofCache::SurfaceProofCache() : entries_(std::make_unique<Entries>()) {}
SurfaceProofCache::~SurfaceProofCache() = default;
SurfaceProofCache::SurfaceProofCache(SurfaceProofCache&&) noexcept = default;
SurfaceProofCache& SurfaceProofCache::operator=(SurfaceProofCache&&) noexcept = default;
std::size_t SurfaceProofCache::size() const {
  return entries_ ? entries_->proven.size() : 0;
}
std::size_t SurfaceProofCache::hits() const {
  return entries_ ? entries_->hits : 0;
}

struct SurfaceReferenceIndex::Parts {
  const Mesh* of = nullptr;  // the reference it was made of
  std::size_t vertices = 0, triangles = 0;
  std::optional<Fans> fans;
  std::optional<LazyBoxes> boxes;
  double facing = 1;
};

class SurfaceReferenceIndexAccess {
 public:
  static SurfaceReferenceIndex::Parts& of(SurfaceReferenceIndex& index) { return *index.parts_; }
};

SurfaceReferenceIndex::SurfaceReferenceIndex() : parts_(std::make_unique<Parts>()) {}
SurfaceReferenceIndex::~SurfaceReferenceIndex() = default;
SurfaceReferenceIndex::SurfaceReferenceIndex(SurfaceReferenceIndex&&) noexcept = default;
SurfaceReferenceIndex& SurfaceReferenceIndex::operator=(SurfaceReferenceIndex&&) noexcept = default;

namespace {

// Fills `parts` for `reference`.
void buildIndex(const Mesh& reference, unsigned threads, SurfaceReferenceIndex::Parts& parts) {
  parts.of = &reference;
  parts.vertices = reference.vertices_s.size();
  parts.triangles = reference.triangles.size();
  parts.fans.emplace(reference, threads);
  parts.boxes.emplace(reference);
  // The reference's winding on the sphere: the sign most of its triangles
  // have (triangulateScan winds them all one way).
  std::size_t negative = 0;
  for (const auto& t : reference.triangles) {
    negative += at(reference, t[0]).dot(at(reference, t[1]).cross(at(reference, t[2]))) < 0;
  }
  parts.facing = 2 * negative >= reference.triangles.size() ? -1.0 : 1.0;
}

// The provers of one proof, handed to its chunks as they start and back as
// they end: a prover's marks span the whole reference, so one per chunk
// would clear that much memory hundreds of times. Which prover a chunk gets
// changes nothing in its results (each triangle's proof starts afresh).
class ProverPool {
 public:
  ProverPool(const Mesh& reference, const Fans& fans, const LazyBoxes& boxes, double facing,
             const SurfaceProofParams& params)
      : reference_(reference), fans_(fans), boxes_(boxes), facing_(facing), params_(params) {}

  std::unique_ptr<TriangleProof> take() {
    {
      const std::lock_guard<std::mutex> lock(mutex_);
      if (!idle_.empty()) {
        auto prover = std::move(idle_.back());
        idle_.pop_back();
        return prover;
      }
    }
    return std::make_unique<TriangleProof>(reference_, fans_, boxes_, facing_, params_);
  }
  void give(std::unique_ptr<TriangleProof> prover) {
    const std::lock_guard<std::mutex> lock(mutex_);
    idle_.push_back(std::move(prover));
  }

 private:
  const Mesh& reference_;
  const Fans& fans_;
  const LazyBoxes& boxes_;
  double facing_;
  const SurfaceProofParams& params_;
  std::mutex mutex_;
  std::vector<std::unique_ptr<TriangleProof>> idle_;
};

// The exact distance from p to the reference surface, by every triangle
// whose box comes within the best distance found so far.
double exactDistance(const Vec3& p, const Mesh& reference, double guess) {
  double best = guess;
  double best_exact = kInf;
  for (const auto& t : reference.triangles) {
    const Vec3 a = at(reference, t[0]), b = at(reference, t[1]), c = at(reference, t[2]);
    const Vec3 lo = a.cwiseMin(b).cwiseMin(c), hi = a.cwiseMax(b).cwiseMax(c);
    const Vec3 gap = (lo - p).cwiseMax(p - hi).cwiseMax(Vec3::Zero());
    if (gap.squaredNorm() > best * best) continue;
    const double d = pointTriangleDistance(p, a, b, c);
    best_exact = std::min(best_exact, d);
    best = std::min(best, d);
  }
  return best_exact;
}

// What proveSurfaceBound's passes over the final triangles share.
struct ProofInputs {
  const Mesh& final_mesh;
  const Mesh& reference;
  const std::vector<std::uint32_t>& ref_of;  // per final vertex, its reference vertex
  const SurfaceProofParams& params;
  unsigned threads;
};

// params.refine_rounds rounds, each proving again the triangles whose bound
// is most over the attained value, the largest first (ties by index: the
// same for any thread count), toward halfway between the attained value and
// the largest bound (each round then halves the gap, by a lower bound or a
// higher attained value), until no bound is more than the tolerance over
// the attained value. The first round takes 32 triangles, each next one
// twice as many. Against each triangle's own candidates (the first pass's):
// a bound against a subset holds; where that lowers nothing and finds no
// point over the target, the nearest part lies farther, and the tight
// pass's candidates (every triangle within its bound) are taken.
// Returns the attained value, raised by the corners the rounds find.
double refineFigure(const ProofInputs& in, ProverPool& provers,
                    std::vector<TriangleResult>& results, double attained) {
  const std::size_t count = results.size();
  std::vector<std::uint32_t> batch;
  std::size_t batch_size = 32;
  for (int round = 0; round < in.params.refine_rounds;
       ++round, batch_size = std::min(2 * batch_size, count)) {
    double top = 0;
    for (const TriangleResult& r : results) {
      if (r.bound < kInf) top = std::max(top, r.bound);
    }
    const double target = std::max(attained + in.params.tolerance_m, 0.5 * (attained + top));
    batch.clear();
    for (std::uint32_t t = 0; t < count; ++t) {
      if (results[t].bound < kInf && results[t].bound > target) batch.push_back(t);
    }
    if (batch.empty()) break;
    const auto before = [&](std::uint32_t x, std::uint32_t y) {
      return results[x].bound > results[y].bound || (results[x].bound == results[y].bound && x < y);
    };
    if (batch.size() > batch_size) {
      std::partial_sort(batch.begin(), batch.begin() + static_cast<std::ptrdiff_t>(batch_size),
                        batch.end(), before);
      batch.resize(batch_size);
    }
    std::vector<TriangleResult> again(batch.size());
    forEachChunk(batch.size(), 8, in.threads, [&](std::size_t, std::size_t begin, std::size_t end) {
      auto prover = provers.take();
      for (std::size_t i = begin; i < end; ++i) {
        const Triangle& tri = in.final_mesh.triangles[batch[i]];
        const std::array<Vec3, 3> p = {at(in.final_mesh, tri[0]), at(in.final_mesh, tri[1]),
                                       at(in.final_mesh, tri[2])};
        const std::array<std::uint32_t, 3> corners = {in.ref_of[tri[0]], in.ref_of[tri[1]],
                                                      in.ref_of[tri[2]]};
        again[i] = prover->prove(p, corners, target, false);
        // Where the nearest part lies past its own candidates, the tight
        // pass's (every triangle within its bound).
        if (!(again[i].bound < results[batch[i]].bound) && again[i].found <= target) {
          const TriangleResult tight =
              prover->prove(p, corners, target, true, results[batch[i]].bound);
          if (tight.bound < again[i].bound) again[i] = tight;
        }
      }
      provers.give(std::move(prover));
    });
    bool lowered = false;
    const double attained_before = attained;
    std::size_t top_found = 0;
    for (std::size_t i = 0; i < batch.size(); ++i) {
      if (again[i].found > again[top_found].found) top_found = i;
      if (again[i].bound < results[batch[i]].bound) {
        results[batch[i]] = again[i];
        lowered = true;
      }
    }
    attained = std::max(attained, exactDistance(again[top_found].found_at, in.reference,
                                                again[top_found].found + 1e-6));
    // Neither way closer: the rounds cannot tighten it further.
    if (!lowered && !(attained > attained_before)) break;
  }
  return attained;
}

}  // namespace

SurfaceProof proveSurfaceBound(const Mesh& final_mesh, const Mesh& reference,
                               const SurfaceProofParams& params, SurfaceProofCache* cache,
                               SurfaceReferenceIndex* index) {
  SurfaceProof out;
  const std::size_t count = final_mesh.triangles.size();
  if (count == 0) return out;
  if (reference.triangles.empty()) {
    out.proven_m = out.attained_m = kInf;
    out.triangle_bounds_m.assign(count, kInf);
    out.unproven_triangles.resize(count);
    for (std::uint32_t t = 0; t < count; ++t) out.unproven_triangles[t] = t;
    return out;
  }
  const unsigned threads = std::clamp(params.threads, 1u, 256u);
  std::optional<SurfaceReferenceIndex> own;  // only where the caller keeps none
  SurfaceReferenceIndex::Parts& parts =
      SurfaceReferenceIndexAccess::of(index ? *index : own.emplace());
  if (parts.of == nullptr) buildIndex(reference, threads, parts);
  assert(parts.of == &reference && parts.vertices == reference.vertices_s.size() &&
         parts.triangles == reference.triangles.size());
  const Fans& fans = *parts.fans;
  const LazyBoxes& boxes = *parts.boxes;
  const double facing = parts.facing;
  const std::vector<std::uint32_t> ref_of = referenceVertices(final_mesh, reference, fans);
  out.index_bytes = fans.bytes() + 4 * ref_of.size();

  // The common case for every triangle at once; the overlay for the rest.
  const surface_index::CornerBounds by_corners =
      surface_index::proveByCorners(final_mesh, reference, fans, ref_of, facing,
                                    params.bound_m - kSurfaceProofRoundingMarginM, threads);

  std::vector<TriangleResult> results(count);
  // Per chunk, the cells of its unproven triangles: what a repair restores.
  constexpr std::size_t kChunk = 256;
  std::vector<std::vector<std::uint32_t>> restore(chunkCount(count, kChunk));
  std::vector<std::vector<std::uint32_t>> restore_first(restore.size());
  SurfaceProofCache::Entries* const known =
      cache != nullptr ? &SurfaceProofCacheAccess::of(*cache) : nullptr;
  std::vector<std::uint8_t> from_cache(count, 0);
  ProverPool provers(reference, fans, boxes, facing, params);
  const bool first_pass = !(params.skip_first_pass && params.retry_unproven);
  forEachChunk(count, kChunk, threads, [&](std::size_t chunk, std::size_t begin, std::size_t end) {
    auto prover = provers.take();
    TriangleProof& proof = *prover;
    for (std::size_t t = begin; t < end; ++t) {
      const Triangle& tri = final_mesh.triangles[t];
      if (known != nullptr) {
        const std::array<std::uint32_t, 3> ids = {ref_of[tri[0]], ref_of[tri[1]], ref_of[tri[2]]};
        const auto it = ids[0] != kNone && ids[1] != kNone && ids[2] != kNone
                            ? known->proven.find(CornerKey(ids))
                            : known->proven.end();
        if (it != known->proven.end()) {
          results[t] = it->second;
          from_cache[t] = 1;
          continue;
        }
      }
      if (by_corners.proven[t]) {
        TriangleResult& r = results[t];
        r.bound = r.found = by_corners.bound[t];
        r.worst = r.found_at = by_corners.worst[t];
        continue;
      }
      if (first_pass) {
        results[t] =
            proof.prove({at(final_mesh, tri[0]), at(final_mesh, tri[1]), at(final_mesh, tri[2])},
                        {ref_of[tri[0]], ref_of[tri[1]], ref_of[tri[2]]}, params.bound_m, false);
        if (results[t].bound + kSurfaceProofRoundingMarginM <= params.bound_m) continue;
      } else {
        results[t].bound = kInf;
      }
      if (!params.retry_unproven) continue;
      // A point of it over the bound: unproven whatever a retry finds, which
      // would only tighten its figure.
      const bool over =
          first_pass && !params.tighten_unproven &&
          exactDistance(results[t].found_at, reference, results[t].found + 1e-6) > params.bound_m;
      if (!over) {
        // Not proven: once more against every reference triangle that can
        // hold the nearest point of a point within the bound (those within
        // bound_m of its box), refined even past a corner found over it.
        const TriangleResult again =
            proof.prove({at(final_mesh, tri[0]), at(final_mesh, tri[1]), at(final_mesh, tri[2])},
                        {ref_of[tri[0]], ref_of[tri[1]], ref_of[tri[2]]}, params.bound_m, true,
                        params.bound_m + params.tolerance_m);
        if (again.bound < results[t].bound) results[t] = again;
        if (results[t].bound + kSurfaceProofRoundingMarginM <= params.bound_m) continue;
      }
      for (const auto c : proof.cells()) {
        const Triangle& cell = reference.triangles[c];
        restore[chunk].insert(restore[chunk].end(), cell.begin(), cell.end());
      }
      proof.under(results[t].worst, restore_first[chunk]);
      proof.under(results[t].found_at, restore_first[chunk]);
    }
    provers.give(std::move(prover));
  });
  if (known != nullptr) {
    // In triangle order, after the parallel part: the same for any thread count.
    for (std::uint32_t t = 0; t < count; ++t) {
      if (from_cache[t]) {
        ++known->hits;
        continue;
      }
      if (!(results[t].bound + kSurfaceProofRoundingMarginM <= params.bound_m)) continue;
      const Triangle& tri = final_mesh.triangles[t];
      known->proven.emplace(CornerKey({ref_of[tri[0]], ref_of[tri[1]], ref_of[tri[2]]}),
                            results[t]);
    }
  }
  // The attained value: the exact distance at the point where the largest
  // distance to one candidate was found (a point of the final surface, so a
  // lower bound of the true largest distance), raised by refineFigure.
  const auto largest = [&](auto key) {
    std::size_t best = 0;
    for (std::size_t t = 1; t < count; ++t) {
      if (key(results[t]) > key(results[best])) best = t;
    }
    return best;
  };
  const TriangleResult& top = results[largest([](const TriangleResult& r) { return r.found; })];
  double attained = top.found < kInf ? exactDistance(top.found_at, reference, top.found + 1e-6) : 0;
  // With a triangle unproven the caller repairs and proves again: the
  // figure of this mesh is not the one reported.
  const bool unproven = std::any_of(results.begin(), results.end(), [&](const TriangleResult& r) {
    return r.bound + kSurfaceProofRoundingMarginM > params.bound_m;
  });
  if (!unproven) {
    attained =
        refineFigure({final_mesh, reference, ref_of, params, threads}, provers, results, attained);
  }
  out.triangle_bounds_m.resize(count);
  for (std::size_t t = 0; t < count; ++t) {
    const TriangleResult& r = results[t];
    const double bound = r.bound + kSurfaceProofRoundingMarginM;
    out.triangle_bounds_m[t] = bound;
    out.proven_m = std::max(out.proven_m, bound);
    out.pieces += r.pieces;
    out.open_pieces += r.open;
    out.subdivided_triangles += r.subdivided;
    if (bound > params.bound_m) out.unproven_triangles.push_back(static_cast<std::uint32_t>(t));
  }
  for (const auto& list : restore) {
    out.restore_vertices.insert(out.restore_vertices.end(), list.begin(), list.end());
  }
  for (const auto& list : restore_first) {
    out.restore_first.insert(out.restore_first.end(), list.begin(), list.end());
  }
  if (!out.unproven_triangles.empty()) {
    // The final mesh's own vertices too, so a repair never loses what holds.
    for (const auto r : ref_of) {
      if (r == kNone) continue;
      out.restore_vertices.push_back(r);
      out.restore_first.push_back(r);
    }
  }
  for (auto* list : {&out.restore_vertices, &out.restore_first}) {
    std::sort(list->begin(), list->end());
    list->erase(std::unique(list->begin(), list->end()), list->end());
  }
  out.attained_m = std::min(out.proven_m, attained);
  return out;
}

}  // namespace ta::meshing
