// The proof of direction (b) (surface_proof.hpp): each final triangle's
// footprint overlaid on the reference triangles, a convex bound per cell.
#include "ta/meshing/surface_proof.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <deque>
#include <limits>
#include <memory>
#include <mutex>
#include <unordered_map>
#include <vector>

#include "parallel_chunks.hpp"
#include "surface_proof_index.hpp"
#include "surface_proof_sides.hpp"

namespace ta::meshing {
namespace {

using surface_index::at;
using surface_index::Fans;
using surface_index::kNone;
using surface_index::LazyBoxes;
using surface_index::pointTriangleDistance;
using surface_index::referenceVertices;
using surface_index::Vec3;
constexpr double kInf = std::numeric_limits<double>::infinity();
// Relative slack of the coverage tests: a reference edge this close to a
// final triangle's footprint counts as meeting it (the safe side: the
// triangle then takes the subdivision path).
constexpr double kCoverSlack = 1e-9;
// At most this many fixed-triangle candidates for one final triangle.
constexpr std::size_t kMaxCandidates = 1u << 14;
// Levels of halving of one cell over its target, at most.
constexpr int kCellDepth = 10;

// A final triangle's cone (the directions seen from S's origin through it)
// and its plane (normal.dot(x) = offset).
struct Cone {
  std::array<Vec3, 3> corner;
  Vec3 normal;
  double offset = 0;
  double area = 0;
  double sign = 1;  // the winding's sign on the sphere, det(corners)
  bool proper = false;

  explicit Cone(const std::array<Vec3, 3>& p) : corner(p) {
    const double det = p[0].dot(p[1].cross(p[2]));
    const double scale = p[0].norm() * p[1].norm() * p[2].norm();
    sign = det < 0 ? -1 : 1;
    normal = (p[1] - p[0]).cross(p[2] - p[0]);
    offset = normal.dot(p[0]);
    area = 0.5 * normal.norm();
    // Edge-on to the sensor (the cone flat) or with no area: no overlay.
    proper = std::abs(det) > 1e-9 * scale && area > 0 && std::abs(offset) > 0;
  }
};

double polygonArea(const std::vector<Vec3>& poly) {
  Vec3 sum = Vec3::Zero();
  for (std::size_t k = 1; k + 1 < poly.size(); ++k) {
    sum += (poly[k] - poly[0]).cross(poly[k + 1] - poly[0]);
  }
  return 0.5 * sum.norm();
}

// Every point of the piece is within this of one of its corners: its
// circumradius, or its longest edge when that is less (flat pieces).
double pieceRadius(const std::array<Vec3, 3>& p) {
  const double a = (p[1] - p[2]).norm(), b = (p[2] - p[0]).norm(), c = (p[0] - p[1]).norm();
  const double longest = std::max({a, b, c});
  const double twice_area = (p[1] - p[0]).cross(p[2] - p[0]).norm();
  if (!(twice_area > 0)) return longest;
  return std::min(longest, a * b * c / (2 * twice_area));
}

struct TriangleResult {
  double bound = 0;
  Vec3 worst = Vec3::Zero();  // a point of the triangle where the bound is reached or nearly
  double found = 0;           // the largest distance to one candidate met at a corner
  Vec3 found_at = Vec3::Zero();
  bool subdivided = false;
  std::size_t pieces = 0;
  std::size_t open = 0;
};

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

namespace {

// A convex polygon of the final triangle's plane, wound as the triangle,
// with the planes through S's origin and each side (m[i].dot(d) >= 0 inside).
struct Piece {
  std::vector<Vec3> v;
  std::vector<Vec3> m;
  std::vector<double> m_norm;

  void planes(double sign) {
    m.resize(v.size());
    m_norm.resize(v.size());
    for (std::size_t i = 0; i < v.size(); ++i) {
      m[i] = sign * v[i].cross(v[(i + 1) % v.size()]);
      m_norm[i] = m[i].norm();
    }
  }

  // Whether the segment a-b meets the piece's cone widened by kCoverSlack,
  // beyond touching it at a corner it shares or running along a side
  // (within the slack of a side's plane: then `along` is set, and the
  // hairline between, which the reference may not cover, is what
  // alongMargin pays for). A segment from a corner of a convex cone enters
  // it at once or never, so there the two planes through the corner tell.
  bool meets(const Vec3& a, const Vec3& b, bool& along) const {
    const std::size_t n = v.size();
    std::size_t ka = n, kb = n;
    for (std::size_t k = 0; k < n; ++k) {
      if (v[k] == a) ka = k;
      if (v[k] == b) kb = k;
    }
    if (ka < n && kb < n) return false;
    if (ka < n || kb < n) {
      const std::size_t k = ka < n ? ka : kb;
      const Vec3& p = ka < n ? b : a;
      const std::size_t before = (k + n - 1) % n;
      const double reach = p.norm();
      const double fk = m[k].dot(p), fb = m[before].dot(p);
      const double sk = kCoverSlack * m_norm[k] * reach, sb = kCoverSlack * m_norm[before] * reach;
      if (!(fk > -sk && fb > -sb)) return false;
      if (fk <= sk || fb <= sb) {
        along = true;
        return false;
      }
      return true;
    }
    const double reach = std::max(a.norm(), b.norm());
    double lo = 0, hi = 1;
    for (std::size_t i = 0; i < n; ++i) {
      const double slack = kCoverSlack * m_norm[i] * reach;
      const double da = m[i].dot(a), db = m[i].dot(b);
      if (std::abs(da) <= slack && std::abs(db) <= slack) {
        along = true;
        return false;
      }
      const double fa = da + slack, fb = db + slack;
      if (fa < 0 && fb < 0) return false;
      if (fa < 0 || fb < 0) {
        const double t = fa / (fa - fb);
        if (fa < 0) {
          lo = std::max(lo, t);
        } else {
          hi = std::min(hi, t);
        }
      }
    }
    return lo <= hi;
  }
};

// Keeps the part of `poly` where n.dot(x) >= 0 (Sutherland-Hodgman, one plane).
void clipByPlane(const Vec3& n, std::vector<Vec3>& poly, std::vector<Vec3>& scratch) {
  scratch.clear();
  for (std::size_t k = 0; k < poly.size(); ++k) {
    const Vec3& a = poly[k];
    const Vec3& b = poly[(k + 1) % poly.size()];
    const double fa = n.dot(a), fb = n.dot(b);
    if (fa >= 0) scratch.push_back(a);
    if ((fa >= 0) != (fb >= 0)) scratch.push_back(a + (b - a) * (fa / (fa - fb)));
  }
  poly.swap(scratch);
}

// Every point of a convex polygon is within this of one of its corners:
// its diameter (the farthest pair of corners), or twice the farthest
// corner's distance from their mean (a ball about the mean holds them all,
// so the polygon too) when that is less.
double polygonRadius(const std::vector<Vec3>& poly) {
  Vec3 mean = Vec3::Zero();
  for (const Vec3& p : poly) mean += p;
  mean /= static_cast<double>(poly.size());
  double r = 0, diameter = 0;
  for (std::size_t i = 0; i < poly.size(); ++i) {
    r = std::max(r, (poly[i] - mean).norm());
    for (std::size_t j = i + 1; j < poly.size(); ++j)
      diameter = std::max(diameter, (poly[i] - poly[j]).norm());
  }
  return std::min(2 * r, diameter);
}

// The points [points, points + n) against a set of fixed triangles: into
// `nearest`, each point's distance to the nearest of them; returned, the
// smallest over the set of the largest point distance to one (a convex
// piece with these corners is within it: distance to one triangle is
// convex).
double againstSet(const std::vector<std::array<Vec3, 3>>& set, const Vec3* points, std::size_t n,
                  std::vector<double>& nearest) {
  nearest.assign(n, kInf);
  double fixed = kInf;
  for (const auto& c : set) {
    // A point's distance to c is at least its distance to c's bounding
    // sphere (1 nm wider than rounding can make it): where that cannot
    // lower the point's nearest, and c can no longer lower `fixed`, the
    // exact distance is not needed. The results are those of measuring all.
    const Vec3 centre = (c[0] + c[1] + c[2]) / 3.0;
    const double radius =
        std::sqrt(std::max({(c[0] - centre).squaredNorm(), (c[1] - centre).squaredNorm(),
                            (c[2] - centre).squaredNorm()})) +
        1e-9;
    double far = 0;
    bool over = false;  // far >= fixed already: c cannot lower it
    for (std::size_t k = 0; k < n; ++k) {
      const double below = (points[k] - centre).norm() - radius;
      if (!over && below >= fixed) over = true;
      if (over && below >= nearest[k]) continue;
      const double d = pointTriangleDistance(points[k], c[0], c[1], c[2]);
      nearest[k] = std::min(nearest[k], d);
      if (!over) {
        far = std::max(far, d);
        over = far >= fixed;
      }
    }
    if (!over) fixed = std::min(fixed, far);
  }
  return fixed;
}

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
                       double target_m, bool tight, double reach_m = 0) {
    result_ = {};
    found_ = 0;
    tight_ = tight;
    reach_ = reach_m;
    box_lo_ = p[0].cwiseMin(p[1]).cwiseMin(p[2]);
    box_hi_ = p[0].cwiseMax(p[1]).cwiseMax(p[2]);
    target_ = std::min(target_m, params_.bound_m);
    found_ = 0;
    found_exact_ = true;
    candidates_ready_ = false;
    for (const auto c : corners) {
      if (c == kNone) {
        result_.bound = kInf;  // not a decimation of the reference: nothing to start from
        result_.worst = p[0];
        return result_;
      }
    }
    const Cone cone(p);
    // The fast path needs only the triangles that meet the footprint; the
    // overlay, if it comes to that, the corners' whole fans too (its
    // candidates where the footprint leaves the reference).
    walk(cone, corners, cone.proper);
    if (!cone.proper) {
      // Edge-on to the sensor: no footprint to overlay; pieces against the
      // triangles around the corners and theirs.
      result_.subdivided = true;
      widenCandidates();
      piece(p, 0);
      return result_;
    }
    sign_ = cone.sign;
    normal_ = cone.normal;
    offset_ = cone.offset;
    if (boundary_.empty() && coveredBound(cone, corners, tight ? target_ : goal())) return result_;
    walk(cone, corners, false);
    Piece whole;
    whole.v.assign(p.begin(), p.end());
    used_.clear();
    region(std::move(whole), 0);
    return result_;
  }

  // The reference triangles the last triangle's walk met (its footprint's
  // and, edge-on, its corners'): what a repair must restore.
  const std::vector<std::uint32_t>& cells() const { return pool_; }

  // Into `out`, the corners of the triangle of the last walk's pool whose
  // cone holds x's ray (none if none does: x is over a hole).
  void under(const Vec3& x, std::vector<std::uint32_t>& out) const {
    for (const std::uint32_t t : pool_) {
      const Triangle& tri = ref_.triangles[t];
      const Vec3 r[3] = {at(ref_, tri[0]), at(ref_, tri[1]), at(ref_, tri[2])};
      bool in = true;
      for (int k = 0; k < 3 && in; ++k) in = facing_ * r[k].cross(r[(k + 1) % 3]).dot(x) >= 0;
      if (!in) continue;
      out.insert(out.end(), tri.begin(), tri.end());
      return;
    }
  }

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
  void walk(const Cone& cone, const std::array<std::uint32_t, 3>& corners, bool narrow) {
    nextStamp();
    pool_.clear();
    boundary_.clear();
    Piece whole;
    if (cone.proper) {
      whole.v.assign(cone.corner.begin(), cone.corner.end());
      whole.planes(cone.sign);
    }
    for (int i = 0; i < 3 && narrow; ++i) {
      // The planes of the two sides at corner i, whose angle is the footprint's there.
      const Vec3& m_out = whole.m[static_cast<std::size_t>(i)];
      const Vec3& m_in = whole.m[static_cast<std::size_t>((i + 2) % 3)];
      const double slack_out = kCoverSlack * whole.m_norm[static_cast<std::size_t>(i)],
                   slack_in = kCoverSlack * whole.m_norm[static_cast<std::size_t>((i + 2) % 3)];
      const std::uint32_t c = corners[static_cast<std::size_t>(i)];
      for (const std::uint32_t* t = fans_.begin(c); t != fans_.end(c); ++t) {
        const Triangle& tri = ref_.triangles[*t];
        bool beyond_out = true, beyond_in = true;
        for (const auto v : tri) {
          if (v == c) continue;
          const Vec3 x = at(ref_, v);
          const double reach = x.norm();
          beyond_out = beyond_out && m_out.dot(x) < -slack_out * reach;
          beyond_in = beyond_in && m_in.dot(x) < -slack_in * reach;
        }
        if (!beyond_out && !beyond_in && fresh(*t)) pool_.push_back(*t);
      }
    }
    if (pool_.empty()) {
      for (const auto c : corners) {
        for (const std::uint32_t* t = fans_.begin(c); t != fans_.end(c); ++t) {
          if (fresh(*t)) pool_.push_back(*t);
        }
      }
    }
    if (!cone.proper) return;
    for (std::size_t head = 0; head < pool_.size(); ++head) {
      const std::uint32_t t = pool_[head];
      const Triangle& tri = ref_.triangles[t];
      for (int k = 0; k < 3; ++k) {
        const std::uint32_t a = tri[k], b = tri[(k + 1) % 3];
        const std::uint32_t u = fans_.across(t, a, b);
        // Already in the pool: nothing to learn from the edge.
        if (u != kNone && seen_[u] == stamp_) continue;
        // An edge along a side is walked across as one that enters: the
        // hairline between may hold its far side.
        bool along = false;
        if (!whole.meets(at(ref_, a), at(ref_, b), along) && !along) continue;
        if (u == kNone) {
          boundary_.push_back({a, b});
        } else {
          seen_[u] = stamp_;
          pool_.push_back(u);
        }
      }
    }
  }

  // ring_: reference triangle t and the triangles around its corners, where
  // the nearest point of a point over t's cell most often is.
  void fillRing(std::uint32_t t) {
    ring_.clear();
    ring_ids_.clear();
    ring_ids_.push_back(t);
    for (const auto v : ref_.triangles[t]) {
      for (const std::uint32_t* u = fans_.begin(v); u != fans_.end(v); ++u) {
        if (std::find(ring_ids_.begin(), ring_ids_.end(), *u) == ring_ids_.end())
          ring_ids_.push_back(*u);
      }
    }
    for (const auto u : ring_ids_) {
      const Triangle& nt = ref_.triangles[u];
      ring_.push_back({at(ref_, nt[0]), at(ref_, nt[1]), at(ref_, nt[2])});
    }
  }

  // A bound of the convex polygon `poly` of one cell (points of the final
  // plane) against ring_: the smaller of the min over its triangles of the
  // largest corner distance to one, and the largest corner distance to
  // them all plus the polygon's radius; halved while over `target` and no
  // corner is (cell_found_: the largest such corner distance, at
  // cell_found_at_). `worst`: where the bound returned is reached.
  double cellPieces(const std::vector<Vec3>& poly, int depth, double target, Vec3& worst) {
    const double fixed = againstSet(ring_, poly.data(), poly.size(), nearest_);
    const auto top = std::max_element(nearest_.begin(), nearest_.end()) - nearest_.begin();
    const double corners_max = nearest_[static_cast<std::size_t>(top)];
    if (corners_max > cell_found_) {
      cell_found_ = corners_max;
      cell_found_at_ = poly[static_cast<std::size_t>(top)];
    }
    const double bound = std::min(fixed, corners_max + polygonRadius(poly));
    if (bound <= target || corners_max > target || depth >= kCellDepth) {
      worst = poly[static_cast<std::size_t>(top)];
      return bound;
    }
    Piece whole;
    whole.v = poly;
    double out = 0;
    for (Piece& half : bisect(whole)) {
      if (half.v.size() < 3) continue;
      Vec3 at_half = half.v[0];
      const double b = cellPieces(half.v, depth + 1, target, at_half);
      if (b > out) {
        out = b;
        worst = at_half;
      }
    }
    return out;
  }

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
  bool coveredBound(const Cone& cone, const std::array<std::uint32_t, 3>& corners, double target) {
    std::array<Vec3, 3> side;
    std::array<double, 3> slack;
    double reach = 0;
    for (const Vec3& c : cone.corner) reach = std::max(reach, c.norm());
    for (int i = 0; i < 3; ++i) {
      side[i] = cone.sign * cone.corner[i].cross(cone.corner[(i + 1) % 3]);
      slack[i] = kCoverSlack * side[i].norm() * reach;
    }
    // No boundary edge meets the footprint and every edge of the pool that
    // does was walked across, so the pool's cones hold all of it or none
    // of its inside: one point inside (the centroid's ray) in a cell tells.
    // Without it, a triangle spanning a hole whose rim leaves through its
    // corners alone would pass on empty cells.
    const Vec3 centre = cone.corner[0] + cone.corner[1] + cone.corner[2];
    bool centre_covered = false;
    double bound = 0, found_here = 0;
    Vec3 worst = cone.corner[0], found_here_at = cone.corner[0];
    std::array<Vec3, 3> r;
    const auto lift = [&](const Vec3& x) {
      const double towards = normal_.dot(x);
      if (!(towards * offset_ > 0)) return false;
      lifted_.push_back(x * (offset_ / towards));
      partner_.push_back(x);
      return true;
    };
    for (const std::uint32_t t : pool_) {
      const Triangle& tri = ref_.triangles[t];
      r = {at(ref_, tri[0]), at(ref_, tri[1]), at(ref_, tri[2])};
      const double det = r[0].dot(r[1].cross(r[2]));
      if (!(det * facing_ > 0)) return false;
      // f[i][k]: R's corner k against the footprint's side i.
      double f[3][3];
      bool apart = false;
      for (int i = 0; i < 3; ++i) {
        // Beyond side i, or one of the two final corners on it.
        int beyond = 0;
        for (int k = 0; k < 3; ++k) {
          f[i][k] = side[i].dot(r[k]);
          beyond += f[i][k] < -slack[i] || tri[k] == corners[i] || tri[k] == corners[(i + 1) % 3];
        }
        apart = apart || beyond == 3;
      }
      // A side's plane parts the two cones: no cell, or only a final corner.
      if (apart) continue;
      lifted_.clear();
      partner_.clear();
      for (int k = 0; k < 3; ++k) {
        const int l = (k + 1) % 3;
        const bool own = tri[k] == corners[0] || tri[k] == corners[1] || tri[k] == corners[2];
        if (!own && f[0][k] >= -slack[0] && f[1][k] >= -slack[1] && f[2][k] >= -slack[2] &&
            !lift(r[k]))
          return false;
        for (int i = 0; i < 3; ++i) {
          const double fa = f[i][k], fb = f[i][l];
          // Along the side (both ends on its plane): its ends stand for the
          // crossings, taken above when inside.
          if (std::abs(fa) <= slack[i] && std::abs(fb) <= slack[i]) continue;
          if ((fa < -slack[i] && fb < -slack[i]) || (fa > slack[i] && fb > slack[i])) continue;
          const double s = std::clamp(fa / (fa - fb), 0.0, 1.0);
          bool in = true;
          for (int j = 0; j < 3 && in; ++j) {
            in = j == i || f[j][k] + s * (f[j][l] - f[j][k]) >= -slack[j];
          }
          if (in && !lift(r[k] + s * (r[l] - r[k]))) return false;
        }
      }
      // The final corners inside R's cone that are not R's own.
      const Vec3 n_r = (r[1] - r[0]).cross(r[2] - r[0]);
      const double off_r = n_r.dot(r[0]);
      const double sign_r = det < 0 ? -1 : 1;
      std::array<Vec3, 3> m_r;
      bool m_ready = false;
      for (int j = 0; j < 3; ++j) {
        if (corners[j] == tri[0] || corners[j] == tri[1] || corners[j] == tri[2]) continue;
        const Vec3& c = cone.corner[j];
        if (!m_ready) {
          for (int k = 0; k < 3; ++k) m_r[k] = sign_r * r[k].cross(r[(k + 1) % 3]);
          m_ready = true;
        }
        bool in = true;
        for (int k = 0; k < 3 && in; ++k)
          in = m_r[k].dot(c) >= -kCoverSlack * m_r[k].norm() * reach;
        if (!in) continue;
        const double towards = n_r.dot(c);
        if (!(towards * off_r > 0)) return false;
        lifted_.push_back(c);
        partner_.push_back(c * (off_r / towards));
      }
      if (!centre_covered) {
        if (!m_ready) {
          for (int k = 0; k < 3; ++k) m_r[k] = sign_r * r[k].cross(r[(k + 1) % 3]);
          m_ready = true;
        }
        centre_covered =
            m_r[0].dot(centre) >= 0 && m_r[1].dot(centre) >= 0 && m_r[2].dot(centre) >= 0;
      }
      // The cell against R: each corner along its ray, exactly where that
      // is over the goal.
      double cell = 0;
      std::size_t cell_k = 0;
      for (std::size_t k = 0; k < lifted_.size(); ++k) {
        double d = (lifted_[k] - partner_[k]).norm();
        if (d > target) d = pointTriangleDistance(lifted_[k], r[0], r[1], r[2]);
        if (d > cell) {
          cell = d;
          cell_k = k;
        }
      }
      // Over the target: the cell against the triangles around R's corners
      // too (the nearest point may be there), and halved while over it.
      if (cell > target) {
        fillRing(t);
        poly_.assign(r.begin(), r.end());
        for (int i = 0; i < 3 && !poly_.empty(); ++i) clipByPlane(side[i], poly_, scratch_);
        for (Vec3& x : poly_) {
          const double towards = normal_.dot(x);
          if (!(towards * offset_ > 0)) return false;
          x *= offset_ / towards;
        }
        // A sliver the clipping loses: its corners stand for it.
        if (poly_.size() < 3) poly_ = lifted_;
        cell_found_ = 0;
        Vec3 cell_worst = poly_[0];
        cell = cellPieces(poly_, 0, target, cell_worst);
        if (cell_found_ > found_here) {
          found_here = cell_found_;
          found_here_at = cell_found_at_;
        }
        if (cell > target) return false;
        if (cell > bound) {
          bound = cell;
          worst = cell_worst;
        }
        continue;
      }
      if (cell > bound) {
        bound = cell;
        worst = lifted_[cell_k];
      }
    }
    if (!centre_covered) return false;
    raiseFound(bound, worst);
    raiseFound(found_here, found_here_at);
    record(bound, worst);
    return true;
  }

  // A piece of the triangle: split along a reference boundary edge's plane
  // while one enters it; then the overlay of its cells if the reference
  // covers it, else the distance of its corners to one fixed triangle (a
  // piece over a hole, bounded by the rim's edges).
  //
  // `level` counts the pieces on the way here: level_pool_[level] holds the
  // pool's triangles that may meet the piece and level_boundary_[level] the
  // boundary_ entries that may (a superset of those of every piece inside
  // it, so each piece tests only what its parent could not rule out).
  void region(Piece piece, int depth, std::size_t level = 0) {
    ++result_.pieces;
    piece.planes(sign_);
    if (level == 0) {
      levels(0);
      level_pool_[0] = pool_;
      level_boundary_[0].resize(boundary_.size());
      for (std::size_t j = 0; j < boundary_.size(); ++j) level_boundary_[0][j] = j;
    }
    levels(level + 1);
    const std::vector<std::uint32_t>& in_pool = level_pool_[level];
    const std::vector<std::size_t>& in_boundary = level_boundary_[level];
    std::vector<std::size_t>& out_boundary = level_boundary_[level + 1];
    // A piece is halved where piece() quarters: two levels here for each
    // of max_depth.
    const bool budget = depth < 2 * params_.max_depth &&
                        result_.pieces + 2 <= params_.max_pieces_per_triangle &&
                        (tight_ || found() <= goal());
    bool crossed = false, along = false;
    std::size_t split = boundary_.size();
    out_boundary.clear();
    for (const std::size_t j : in_boundary) {
      if (std::find(used_.begin(), used_.end(), j) != used_.end()) continue;
      const Vec3 a = at(ref_, boundary_[j][0]), b = at(ref_, boundary_[j][1]);
      bool along_here = false;
      const bool meets = piece.meets(a, b, along_here);
      // An edge along a side may still meet a piece cut from this one.
      if (meets || along_here) out_boundary.push_back(j);
      if (!meets) {
        along = along || along_here;
        continue;
      }
      if (split == boundary_.size()) split = j;
      crossed = true;
    }
    if (crossed && budget) {
      result_.subdivided = true;
      const Vec3 a = at(ref_, boundary_[split][0]), b = at(ref_, boundary_[split][1]);
      const Vec3 n = a.cross(b);
      used_.push_back(split);
      for (const double side : {1.0, -1.0}) {
        Piece half;
        half.v = piece.v;
        clipByPlane(side * n, half.v, scratch_);
        if (half.v.size() < 3) continue;
        half.planes(sign_);
        keepMeeting(half, in_pool, level_pool_[level + 1]);
        region(std::move(half), depth, level + 1);
      }
      used_.pop_back();
      return;
    }
    // The cells of the pool in this piece.
    bool interior = false, folded = false;
    double cells_bound = 0;
    Vec3 cells_worst = piece.v[0];
    const double area = polygonArea(piece.v);
    for (const std::uint32_t t : in_pool) {
      const Triangle& tri = ref_.triangles[t];
      const std::array<Vec3, 3> r = {at(ref_, tri[0]), at(ref_, tri[1]), at(ref_, tri[2])};
      poly_.assign(r.begin(), r.end());
      for (std::size_t i = 0; i < piece.m.size() && !poly_.empty(); ++i) {
        clipByPlane(piece.m[i], poly_, scratch_);
      }
      if (poly_.empty()) continue;
      if (r[0].dot(r[1].cross(r[2])) * facing_ <= 0) folded = true;
      lifted_.clear();
      for (const Vec3& q : poly_) {
        const double towards = normal_.dot(q) * offset_;
        if (!(towards > 0)) {
          folded = true;  // the ray misses the final plane (rounding at an edge-on cell)
          break;
        }
        lifted_.push_back(q * (offset_ / normal_.dot(q)));
      }
      if (lifted_.size() != poly_.size()) continue;
      interior = interior || polygonArea(lifted_) > 1e-6 * area;
      const auto [d, k] = cellBound(t, r);
      if (d > cells_bound) {
        cells_bound = d;
        cells_worst = lifted_[k];
      }
    }
    if (along) cells_bound += alongMargin(piece);
    if (!crossed && interior && !folded) {
      if (cells_bound <= goal()) {
        raiseFound(cells_bound, cells_worst);
        return record(cells_bound, cells_worst);
      }
      // Over the bound: the triangle is unproven, but the figure should be
      // tight. Each cell against every candidate, and halves while the
      // bound is more than the tolerance over what its corners attain.
      tighten(piece, in_pool, cells_bound, cells_worst);
      if (cells_bound > found() + params_.tolerance_m && budget) {
        result_.subdivided = true;
        for (Piece& half : bisect(piece)) {
          if (half.v.size() < 3) continue;
          half.planes(sign_);
          keepMeeting(half, in_pool, level_pool_[level + 1]);
          region(std::move(half), depth + 1, level + 1);
        }
        return;
      }
      return record(cells_bound, cells_worst);
    }
    // Not covered: one fixed triangle for the whole piece, or its corners'
    // distance to them all plus its radius.
    result_.subdivided = true;
    widenCandidates();
    double fixed = kInf, corners_max = 0;
    Vec3 worst = piece.v[0];
    std::vector<double>& nearest = nearest_;
    fixed = againstCandidates(piece.v.data(), piece.v.size(), nearest);
    for (std::size_t k = 0; k < piece.v.size(); ++k) {
      if (nearest[k] > corners_max) {
        corners_max = nearest[k];
        worst = piece.v[k];
      }
    }
    const double bound = std::min(fixed, corners_max + polygonRadius(piece.v));
    raiseFound(corners_max, worst);
    if (!crossed && bound > goal() && bound > found() + params_.tolerance_m && budget) {
      // Over a hole or past the boundary: halves, until each is near one
      // rim triangle.
      for (Piece& half : bisect(piece)) {
        if (half.v.size() < 3) continue;
        half.planes(sign_);
        keepMeeting(half, in_pool, level_pool_[level + 1]);
        region(std::move(half), depth + 1, level + 1);
      }
      return;
    }
    if (crossed) ++result_.open;
    record(bound, worst);
  }

  // Each cell of the piece bounded against a set of fixed triangles (the
  // smallest largest corner distance to one of them), and found_ raised to
  // the largest corner distance to them all (near the true distance when
  // they hold the nearest points; over it when not, which only stops the
  // first pass early and sends the triangle to the tight one).
  void tighten(const Piece& piece, const std::vector<std::uint32_t>& pool, double& bound,
               Vec3& worst) {
    bound = 0;
    for (const std::uint32_t t : pool) {
      const Triangle& tri = ref_.triangles[t];
      poly_.assign({at(ref_, tri[0]), at(ref_, tri[1]), at(ref_, tri[2])});
      for (std::size_t i = 0; i < piece.m.size() && !poly_.empty(); ++i) {
        clipByPlane(piece.m[i], poly_, scratch_);
      }
      if (poly_.empty()) continue;
      for (Vec3& q : poly_) q *= offset_ / normal_.dot(q);
      // Each cell against its own ring first (the piece's candidates cost
      // their count for every cell); in the tight pass, against them all
      // where that is not enough.
      fillRing(t);
      double cell = againstSet(ring_, poly_.data(), poly_.size(), nearest_);
      if (tight_ && cell > pieceGoal()) {
        widenCandidates();
        ring_nearest_ = nearest_;
        cell = std::min(cell, againstCandidates(poly_.data(), poly_.size(), nearest_));
        for (std::size_t k = 0; k < nearest_.size(); ++k)
          nearest_[k] = std::min(nearest_[k], ring_nearest_[k]);
      }
      for (std::size_t k = 0; k < poly_.size(); ++k) raiseFound(nearest_[k], poly_[k]);
      // Or its corners' distances to the set plus its radius (distance to
      // a set is 1-Lipschitz): where the nearest part changes inside the
      // cell (seen near edge-on, it lies along the rays past the cell's own
      // triangle), no one fixed triangle bounds it, and this still shrinks
      // with the cell.
      cell = std::min(cell,
                      *std::max_element(nearest_.begin(), nearest_.end()) + polygonRadius(poly_));
      if (cell > bound) {
        bound = cell;
        worst = poly_[static_cast<std::size_t>(std::max_element(nearest_.begin(), nearest_.end()) -
                                               nearest_.begin())];
      }
    }
  }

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
                   std::vector<std::uint32_t>& out) const {
    out.clear();
    for (const std::uint32_t t : pool) {
      const Triangle& tri = ref_.triangles[t];
      const Vec3 r[3] = {at(ref_, tri[0]), at(ref_, tri[1]), at(ref_, tri[2])};
      const double reach = std::max({r[0].norm(), r[1].norm(), r[2].norm()});
      bool apart = false;
      for (std::size_t i = 0; i < piece.m.size() && !apart; ++i) {
        const double slack = kCoverSlack * piece.m_norm[i] * reach;
        apart = piece.m[i].dot(r[0]) < -slack && piece.m[i].dot(r[1]) < -slack &&
                piece.m[i].dot(r[2]) < -slack;
      }
      if (!apart) out.push_back(t);
    }
  }

  // The piece cut in two across its longest chord, by a plane through S's
  // origin.
  std::array<Piece, 2> bisect(const Piece& piece) {
    std::size_t bi = 0, bj = 1;
    double longest = -1;
    for (std::size_t i = 0; i < piece.v.size(); ++i) {
      for (std::size_t j = i + 1; j < piece.v.size(); ++j) {
        const double d = (piece.v[i] - piece.v[j]).squaredNorm();
        if (d > longest) {
          longest = d;
          bi = i;
          bj = j;
        }
      }
    }
    const Vec3 mid = 0.5 * (piece.v[bi] + piece.v[bj]);
    const Vec3 across = normal_.cross(piece.v[bj] - piece.v[bi]);
    const Vec3 n = mid.cross(across);
    std::array<Piece, 2> halves;
    for (int side = 0; side < 2; ++side) {
      halves[side].v = piece.v;
      clipByPlane(side == 0 ? n : Vec3(-n), halves[side].v, scratch_);
    }
    return halves;
  }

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
  double exactUpTo(const Vec3& p, double cap) const {
    return boxes_.get().nearest(p, cap, [&](std::uint32_t t, double best) {
      const Triangle& tri = ref_.triangles[t];
      const Vec3 a = at(ref_, tri[0]), b = at(ref_, tri[1]), c = at(ref_, tri[2]);
      // Its own box first: most candidates lie farther than the best so far.
      const Vec3 gap = (a.cwiseMin(b).cwiseMin(c) - p).cwiseMax(p - a.cwiseMax(b).cwiseMax(c));
      if (gap.cwiseMax(Vec3::Zero()).squaredNorm() > best * best) return best;
      return pointTriangleDistance(p, a, b, c);
    });
  }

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
  std::pair<double, std::size_t> cellBound(std::uint32_t t, const std::array<Vec3, 3>& r) const {
    double best = 0;
    std::size_t best_k = 0;
    for (std::size_t k = 0; k < lifted_.size(); ++k) {
      const double d = pointTriangleDistance(lifted_[k], r[0], r[1], r[2]);
      if (d > best) {
        best = d;
        best_k = k;
      }
    }
    if (best <= goal()) return {best, best_k};
    const Triangle& tri = ref_.triangles[t];
    for (int e = 0; e < 3 && best > goal(); ++e) {
      const std::uint32_t u = fans_.across(t, tri[e], tri[(e + 1) % 3]);
      if (u == kNone) continue;
      const Triangle& nt = ref_.triangles[u];
      const Vec3 a = at(ref_, nt[0]), b = at(ref_, nt[1]), c = at(ref_, nt[2]);
      double worst = 0;
      std::size_t worst_k = 0;
      for (std::size_t k = 0; k < lifted_.size() && worst < best; ++k) {
        const double d = pointTriangleDistance(lifted_[k], a, b, c);
        if (d > worst) {
          worst = d;
          worst_k = k;
        }
      }
      if (worst < best) {
        best = worst;
        best_k = worst_k;
      }
    }
    return {best, best_k};
  }

  // The fixed-triangle candidates, once per final triangle: the pool and
  // the triangles around its vertices; refining for the figure (tight_),
  // every triangle reached from those across vertices whose box comes
  // within reach_ of the final triangle's (where the nearest point of each
  // of its points lies, reach_ being a bound on their distances).
  void widenCandidates() {
    if (candidates_ready_) return;
    candidates_ready_ = true;
    nextStamp();
    for (const std::uint32_t t : pool_) seen_[t] = stamp_;
    std::vector<std::uint32_t> ids = pool_;
    if (tight_) {
      const Vec3 lo = box_lo_.array() - reach_, hi = box_hi_.array() + reach_;
      boxes_.get().overlapping(lo, hi, [&](std::uint32_t t) {
        if (ids.size() < kMaxCandidates && fresh(t)) ids.push_back(t);
      });
    } else {
      for (std::size_t i = 0, end = pool_.size(); i < end; ++i) {
        for (const auto v : ref_.triangles[ids[i]]) {
          for (const std::uint32_t* u = fans_.begin(v); u != fans_.end(v); ++u) {
            if (fresh(*u)) ids.push_back(*u);
          }
        }
      }
    }
    corners_.resize(ids.size());
    for (std::size_t i = 0; i < ids.size(); ++i) {
      const Triangle& tri = ref_.triangles[ids[i]];
      corners_[i] = {at(ref_, tri[0]), at(ref_, tri[1]), at(ref_, tri[2])};
    }
  }

  // A triangle piece of an edge-on triangle: the smaller of the min over
  // candidates of its largest corner distance to that one, and its largest
  // corner distance to them all plus its radius (distance to a set is
  // 1-Lipschitz); split 4-way while over the goal.
  void piece(const std::array<Vec3, 3>& p, int depth) {
    ++result_.pieces;
    std::vector<double>& nearest = nearest_;
    const double fixed = againstCandidates(p.data(), p.size(), nearest);
    const double corners_max = std::max({nearest[0], nearest[1], nearest[2]});
    raiseFound(corners_max,
               p[static_cast<std::size_t>(std::max_element(nearest.begin(), nearest.end()) -
                                          nearest.begin())]);
    const double bound = std::min(fixed, corners_max + pieceRadius(p));
    const bool last = depth >= params_.max_depth ||
                      result_.pieces + 4 > params_.max_pieces_per_triangle || !(bound < kInf) ||
                      (!tight_ && found() > goal());
    if (bound <= pieceGoal() || last) {
      if (bound > pieceGoal()) ++result_.open;
      const int k =
          static_cast<int>(std::max_element(nearest.begin(), nearest.end()) - nearest.begin());
      record(bound, p[static_cast<std::size_t>(k)]);
      return;
    }
    const Vec3 m01 = 0.5 * (p[0] + p[1]), m12 = 0.5 * (p[1] + p[2]), m20 = 0.5 * (p[2] + p[0]);
    piece({p[0], m01, m20}, depth + 1);
    piece({m01, p[1], m12}, depth + 1);
    piece({m20, m12, p[2]}, depth + 1);
    piece({m01, m12, m20}, depth + 1);
  }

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
  std::vector<Vec3> partner_;
  std::vector<std::array<Vec3, 3>>
      ring_;  // coveredBound: a cell's triangle and those around its corners
  std::vector<std::uint32_t> ring_ids_;
  double cell_found_ = 0;
  Vec3 cell_found_at_ =
      Vec3::Zero();  // per lifted_ corner in coveredBound, the point of R on its ray
  std::vector<double> nearest_, ring_nearest_;
  std::vector<std::array<Vec3, 3>> corners_;
};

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

}  // namespace

SurfaceProof proveSurfaceBound(const Mesh& final_mesh, const Mesh& reference,
                               const SurfaceProofParams& params, SurfaceProofCache* cache) {
  SurfaceProof out;
  const std::size_t count = final_mesh.triangles.size();
  if (count == 0) return out;
  if (reference.triangles.empty()) {
    out.proven_m = out.attained_m = kInf;
    out.unproven_triangles.resize(count);
    for (std::uint32_t t = 0; t < count; ++t) out.unproven_triangles[t] = t;
    return out;
  }
  const unsigned threads = std::clamp(params.threads, 1u, 256u);
  const Fans fans(reference);
  const LazyBoxes boxes(reference);
  const std::vector<std::uint32_t> ref_of = referenceVertices(final_mesh, reference, fans);
  // The reference's winding on the sphere: the sign most of its triangles
  // have (triangulateScan winds them all one way).
  std::size_t negative = 0;
  for (const auto& t : reference.triangles) {
    negative += at(reference, t[0]).dot(at(reference, t[1]).cross(at(reference, t[2]))) < 0;
  }
  const double facing = 2 * negative >= reference.triangles.size() ? -1.0 : 1.0;
  out.index_bytes = fans.bytes() + 4 * ref_of.size();

  // The common case for every triangle at once; the overlay for the rest.
  const surface_index::CornerBounds by_corners = surface_index::proveByCorners(
      final_mesh, reference, fans, ref_of, facing, params.bound_m - kSurfaceProofRoundingMarginM);

  std::vector<TriangleResult> results(count);
  // Per chunk, the cells of its unproven triangles: what a repair restores.
  constexpr std::size_t kChunk = 256;
  std::vector<std::vector<std::uint32_t>> restore(chunkCount(count, kChunk));
  std::vector<std::vector<std::uint32_t>> restore_first(restore.size());
  SurfaceProofCache::Entries* const known =
      cache != nullptr ? &SurfaceProofCacheAccess::of(*cache) : nullptr;
  std::vector<std::uint8_t> from_cache(count, 0);
  ProverPool provers(reference, fans, boxes, facing, params);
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
      results[t] =
          proof.prove({at(final_mesh, tri[0]), at(final_mesh, tri[1]), at(final_mesh, tri[2])},
                      {ref_of[tri[0]], ref_of[tri[1]], ref_of[tri[2]]}, params.bound_m, false);
      if (results[t].bound + kSurfaceProofRoundingMarginM <= params.bound_m) continue;
      // Not proven: once more against every reference triangle that can
      // hold the nearest point of a point within the bound (those within
      // bound_m of its box), refined even past a corner found over it.
      const TriangleResult again =
          proof.prove({at(final_mesh, tri[0]), at(final_mesh, tri[1]), at(final_mesh, tri[2])},
                      {ref_of[tri[0]], ref_of[tri[1]], ref_of[tri[2]]}, params.bound_m, true,
                      params.bound_m + params.tolerance_m);
      if (again.bound < results[t].bound) results[t] = again;
      if (results[t].bound + kSurfaceProofRoundingMarginM <= params.bound_m) continue;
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
  // lower bound of the true largest distance). While the largest bound is
  // more than the tolerance over it, that triangle is refined toward it.
  const auto largest = [&](auto key) {
    std::size_t best = 0;
    for (std::size_t t = 1; t < count; ++t) {
      if (key(results[t]) > key(results[best])) best = t;
    }
    return best;
  };
  const TriangleResult& top = results[largest([](const TriangleResult& r) { return r.found; })];
  double attained = top.found < kInf ? exactDistance(top.found_at, reference, top.found + 1e-6) : 0;
  {
    // A few rounds, each over the triangles whose bound is most over the
    // attained value (at most kTightenBatch, the largest first, ties by
    // index: the same for any thread count).
    constexpr std::size_t kTightenBatch = 32;
    std::vector<std::uint32_t> batch;
    // With a triangle unproven the caller repairs and proves again: the
    // figure of this mesh is not the one reported.
    const bool unproven = std::any_of(results.begin(), results.end(), [&](const TriangleResult& r) {
      return r.bound + kSurfaceProofRoundingMarginM > params.bound_m;
    });
    for (int round = 0; round < params.refine_rounds && !unproven; ++round) {
      const double target = attained + params.tolerance_m;
      batch.clear();
      for (std::uint32_t t = 0; t < count; ++t) {
        if (results[t].bound < kInf && results[t].bound > target) batch.push_back(t);
      }
      if (batch.empty()) break;
      const auto before = [&](std::uint32_t x, std::uint32_t y) {
        return results[x].bound > results[y].bound ||
               (results[x].bound == results[y].bound && x < y);
      };
      if (batch.size() > kTightenBatch) {
        std::partial_sort(batch.begin(), batch.begin() + kTightenBatch, batch.end(), before);
        batch.resize(kTightenBatch);
      }
      std::vector<TriangleResult> again(batch.size());
      forEachChunk(batch.size(), 8, threads, [&](std::size_t, std::size_t begin, std::size_t end) {
        auto prover = provers.take();
        TriangleProof& proof = *prover;
        for (std::size_t i = begin; i < end; ++i) {
          const Triangle& tri = final_mesh.triangles[batch[i]];
          again[i] =
              proof.prove({at(final_mesh, tri[0]), at(final_mesh, tri[1]), at(final_mesh, tri[2])},
                          {ref_of[tri[0]], ref_of[tri[1]], ref_of[tri[2]]}, target, true,
                          results[batch[i]].bound);
        }
        provers.give(std::move(prover));
      });
      bool lowered = false;
      std::size_t top_found = 0;
      for (std::size_t i = 0; i < batch.size(); ++i) {
        if (again[i].found > again[top_found].found) top_found = i;
        if (again[i].bound < results[batch[i]].bound) {
          results[batch[i]] = again[i];
          lowered = true;
        }
      }
      attained = std::max(attained, exactDistance(again[top_found].found_at, reference,
                                                  again[top_found].found + 1e-6));
      if (!lowered) break;
    }
  }
  for (std::size_t t = 0; t < count; ++t) {
    const TriangleResult& r = results[t];
    const double bound = r.bound + kSurfaceProofRoundingMarginM;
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
