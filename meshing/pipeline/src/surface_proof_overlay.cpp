// The overlay of a final triangle's footprint on the reference triangles
// (surface_proof_triangle.hpp): its cells, their convex bounds and the
// pieces cut from it.
#include <algorithm>
#include <cmath>

#include "surface_proof_triangle.hpp"

namespace ta::meshing::surface_index {

void TriangleProof::fillRing(std::uint32_t t) {
  const auto [slot, fresh] = ring_of_.try_emplace(t, static_cast<std::uint32_t>(rings_used_));
  if (fresh) {
    if (rings_used_ == rings_.size()) rings_.emplace_back();
    TriangleSet& ring = rings_[rings_used_++];
    ring.clear();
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
      ring.add(at(ref_, nt[0]), at(ref_, nt[1]), at(ref_, nt[2]));
    }
  }
  ring_ = &rings_[slot->second];
}

double TriangleProof::cellPieces(const std::vector<Vec3>& poly, int depth, double target,
                                 Vec3& worst) {
  const double fixed = againstSet(*ring_, poly.data(), poly.size(), nearest_);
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

bool TriangleProof::coveredBound(const Cone& cone, const std::array<std::uint32_t, 3>& corners,
                                 double target) {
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
      for (int k = 0; k < 3 && in; ++k) in = m_r[k].dot(c) >= -kCoverSlack * m_r[k].norm() * reach;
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

void TriangleProof::region(Piece piece, int depth, std::size_t level) {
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
                      ((tight_ && params_.tight_figures) || found() <= goal());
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
  double cells_bound = 0, cells_area = 0;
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
    const double cell_area = polygonArea(lifted_);
    cells_area += cell_area;
    interior = interior || cell_area > 1e-6 * area;
    const auto [d, k] = cellBound(t, r);
    if (d > cells_bound) {
      cells_bound = d;
      cells_worst = lifted_[k];
    }
  }
  if (along) cells_bound += alongMargin(piece);
  // No boundary edge met is not enough: the walk reaches only the cells it
  // can from the corners' fans, and a hole inside the footprint whose far
  // rim it never reached leaves part of the piece under no cell of the
  // pool (4, 8, yaw 240: a 0.2 m level's triangle found 0.137 m from the
  // surface, truly 0.223 m). The cells' own areas, which do not overlap,
  // must add up to the piece's; else it is bounded as one not covered.
  const bool covered = cells_area >= area * (1 - kCoverAreaShare);
  if (!crossed && interior && !folded && covered) {
    if (cells_bound <= goal()) {
      raiseFound(cells_bound, cells_worst);
      return record(cells_bound, cells_worst);
    }
    // Over the bound: the triangle is unproven, but the figure should be
    // tight. Each cell against every candidate, and halves while the
    // bound is more than the tolerance over what its corners attain.
    tighten(piece, in_pool, cells_bound, cells_worst);
    if (cells_bound > found() + params_.tolerance_m && budget &&
        (params_.tight_figures || cells_bound > goal())) {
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

void TriangleProof::tighten(const Piece& piece, const std::vector<std::uint32_t>& pool,
                            double& bound, Vec3& worst) {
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
    // too where that is not enough (from the ring's figures, which pass
    // over the far ones at once).
    fillRing(t);
    double cell = againstSet(*ring_, poly_.data(), poly_.size(), nearest_);
    if (tight_ && cell > pieceGoal()) {
      widenCandidates();
      cell = againstCandidatesFrom(poly_.data(), poly_.size(), nearest_, cell);
    }
    for (std::size_t k = 0; k < poly_.size(); ++k) raiseFound(nearest_[k], poly_[k]);
    // Or its corners' distances to the set plus its radius (distance to
    // a set is 1-Lipschitz): where the nearest part changes inside the
    // cell (seen near edge-on, it lies along the rays past the cell's own
    // triangle), no one fixed triangle bounds it, and this still shrinks
    // with the cell.
    cell =
        std::min(cell, *std::max_element(nearest_.begin(), nearest_.end()) + polygonRadius(poly_));
    if (cell > bound) {
      bound = cell;
      worst = poly_[static_cast<std::size_t>(std::max_element(nearest_.begin(), nearest_.end()) -
                                             nearest_.begin())];
    }
  }
}

void TriangleProof::keepMeeting(const Piece& piece, const std::vector<std::uint32_t>& pool,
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

std::array<Piece, 2> TriangleProof::bisect(const Piece& piece) {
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

std::pair<double, std::size_t> TriangleProof::cellBound(std::uint32_t t,
                                                        const std::array<Vec3, 3>& r) const {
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

}  // namespace ta::meshing::surface_index
