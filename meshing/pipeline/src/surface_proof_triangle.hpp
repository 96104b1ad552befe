#pragma once
// Private to the surface proof (surface_proof.cpp): the proof of one final
// triangle against the reference, on one thread. Its footprint's walk and
// the edge-on path are in surface_proof_triangle.cpp, the overlay of its
// cells in surface_proof_overlay.cpp.

#include <array>
#include <cstddef>
#include <cstdint>
#include <deque>
#include <unordered_map>
#include <utility>
#include <vector>

#include "surface_proof_index.hpp"
#include "surface_proof_pieces.hpp"
#include "ta/core/mesh.hpp"
#include "ta/meshing/surface_proof.hpp"

namespace ta::meshing::surface_index {

struct TriangleResult {
  double bound = 0;
  Vec3 worst = Vec3::Zero();  // a point of the triangle where the bound is reached or nearly
  double found = 0;           // the largest distance to one candidate met at a corner
  Vec3 found_at = Vec3::Zero();
  bool subdivided = false;
  std::size_t pieces = 0;
  std::size_t open = 0;
};

// The proof of one final triangle at a time, on one thread.
class TriangleProof {
 public:
  // `facing`: the sign of det(corners) of the reference's triangles (those
  // wound otherwise are folds).
  TriangleProof(const Mesh& reference, const Fans& fans, const LazyBoxes& boxes, double facing,
                const SurfaceProofParams& params)
      : ref_(reference),
        fans_(fans),
        boxes_(boxes),
        params_(params),
        facing_(facing),
        seen_(reference.triangles.size(), 0) {}

  // `corners`: the triangle's reference vertices (kNone where it has none).
  // Pieces are refined until within `target_m` (at most params.bound_m).
  TriangleResult prove(const std::array<Vec3, 3>& p, const std::array<std::uint32_t, 3>& corners,
                       double target_m, bool tight, double reach_m = 0);

  // The reference triangles the last triangle's walk met (its footprint's
  // and, edge-on, its corners'): what a repair must restore.
  const std::vector<std::uint32_t>& cells() const { return pool_; }

  // Into `out`, the corners of the triangle of the last walk's pool whose
  // cone holds x's ray (none if none does: x is over a hole).
  void under(const Vec3& x, std::vector<std::uint32_t>& out) const;

 private:
  double goal() const { return target_ - kSurfaceProofRoundingMarginM; }
  // Once a corner over the bound is found (the triangle is unproven
  // whatever comes), that corner's distance plus the tolerance, so the
  // figure reported is tight.
  double pieceGoal() { return found() > goal() ? found_ + params_.tolerance_m : goal(); }

  bool fresh(std::uint32_t t) {
    if (seen_[t] == stamp_) return false;
    seen_[t] = stamp_;
    return true;
  }

  void nextStamp() {
    if (++stamp_ == 0) {
      std::fill(seen_.begin(), seen_.end(), 0);
      stamp_ = 1;
    }
  }

  // The reference triangles whose cones meet the triangle's (pool_), by a
  // walk across the edges that meet it from the corners' fans, and the
  // reference boundary edges that meet it (boundary_): a triangle's part
  // of the footprint holds no reference boundary but those, so wherever
  // none of them enters a piece, the reference covers the piece whole once
  // any cell in it has area (the part of a connected cone that the
  // reference covers has no edge inside it), provided no triangle on the
  // way is folded (wound against the final one).
  //
  // `narrow`: of the corners' fans, only the triangles that may reach into
  // the footprint's angle at their corner start the walk (all of them if
  // none does): the footprint's triangles are reached from those.
  void walk(const Cone& cone, const std::array<std::uint32_t, 3>& corners, bool narrow);

  // ring_: reference triangle t and the triangles around its corners, where
  // the nearest point of a point over t's cell most often is (made once a
  // final triangle).
  void fillRing(std::uint32_t t);

  // A bound of the convex polygon `poly` of one cell (points of the final
  // plane) against ring_: the smaller of the min over its triangles of the
  // largest corner distance to one, and the largest corner distance to
  // them all plus the polygon's radius; halved while over `target` and no
  // corner is (cell_found_: the largest such corner distance, at
  // cell_found_at_). `worst`: where the bound returned is reached.
  double cellPieces(const std::vector<Vec3>& poly, int depth, double target, Vec3& worst);

  // The common case, without clipping: a footprint the pool covers (no
  // reference boundary edge meets it, no cell folded). Every cell is convex
  // on the final plane, so within its corners' largest distance to its
  // triangle R; its corners are R's vertices inside the footprint, the
  // crossings of R's edges with the footprint's sides, and the final
  // corners inside R's cone. Each corner q is paired with the point p of R
  // on its ray, and |q - p| (at least q's distance to R) stands for it
  // unless over the goal, where the exact distance is taken. False, and
  // result_ untouched, when a cell folds or is over the goal: the full
  // overlay decides then.
  bool coveredBound(const Cone& cone, const std::array<std::uint32_t, 3>& corners, double target);

  // A piece of the triangle: split along a reference boundary edge's plane
  // while one enters it; then the overlay of its cells if the reference
  // covers it, else the distance of its corners to one fixed triangle (a
  // piece over a hole, bounded by the rim's edges).
  //
  // `level` counts the pieces on the way here: level_pool_[level] holds the
  // pool's triangles that may meet the piece and level_boundary_[level] the
  // boundary_ entries that may (a superset of those of every piece inside
  // it, so each piece tests only what its parent could not rule out).
  void region(Piece piece, int depth, std::size_t level = 0);

  // Each cell of the piece bounded against a set of fixed triangles (the
  // smallest largest corner distance to one of them), and found_ raised to
  // the largest corner distance to them all (near the true distance when
  // they hold the nearest points; over it when not, which only stops the
  // first pass early and sends the triangle to the tight one).
  void tighten(const Piece& piece, const std::vector<std::uint32_t>& pool, double& bound,
               Vec3& worst);

  // Grows the per-level lists to hold `level`. A deque: a piece holds
  // references to its own level's lists while deeper ones are added.
  void levels(std::size_t level) {
    while (level_pool_.size() <= level) {
      level_pool_.emplace_back();
      level_boundary_.emplace_back();
    }
  }

  // Into `out`, the triangles of `pool` that no plane of `piece` (its
  // planes() taken) parts from it, within kCoverSlack: every one whose cone
  // meets the piece's, and a few that only come close.
  void keepMeeting(const Piece& piece, const std::vector<std::uint32_t>& pool,
                   std::vector<std::uint32_t>& out) const;

  // The piece cut in two across its longest chord, by a plane through S's
  // origin.
  std::array<Piece, 2> bisect(const Piece& piece);

  // How far the hairline along a side, within kCoverSlack of its plane, can
  // reach from the side on the triangle's plane: the angle there, times the
  // range, over the cosine of the incidence (at its smallest, |offset| /
  // (|normal| r) at the farthest corner r).
  double alongMargin(const Piece& piece) const {
    double r = 0;
    for (const Vec3& p : piece.v) r = std::max(r, p.norm());
    return 2 * kCoverSlack * r * r * normal_.norm() / std::abs(offset_);
  }

  // The corners `points[0, n)` against the fixed-triangle candidates: into
  // `nearest`, each corner's distance to the nearest of them; returned, the
  // smallest over candidates of the largest corner distance to that one.
  double againstCandidates(const Vec3* points, std::size_t n, std::vector<double>& nearest) const {
    return againstSet(corners_, points, n, nearest);
  }
  double againstCandidatesFrom(const Vec3* points, std::size_t n, std::vector<double>& nearest,
                               double fixed) const {
    return againstSetFrom(corners_, points, n, nearest, fixed);
  }

  void raiseFound(double d, const Vec3& p) {
    if (d > found_) {
      found_ = d;
      found_at_ = p;
      found_exact_ = false;
    }
  }

  // found_ where it decides (the refinement stops near it): a distance the
  // point truly has. A corner's distance to the candidates is more than
  // that where they miss the nearest part (seen near edge-on, it lies along
  // the ray past the cell's triangle), so it is taken against the whole
  // reference first.
  double found() {
    if (!found_exact_ && found_ > goal() - params_.tolerance_m) {
      found_ = exactUpTo(found_at_, found_);
      found_exact_ = true;
    }
    return found_;
  }

  // The distance from p to the reference, or `cap` if that is less.
  double exactUpTo(const Vec3& p, double cap) const;

  void record(double bound, const Vec3& worst) {
    if (found_ > result_.found) {
      result_.found = found_;
      result_.found_at = found_at_;
    }
    if (bound > result_.bound) {
      result_.bound = bound;
      result_.worst = worst;
    }
  }

  // The bound of the cell in lifted_ of reference triangle t (corners r):
  // the smaller of its corners' largest distance to t and to each of t's
  // neighbours (near an edge the nearest point may be across it); and the
  // corner where it is reached.
  std::pair<double, std::size_t> cellBound(std::uint32_t t, const std::array<Vec3, 3>& r) const;

  // The fixed-triangle candidates, once per final triangle: the pool and
  // the triangles around its vertices; refining for the figure (tight_),
  // every triangle reached from those across vertices whose box comes
  // within reach_ of the final triangle's (where the nearest point of each
  // of its points lies, reach_ being a bound on their distances).
  void widenCandidates();

  // A triangle piece of an edge-on triangle: the smaller of the min over
  // candidates of its largest corner distance to that one, and its largest
  // corner distance to them all plus its radius (distance to a set is
  // 1-Lipschitz); split 4-way while over the goal.
  void piece(const std::array<Vec3, 3>& p, int depth);

  const Mesh& ref_;
  const Fans& fans_;
  const LazyBoxes& boxes_;
  const SurfaceProofParams& params_;
  const double facing_;
  std::vector<std::uint32_t> seen_;  // per reference triangle: the stamp of the last visit
  std::uint32_t stamp_ = 0;
  TriangleResult result_;
  double found_ = 0;         // the largest corner distance to the candidates met
  bool found_exact_ = true;  // found_ measured against the whole reference (found())
  Vec3 found_at_ = Vec3::Zero();
  double target_ = 0;
  bool tight_ = false;  // refine a triangle over the bound too, for the figure
  double reach_ = 0;
  Vec3 box_lo_ = Vec3::Zero(), box_hi_ = Vec3::Zero();
  double sign_ = 1, offset_ = 0;
  Vec3 normal_ = Vec3::Zero();
  bool candidates_ready_ = false;
  std::vector<std::uint32_t> pool_;
  std::vector<std::array<std::uint32_t, 2>> boundary_;
  std::vector<std::size_t> used_;  // boundary_ entries split along, on the way to this piece
  std::deque<std::vector<std::uint32_t>> level_pool_;  // region: per level, the pool that may meet
  std::deque<std::vector<std::size_t>> level_boundary_;  // region: per level, boundary_ that may
  std::vector<Vec3> poly_, scratch_, lifted_;
  std::vector<Vec3> partner_;  // per lifted_ corner in coveredBound, the point of R on its ray
  // The ring of the last fillRing; those made since the final triangle's
  // proof began are kept (its pieces meet the same cells again), in
  // rings_[0, rings_used_), by reference triangle in ring_of_.
  const TriangleSet* ring_ = nullptr;
  std::vector<TriangleSet> rings_;
  std::size_t rings_used_ = 0;
  std::unordered_map<std::uint32_t, std::uint32_t> ring_of_;
  std::vector<std::uint32_t> ring_ids_;
  double cell_found_ = 0;  // cellPieces: the largest corner distance met, at cell_found_at_
  Vec3 cell_found_at_ = Vec3::Zero();
  std::vector<double> nearest_;
  TriangleSet corners_;
};

}  // namespace ta::meshing::surface_index
