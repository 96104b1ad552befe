#include "ta/meshing/surface_proof.hpp"

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <limits>
#include <numbers>

#include "parallel_chunks.hpp"

namespace ta::meshing {
namespace {

using Vec3 = Eigen::Vector3d;
constexpr double kPi = std::numbers::pi;
constexpr double kInf = std::numeric_limits<double>::infinity();
// Widens every angular box: the vertex angles are stored as float (a few
// 1e-7 rad) and atan2/asin round.
constexpr double kAngleMarginRad = 1e-6;
// Beyond this latitude a box takes every azimuth (terrain scans stay far below).
constexpr double kPoleLatitudeRad = 1.4;

// The directions of a set of points, as an azimuth/elevation box; az_hi may
// exceed pi for a box across the seam (azimuths are compared modulo 2 pi).
struct AngularBox {
  double az_lo = 0, az_hi = 0, el_lo = 0, el_hi = 0;
  bool all_az = false;
};

double segmentDistance(const Vec3& p, const Vec3& a, const Vec3& b) {
  const Vec3 ab = b - a;
  const double len2 = ab.squaredNorm();
  const double t = len2 > 0 ? std::clamp((p - a).dot(ab) / len2, 0.0, 1.0) : 0.0;
  return (p - (a + t * ab)).norm();
}

// Exact distance from p to the triangle abc, by its Voronoi regions
// (Ericson, Real-Time Collision Detection, 5.1.5); degenerate triangles by
// their edges.
double pointTriangleDistance(const Vec3& p, const Vec3& a, const Vec3& b, const Vec3& c) {
  const Vec3 ab = b - a, ac = c - a, ap = p - a;
  const double d1 = ab.dot(ap), d2 = ac.dot(ap);
  if (d1 <= 0 && d2 <= 0) return ap.norm();
  const Vec3 bp = p - b;
  const double d3 = ab.dot(bp), d4 = ac.dot(bp);
  if (d3 >= 0 && d4 <= d3) return bp.norm();
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) return segmentDistance(p, a, b);
  const Vec3 cp = p - c;
  const double d5 = ab.dot(cp), d6 = ac.dot(cp);
  if (d6 >= 0 && d5 <= d6) return cp.norm();
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) return segmentDistance(p, a, c);
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) return segmentDistance(p, b, c);
  const double sum = va + vb + vc;
  if (!(sum > 0)) {
    return std::min({segmentDistance(p, a, b), segmentDistance(p, b, c), segmentDistance(p, c, a)});
  }
  const double v = vb / sum, w = vc / sum;
  return (ap - v * ab - w * ac).norm();
}

// The angular footprint of the triangle p (the spherical triangle of its
// corner directions) as a box: azimuths from the corners (monotone along an
// arc that passes no pole), elevations from the corners and the highest and
// lowest points of the three great-circle arcs, the poles when inside.
AngularBox footprintOf(const std::array<Vec3, 3>& p, std::array<double, 3> az,
                       const std::array<double, 3>& el) {
  AngularBox box;
  if (*std::max_element(az.begin(), az.end()) - *std::min_element(az.begin(), az.end()) > kPi) {
    for (double& a : az) {
      if (a < 0) a += 2 * kPi;
    }
  }
  box.az_lo = *std::min_element(az.begin(), az.end()) - kAngleMarginRad;
  box.az_hi = *std::max_element(az.begin(), az.end()) + kAngleMarginRad;
  box.el_lo = *std::min_element(el.begin(), el.end());
  box.el_hi = *std::max_element(el.begin(), el.end());
  std::array<Vec3, 3> u;
  for (int i = 0; i < 3; ++i) {
    const double n = p[i].norm();
    u[i] = n > 0 ? Vec3(p[i] / n) : Vec3::UnitX();
  }
  for (int i = 0; i < 3; ++i) {
    const Vec3& a = u[i];
    const Vec3& b = u[(i + 1) % 3];
    Vec3 n = a.cross(b);
    const double nn = n.norm();
    if (!(nn > 1e-15)) continue;
    n /= nn;
    Vec3 top = Vec3::UnitZ() - n.z() * n;  // the great circle's highest point
    const double tn = top.norm();
    if (!(tn > 1e-15)) continue;
    top /= tn;
    for (const Vec3& t : {top, Vec3(-top)}) {
      if (a.cross(t).dot(n) >= 0 && t.cross(b).dot(n) >= 0) {
        const double e = std::asin(std::clamp(t.z(), -1.0, 1.0));
        box.el_lo = std::min(box.el_lo, e);
        box.el_hi = std::max(box.el_hi, e);
      }
    }
  }
  const Vec3 sum = u[0] + u[1] + u[2];
  for (const double pole : {1.0, -1.0}) {
    const Vec3 z(0, 0, pole);
    const double s0 = u[0].cross(u[1]).dot(z), s1 = u[1].cross(u[2]).dot(z),
                 s2 = u[2].cross(u[0]).dot(z);
    const bool inside = (s0 >= 0 && s1 >= 0 && s2 >= 0) || (s0 <= 0 && s1 <= 0 && s2 <= 0);
    if (inside && z.dot(sum) > 0) {
      (pole > 0 ? box.el_hi : box.el_lo) = pole * kPi / 2;
      box.all_az = true;
    }
  }
  box.el_lo -= kAngleMarginRad;
  box.el_hi += kAngleMarginRad;
  if (box.el_hi > kPoleLatitudeRad || box.el_lo < -kPoleLatitudeRad) box.all_az = true;
  return box;
}

AngularBox everything() {
  AngularBox box;
  box.all_az = true;
  box.el_lo = -kPi / 2;
  box.el_hi = kPi / 2;
  return box;
}

// The box of every direction within angle asin(cover_m / min_range_m) of
// `box`: where the nearest reference point of a point within cover_m lies.
AngularBox widen(AngularBox box, double cover_m, double min_range_m) {
  if (!(cover_m < min_range_m)) return everything();
  const double m = std::asin(cover_m / min_range_m) + kAngleMarginRad;
  box.el_lo = std::max(-kPi / 2, box.el_lo - m);
  box.el_hi = std::min(kPi / 2, box.el_hi + m);
  if (box.all_az) return box;
  const double lat = std::max(std::abs(box.el_lo), std::abs(box.el_hi));
  const double s = std::sin(m) / std::cos(lat);
  if (lat > kPoleLatitudeRad || !(s < 1)) {
    box.all_az = true;
    return box;
  }
  const double daz = std::asin(s) + kAngleMarginRad;
  box.az_lo -= daz;
  box.az_hi += daz;
  if (box.az_hi - box.az_lo >= 2 * kPi) box.all_az = true;
  return box;
}

bool overlaps(const AngularBox& a, const AngularBox& b) {
  if (a.el_lo > b.el_hi || b.el_lo > a.el_hi) return false;
  if (a.all_az || b.all_az) return true;
  for (const double shift : {-2 * kPi, 0.0, 2 * kPi}) {
    if (a.az_lo + shift <= b.az_hi && b.az_lo <= a.az_hi + shift) return true;
  }
  return false;
}

Vec3 toDouble(const Eigen::Vector3f& v) {
  return v.cast<double>();
}

// A compact grid over the reference triangles' angular footprints (CSR: cell
// offsets and triangle ids), with each reference vertex's angles as float.
class AngularIndex {
 public:
  AngularIndex(const Mesh& reference, unsigned threads) : mesh_(reference) {
    const std::size_t n = reference.vertices_s.size();
    az_.resize(n);
    el_.resize(n);
    forEachChunk(n, 1u << 14, threads, [&](std::size_t, std::size_t begin, std::size_t end) {
      for (std::size_t i = begin; i < end; ++i) {
        const AngularPoint a = angularOf(reference.vertices_s[i]);
        az_[i] = static_cast<float>(a.azimuth_rad);
        el_[i] = static_cast<float>(a.elevation_rad);
      }
    });
    double az_lo = kInf, az_hi = -kInf, el_lo = kInf, el_hi = -kInf;
    for (const auto& t : reference.triangles) {
      for (const auto v : t) {
        az_lo = std::min<double>(az_lo, az_[v]);
        az_hi = std::max<double>(az_hi, az_[v]);
        el_lo = std::min<double>(el_lo, el_[v]);
        el_hi = std::max<double>(el_hi, el_[v]);
      }
    }
    if (reference.triangles.empty()) return;
    wrap_ = az_hi - az_lo > kPi;  // only then may a triangle cross the seam
    if (wrap_) {
      az_lo = -kPi;
      az_hi = kPi;
    }
    az0_ = az_lo;
    el0_ = el_lo;
    const double width = std::max(az_hi - az_lo, 1e-9), height = std::max(el_hi - el_lo, 1e-9);
    // About four triangles a cell: a reference triangle spans a cell or two.
    const double cells = std::clamp(static_cast<double>(reference.triangles.size()) / 4.0, 1.0,
                                    static_cast<double>(1u << 24));
    cell_rad_ = std::sqrt(width * height / cells);
    naz_ = std::max(1, static_cast<int>(std::ceil(width / cell_rad_)));
    nel_ = std::max(1, static_cast<int>(std::ceil(height / cell_rad_)));
    if (wrap_) cell_rad_ = 2 * kPi / naz_;  // whole cells around the circle
    const std::size_t cell_count = static_cast<std::size_t>(naz_) * static_cast<std::size_t>(nel_);
    offsets_.assign(cell_count + 1, 0);
    // Two passes over the triangles, counting then filling, so no footprint is stored.
    for (std::size_t t = 0; t < reference.triangles.size(); ++t) {
      forEachCell(triangleBox(static_cast<std::uint32_t>(t)),
                  [&](std::size_t cell) { ++offsets_[cell + 1]; });
    }
    for (std::size_t c = 0; c < cell_count; ++c) offsets_[c + 1] += offsets_[c];
    entries_.resize(offsets_[cell_count]);
    std::vector<std::uint32_t> fill(offsets_.begin(), offsets_.end() - 1);
    for (std::size_t t = 0; t < reference.triangles.size(); ++t) {
      forEachCell(triangleBox(static_cast<std::uint32_t>(t)), [&](std::size_t cell) {
        entries_[fill[cell]++] = static_cast<std::uint32_t>(t);
      });
    }
  }

  std::size_t bytes() const {
    return 4 * (az_.size() + el_.size() + offsets_.size() + entries_.size());
  }

  bool empty() const { return mesh_.triangles.empty(); }

  AngularBox triangleBox(std::uint32_t t) const {
    const auto& tri = mesh_.triangles[t];
    return footprintOf(corners(t), {az_[tri[0]], az_[tri[1]], az_[tri[2]]},
                       {el_[tri[0]], el_[tri[1]], el_[tri[2]]});
  }

  std::array<Vec3, 3> corners(std::uint32_t t) const {
    const auto& tri = mesh_.triangles[t];
    return {toDouble(mesh_.vertices_s[tri[0]]), toDouble(mesh_.vertices_s[tri[1]]),
            toDouble(mesh_.vertices_s[tri[2]])};
  }

  // The reference triangles registered in the cells `box` meets, ascending,
  // once each: a superset of those whose footprint meets the box.
  void gather(const AngularBox& box, std::vector<std::uint32_t>& out) const {
    out.clear();
    if (empty()) return;
    forEachCell(box, [&](std::size_t cell) {
      out.insert(out.end(), entries_.begin() + offsets_[cell],
                 entries_.begin() + offsets_[cell + 1]);
    });
    std::sort(out.begin(), out.end());
    out.erase(std::unique(out.begin(), out.end()), out.end());
  }

  // The exact distance from p to the reference surface; `guess` is where the
  // search starts (any positive value).
  double distance(const Vec3& p, double guess, std::vector<std::uint32_t>& scratch) const {
    if (empty()) return kInf;
    const double range = p.norm();
    const AngularPoint a = angularOf(p.cast<float>());
    AngularBox at;
    at.az_lo = at.az_hi = a.azimuth_rad;
    at.el_lo = at.el_hi = a.elevation_rad;
    for (double cover = std::max(guess, 1e-4);; cover *= 2) {
      // p's float angles are within 1e-6 rad of its own: one more margin.
      const AngularBox box = widen(widen(at, 0, 1), cover, range);
      gather(box, scratch);
      double best = kInf;
      for (const auto t : scratch) {
        const auto c = corners(t);
        best = std::min(best, pointTriangleDistance(p, c[0], c[1], c[2]));
      }
      // The nearest point is within `cover` whenever best is, so then it is
      // among these; a box of everything holds it anyway.
      if (best <= cover || (box.all_az && box.el_lo <= -kPi / 2 && box.el_hi >= kPi / 2)) {
        return best;
      }
    }
  }

 private:
  int column(double az) const { return static_cast<int>(std::floor((az - az0_) / cell_rad_)); }
  int row(double el) const {
    return std::clamp(static_cast<int>(std::floor((el - el0_) / cell_rad_)), 0, nel_ - 1);
  }

  template <typename Visit>
  void forEachCell(const AngularBox& box, const Visit& visit) const {
    const int r0 = row(box.el_lo), r1 = row(box.el_hi);
    const auto visitColumns = [&](int c0, int c1) {
      for (int r = r0; r <= r1; ++r) {
        for (int c = c0; c <= c1; ++c) {
          visit(static_cast<std::size_t>(r) * static_cast<std::size_t>(naz_) +
                static_cast<std::size_t>(c));
        }
      }
    };
    if (box.all_az) return visitColumns(0, naz_ - 1);
    if (wrap_) {
      const int c0 = column(box.az_lo), c1 = column(box.az_hi);
      if (c1 - c0 + 1 >= naz_) return visitColumns(0, naz_ - 1);
      const int m0 = ((c0 % naz_) + naz_) % naz_;
      const int m1 = m0 + (c1 - c0);
      if (m1 < naz_) return visitColumns(m0, m1);
      visitColumns(m0, naz_ - 1);
      visitColumns(0, m1 - naz_);
      return;
    }
    // No reference triangle crosses the seam; the box may, so look on both sides.
    const double width = naz_ * cell_rad_;
    for (const double shift : {-2 * kPi, 0.0, 2 * kPi}) {
      const double lo = box.az_lo + shift, hi = box.az_hi + shift;
      if (hi < az0_ || lo > az0_ + width) continue;
      visitColumns(std::clamp(column(lo), 0, naz_ - 1), std::clamp(column(hi), 0, naz_ - 1));
    }
  }

  const Mesh& mesh_;
  std::vector<float> az_, el_;
  std::vector<std::uint32_t> offsets_, entries_;
  double az0_ = 0, el0_ = 0, cell_rad_ = 1;
  int naz_ = 1, nel_ = 1;
  bool wrap_ = false;
};

AngularBox pieceBox(const std::array<Vec3, 3>& p) {
  std::array<double, 3> az{}, el{};
  for (int i = 0; i < 3; ++i) {
    az[i] = std::atan2(p[i].y(), p[i].x());
    el[i] = std::atan2(p[i].z(), std::hypot(p[i].x(), p[i].y()));
  }
  return footprintOf(p, az, el);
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

struct Candidate {
  std::array<Vec3, 3> corners;
  AngularBox box;
};

struct TriangleResult {
  double bound = 0;
  double attained = 0;
  std::size_t pieces = 0;
  std::size_t open = 0;
};

// The subdivision proof of one final triangle.
class TriangleProof {
 public:
  TriangleProof(const AngularIndex& index, const SurfaceProofParams& params, double scan_floor_m)
      : index_(index), params_(params), floor_(scan_floor_m) {}

  TriangleResult prove(const std::array<Vec3, 3>& p, double probe_m) {
    result_ = {};
    cover_ = std::max(params_.cover_m, 2 * probe_m);
    result_.attained = probe_m;
    const double min_range = pointTriangleDistance(Vec3::Zero(), p[0], p[1], p[2]);
    const AngularBox box = widen(pieceBox(p), cover_, min_range);
    index_.gather(box, ids_);
    candidates_.clear();
    for (const auto t : ids_) {
      Candidate c{index_.corners(t), index_.triangleBox(t)};
      if (overlaps(c.box, box)) candidates_.push_back(c);
    }
    if (lists_.size() < static_cast<std::size_t>(params_.max_depth) + 1) {
      lists_.resize(static_cast<std::size_t>(params_.max_depth) + 1);
    }
    lists_[0].resize(candidates_.size());
    for (std::size_t i = 0; i < candidates_.size(); ++i)
      lists_[0][i] = static_cast<std::uint32_t>(i);
    piece(p, 0);
    return result_;
  }

 private:
  double goal() const {
    const double tight = std::max(floor_, result_.attained) + params_.tolerance_m;
    return result_.attained > params_.bound_m ? tight : std::min(params_.bound_m, tight);
  }

  void piece(const std::array<Vec3, 3>& p, int depth) {
    ++result_.pieces;
    // Keep the candidates whose footprint meets this piece's widened one.
    std::vector<std::uint32_t>& list = lists_[static_cast<std::size_t>(depth)];
    if (depth > 0) {
      const std::vector<std::uint32_t>& parent = lists_[static_cast<std::size_t>(depth) - 1];
      const double min_range = pointTriangleDistance(Vec3::Zero(), p[0], p[1], p[2]);
      const AngularBox box = widen(pieceBox(p), cover_, min_range);
      list.clear();
      for (const auto i : parent) {
        if (overlaps(candidates_[i].box, box)) list.push_back(i);
      }
    }
    std::array<double, 3> nearest = {kInf, kInf, kInf};
    double fixed = kInf;  // min over candidates of the largest corner distance
    for (const auto i : list) {
      const auto& c = candidates_[i].corners;
      double worst = 0;
      for (int k = 0; k < 3; ++k) {
        const double d = pointTriangleDistance(p[k], c[0], c[1], c[2]);
        nearest[k] = std::min(nearest[k], d);
        worst = std::max(worst, d);
      }
      fixed = std::min(fixed, worst);
    }
    double corners_max = 0;
    for (int k = 0; k < 3; ++k) {
      // Beyond the cover the candidates may miss the nearest point: measure it.
      if (!(nearest[k] <= cover_)) nearest[k] = index_.distance(p[k], cover_, ids_);
      corners_max = std::max(corners_max, nearest[k]);
    }
    result_.attained = std::max(result_.attained, corners_max);
    const double bound = std::min(fixed, corners_max + pieceRadius(p));
    const bool last = depth >= params_.max_depth ||
                      result_.pieces + 4 > params_.max_pieces_per_triangle || !(bound < kInf);
    if (bound <= goal() || last) {
      if (bound > goal()) ++result_.open;
      result_.bound = std::max(result_.bound, bound);
      return;
    }
    const Vec3 m01 = 0.5 * (p[0] + p[1]), m12 = 0.5 * (p[1] + p[2]), m20 = 0.5 * (p[2] + p[0]);
    piece({p[0], m01, m20}, depth + 1);
    piece({m01, p[1], m12}, depth + 1);
    piece({m20, m12, p[2]}, depth + 1);
    piece({m01, m12, m20}, depth + 1);
  }

  const AngularIndex& index_;
  const SurfaceProofParams& params_;
  double floor_;
  double cover_ = 0;
  TriangleResult result_;
  std::vector<std::uint32_t> ids_;
  std::vector<Candidate> candidates_;
  std::vector<std::vector<std::uint32_t>> lists_;
};

std::array<Vec3, 3> cornersOf(const Mesh& mesh, std::size_t t) {
  const auto& tri = mesh.triangles[t];
  return {toDouble(mesh.vertices_s[tri[0]]), toDouble(mesh.vertices_s[tri[1]]),
          toDouble(mesh.vertices_s[tri[2]])};
}

}  // namespace

SurfaceProof proveSurfaceBound(const Mesh& final_mesh, const Mesh& reference,
                               const SurfaceProofParams& params) {
  SurfaceProof out;
  const std::size_t count = final_mesh.triangles.size();
  if (count == 0) return out;
  const unsigned threads = std::clamp(params.threads, 1u, 256u);
  const AngularIndex index(reference, threads);
  out.index_bytes = index.bytes();
  constexpr std::size_t kChunk = 64;

  // Probes first (each triangle's centroid and edge midpoints, exact): their
  // maximum is a floor under the scan's attained value, which every triangle
  // may then be proven to (plus tolerance) instead of to its own.
  std::vector<double> probe(count, 0);
  forEachChunk(count, kChunk, threads, [&](std::size_t, std::size_t begin, std::size_t end) {
    std::vector<std::uint32_t> scratch;
    for (std::size_t t = begin; t < end; ++t) {
      const auto p = cornersOf(final_mesh, t);
      const std::array<Vec3, 4> probes = {(p[0] + p[1] + p[2]) / 3, 0.5 * (p[0] + p[1]),
                                          0.5 * (p[1] + p[2]), 0.5 * (p[2] + p[0])};
      for (const auto& q : probes) {
        probe[t] = std::max(probe[t], index.distance(q, params.cover_m, scratch));
      }
    }
  });
  const double floor_m = *std::max_element(probe.begin(), probe.end());

  std::vector<TriangleResult> results(count);
  forEachChunk(count, kChunk, threads, [&](std::size_t, std::size_t begin, std::size_t end) {
    TriangleProof proof(index, params, floor_m);
    for (std::size_t t = begin; t < end; ++t) {
      results[t] = index.empty() ? TriangleResult{kInf, kInf, 0, 1}
                                 : proof.prove(cornersOf(final_mesh, t), probe[t]);
    }
  });
  for (std::size_t t = 0; t < count; ++t) {
    const TriangleResult& r = results[t];
    const double bound = r.bound + kSurfaceProofRoundingMarginM;
    out.proven_m = std::max(out.proven_m, bound);
    out.attained_m = std::max(out.attained_m, r.attained);
    out.pieces += r.pieces;
    out.open_pieces += r.open;
    if (bound > params.bound_m) {
      out.unproven_triangles.push_back(static_cast<std::uint32_t>(t));
      if (r.attained > params.bound_m) ++out.violating_triangles;
    }
  }
  return out;
}

}  // namespace ta::meshing
