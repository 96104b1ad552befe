// One final triangle's proof (surface_proof_triangle.hpp): its footprint's
// walk through the reference, its fixed-triangle candidates and the edge-on
// path.
#include "surface_proof_triangle.hpp"

#include <algorithm>
#include <cmath>

namespace ta::meshing::surface_index {

TriangleResult TriangleProof::prove(const std::array<Vec3, 3>& p,
                                    const std::array<std::uint32_t, 3>& corners, double target_m,
                                    bool tight, double reach_m) {
  result_ = {};
  ring_of_.clear();
  rings_used_ = 0;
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

void TriangleProof::under(const Vec3& x, std::vector<std::uint32_t>& out) const {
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

void TriangleProof::walk(const Cone& cone, const std::array<std::uint32_t, 3>& corners,
                         bool narrow) {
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

double TriangleProof::exactUpTo(const Vec3& p, double cap) const {
  return boxes_.get().nearest(p, cap, [&](std::uint32_t t, double best) {
    const Triangle& tri = ref_.triangles[t];
    const Vec3 a = at(ref_, tri[0]), b = at(ref_, tri[1]), c = at(ref_, tri[2]);
    // Its own box first: most candidates lie farther than the best so far.
    const Vec3 gap = (a.cwiseMin(b).cwiseMin(c) - p).cwiseMax(p - a.cwiseMax(b).cwiseMax(c));
    if (gap.cwiseMax(Vec3::Zero()).squaredNorm() > best * best) return best;
    return pointTriangleDistance(p, a, b, c);
  });
}

void TriangleProof::widenCandidates() {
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
  corners_.clear();
  for (const std::uint32_t t : ids) {
    const Triangle& tri = ref_.triangles[t];
    corners_.add(at(ref_, tri[0]), at(ref_, tri[1]), at(ref_, tri[2]));
  }
}

void TriangleProof::piece(const std::array<Vec3, 3>& p, int depth) {
  ++result_.pieces;
  std::vector<double>& nearest = nearest_;
  const double fixed = againstCandidates(p.data(), p.size(), nearest);
  const double corners_max = std::max({nearest[0], nearest[1], nearest[2]});
  raiseFound(corners_max, p[static_cast<std::size_t>(
                              std::max_element(nearest.begin(), nearest.end()) - nearest.begin())]);
  const double bound = std::min(fixed, corners_max + pieceRadius(p));
  const bool last = depth >= params_.max_depth ||
                    result_.pieces + 4 > params_.max_pieces_per_triangle || !(bound < kInf) ||
                    (!(tight_ && params_.tight_figures) && found() > goal());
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

}  // namespace ta::meshing::surface_index
