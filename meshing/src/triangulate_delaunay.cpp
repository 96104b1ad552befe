// The Delaunay triangulation in angular space (triangulate_steps.hpp): the
// sites, their insertion order, the seam of a 360 deg scan, and the
// triangulation in one part or in parts.

#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_data_structure_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <algorithm>
#include <array>
#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <memory>
#include <mutex>
#include <utility>
#include <vector>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "parallel_chunks.hpp"
#include "triangulate_steps.hpp"

namespace ta::detail {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using VertexBase = CGAL::Triangulation_vertex_base_with_info_2<std::uint32_t, Kernel>;
using Tds = CGAL::Triangulation_data_structure_2<VertexBase>;
using Delaunay = CGAL::Delaunay_triangulation_2<Kernel, Tds>;
using Point2 = Kernel::Point_2;

// Width of the azimuth band copied across the seam of a 360 deg scan. A
// triangle near the seam is kept only if its circumdisk lies inside the
// copied range, so triangles with circumradius below half of this always
// survive; larger ones there (sky, big shadows) are ones the shadow filter
// removes anyway.
constexpr double kSeamBandRad = 10.0 * kPi / 180.0;
// Slack on the circumdisk test, far above its rounding error.
constexpr double kSeamDiskSlackRad = 1e-6;

// The 8 bits of each index spread to the even bits.
constexpr std::array<std::uint16_t, 256> kSpread8 = [] {
  std::array<std::uint16_t, 256> t{};
  for (std::uint32_t x = 0; x < 256; ++x) {
    for (int bit = 0; bit < 8; ++bit)
      t[x] = static_cast<std::uint16_t>(t[x] | (((x >> bit) & 1u) << (2 * bit)));
  }
  return t;
}();

// Spreads the 16 bits of x to the even bits of the result.
std::uint32_t spreadBits(std::uint32_t x) {
  return kSpread8[x & 0xFFu] | static_cast<std::uint32_t>(kSpread8[x >> 8]) << 16;
}

// Sorts order[begin, end) (site indices) by codes[site], stably, as two
// LSD radix passes of 16 bits; under 4096 sites, by (code, site). Both
// digits are counted in one pass, and the keys (code << 32 | site) live only
// in `scratch`, between the passes.
void sortByCode(std::vector<std::uint32_t>& order, std::size_t begin, std::size_t end,
                const std::uint32_t* codes, std::uint64_t* scratch, std::vector<std::uint32_t>& low,
                std::vector<std::uint32_t>& high) {
  std::uint32_t* sites = order.data() + begin;
  const std::size_t n = end - begin;
  const auto key = [&](std::uint32_t site) {
    return static_cast<std::uint64_t>(codes[site]) << 32 | site;
  };
  if (n < 4096) {
    for (std::size_t i = 0; i < n; ++i) scratch[i] = key(sites[i]);
    std::sort(scratch, scratch + n);
    for (std::size_t i = 0; i < n; ++i) sites[i] = static_cast<std::uint32_t>(scratch[i]);
    return;
  }
  std::fill(low.begin(), low.end(), 0u);
  std::fill(high.begin(), high.end(), 0u);
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint32_t code = codes[sites[i]];
    ++low[code & 0xFFFFu];
    ++high[code >> 16];
  }
  std::uint32_t low_sum = 0, high_sum = 0;
  for (std::size_t d = 0; d < low.size(); ++d) {
    low_sum += std::exchange(low[d], low_sum);
    high_sum += std::exchange(high[d], high_sum);
  }
  for (std::size_t i = 0; i < n; ++i) {
    const std::uint64_t k = key(sites[i]);
    scratch[low[(k >> 32) & 0xFFFFu]++] = k;
  }
  for (std::size_t i = 0; i < n; ++i)
    sites[high[scratch[i] >> 48]++] = static_cast<std::uint32_t>(scratch[i]);
}

// The order to insert the sites in: a biased randomized insertion order
// (BRIO: a shuffle, then rounds of a quarter of the remaining size, as
// CGAL's spatial_sort does), each round in Morton order on a 16-bit grid.
// CGAL's own sort (Hilbert order by median splits over 8-byte indices)
// takes a third of its insertion time on a 500k-point raster; this takes
// under a tenth, and the insertion is as fast. Delaunay with CGAL's symbolic
// perturbation does not depend on the order, so neither does the mesh.
std::vector<std::uint32_t> insertionOrder(const std::vector<Point2>& sites) {
  const std::size_t n = sites.size();
  std::vector<std::uint32_t> order(n);
  for (std::size_t i = 0; i < n; ++i) order[i] = static_cast<std::uint32_t>(i);
  std::uint64_t state = 0x9E3779B97F4A7C15ULL;  // fixed seed: the same order every run
  for (std::size_t i = n; i > 1; --i) {
    state = state * 6364136223846793005ULL + 1442695040888963407ULL;
    std::swap(order[i - 1], order[static_cast<std::size_t>(((state >> 32) * i) >> 32)]);
  }

  double x0 = std::numeric_limits<double>::infinity(), y0 = x0, x1 = -x0, y1 = -x0;
  for (const Point2& p : sites) {
    x0 = std::min(x0, p.x()), x1 = std::max(x1, p.x());
    y0 = std::min(y0, p.y()), y1 = std::max(y1, p.y());
  }
  const double scale = 65535.0 / std::max({x1 - x0, y1 - y0, 1e-300});
  // Each site's code once, reading the sites in their order rather than
  // the shuffle's (4 bytes a site looked up at random, not 16). Both
  // buffers are written before they are read: not zeroed first.
  const auto codes = std::make_unique_for_overwrite<std::uint32_t[]>(n);
  const auto scratch = std::make_unique_for_overwrite<std::uint64_t[]>(n);
  for (std::size_t i = 0; i < n; ++i) {
    const auto qx = static_cast<std::uint32_t>(std::min(65535.0, (sites[i].x() - x0) * scale));
    const auto qy = static_cast<std::uint32_t>(std::min(65535.0, (sites[i].y() - y0) * scale));
    codes[i] = spreadBits(qx) | (spreadBits(qy) << 1);
  }
  std::vector<std::uint32_t> low(1u << 16), high(1u << 16);
  std::size_t end = n;
  for (; end > 64; end /= 4) sortByCode(order, end / 4, end, codes.get(), scratch.get(), low, high);
  sortByCode(order, 0, end, codes.get(), scratch.get(), low, high);
  return order;
}

// What the seam of a 360 deg scan needs to decide which triangles to keep
// (see seamKeeps).
struct SeamWindow {
  bool full_circle = false;
  double half = 0;                  // half the azimuth period
  double seam_lo = 0, seam_hi = 0;  // inside these a triangle is kept as is
  double disk_lo = 0, disk_hi = 0;  // the circumdisk bounds near the seam
};

SeamWindow seamWindow(bool full_circle) {
  SeamWindow w;
  w.full_circle = full_circle;
  const double period = std::round(2 * kPi / kAzimuthQuantum) * kAzimuthQuantum;
  w.half = 0.5 * period;
  w.seam_lo = -w.half + kSeamBandRad;
  w.seam_hi = w.half - kSeamBandRad;
  w.disk_lo = -w.half - kSeamBandRad + kSeamDiskSlackRad;
  w.disk_hi = w.half + kSeamBandRad - kSeamDiskSlackRad;
  return w;
}

// Whether the seam of a 360 deg scan keeps the triangle of CGAL face
// (p0, p1, p2) whose vertices are points i0, i1, i2 (copies as their
// originals). Depends on the three sites alone (the circumdisk is computed
// from the lexicographically smallest one, whatever CGAL's rotation of the
// face), so every triangulation holding the face decides the same.
bool seamKeeps(const SeamWindow& w, const Point2* p[3], std::uint32_t i0, std::uint32_t i1,
               std::uint32_t i2) {
  // Every triangle of the periodic triangulation appears once per copy;
  // keep the one whose azimuth centroid lies in [-pi, pi). The sum is exact
  // on the azimuth grid, so a translate never lands on the same side of the
  // window edge as its original.
  const double x0 = p[0]->x(), x1 = p[1]->x(), x2 = p[2]->x();
  const double sum = x0 + x1 + x2;
  if (sum < -3 * w.half || sum >= 3 * w.half) return false;
  const double lo = std::min({x0, x1, x2}), hi = std::max({x0, x1, x2});
  if (lo >= w.seam_lo && hi < w.seam_hi) return true;
  // Near the seam, trust only triangles whose circumdisk lies inside the
  // copied range: no point outside it could have broken them, so they are
  // triangles of the periodic triangulation and both sides of the seam
  // agree on them.
  if (i0 == i1 || i1 == i2 || i2 == i0) return false;
  int first = 0;
  for (int k = 1; k < 3; ++k) {
    if (*p[k] < *p[first]) first = k;
  }
  const Point2& a = *p[first];
  const Point2& b = *p[(first + 1) % 3];
  const Point2& c = *p[(first + 2) % 3];
  const double bx = b.x() - a.x(), by = b.y() - a.y();
  const double cx = c.x() - a.x(), cy = c.y() - a.y();
  const double d = 2 * (bx * cy - by * cx);
  const double b2 = bx * bx + by * by, c2 = cx * cx + cy * cy;
  const double ux = (cy * b2 - by * c2) / d, uy = (bx * c2 - cx * b2) / d;
  const double r = std::sqrt(ux * ux + uy * uy);
  return a.x() + ux - r >= w.disk_lo && a.x() + ux + r <= w.disk_hi;
}

// std::round for |v| < 2^62, inline (the libm call costs several times
// this): the truncation and the fraction are exact, and the sign is v's, as
// round's is (-0.3 gives -0).
inline double roundHalfAway(double v) {
  const double t = static_cast<double>(static_cast<std::int64_t>(v));
  const double frac = v - t;
  const double r = frac >= 0.5 ? t + 1 : frac <= -0.5 ? t - 1 : t;
  return std::copysign(r, v);
}

// The sites of the angular points: azimuths on the kAzimuthQuantum grid and,
// for a 360 deg scan, the seam copies after the n points, with the index of
// the point each copies.
void makeSites(const AngularPoints& pts, const SeamWindow& w, std::vector<Point2>& sites,
               std::vector<std::uint32_t>& copy_of) {
  const std::size_t n = pts.size();
  const double period = 2 * w.half;
  sites.clear();
  copy_of.clear();
  sites.reserve(w.full_circle ? n + n / 8 + 16 : n);
  for (std::size_t k = 0; k < n; ++k) {
    double az = roundHalfAway(pts.azimuth_rad[k] / kAzimuthQuantum) * kAzimuthQuantum;
    if (az >= w.half) az -= period;  // exact on the grid
    if (az < -w.half) az += period;
    sites.emplace_back(az, pts.elevation_rad[k]);
  }
  if (w.full_circle) {
    // Copy the points near the seam to the far side, so the triangles that
    // cross +-pi are built like any other.
    for (std::size_t k = 0; k < n; ++k) {
      const double az = sites[k].x(), el = sites[k].y();
      if (az < -w.half + kSeamBandRad) {
        sites.emplace_back(az + period, el);
        copy_of.push_back(static_cast<std::uint32_t>(k));
      }
      if (az >= w.half - kSeamBandRad) {
        sites.emplace_back(az - period, el);
        copy_of.push_back(static_cast<std::uint32_t>(k));
      }
    }
  }
}

// The whole triangulation in one part: what CGAL's range-of-pairs insert
// does (spatial sort, then insertion with the last vertex as hint), with a
// faster sort and without its copies of the points and infos. Takes `sites`
// (freed early).
Outcome triangulateOnePart(std::vector<Point2>& sites, std::vector<std::uint32_t>& copy_of,
                           std::size_t n, const SeamWindow& w, double short_edge_rad,
                           std::vector<Triangle>& triangles) {
  Delaunay dt;
  {
    const std::vector<std::uint32_t> order = insertionOrder(sites);
    Delaunay::Face_handle hint;
    for (const std::uint32_t i : order) {
      const Delaunay::Vertex_handle v = dt.insert(sites[i], hint);
      v->info() = i < n ? i : (copy_of[i - n] | kCopyBit);
      hint = v->face();
    }
  }
  // CGAL merges exactly equal points into one vertex.
  if (dt.number_of_vertices() != sites.size()) return Outcome::kDuplicates;
  std::vector<Point2>().swap(sites);  // the triangulation holds its own copy
  std::vector<std::uint32_t>().swap(copy_of);
  if (dt.dimension() < 2) return Outcome::kCollinear;

  // The nearest neighbour of every point is one of its Delaunay neighbours,
  // so any pair closer than the tolerance shows up as a short edge.
  const double short_edge2 = short_edge_rad * short_edge_rad;
  triangles.clear();
  triangles.reserve(2 * n + 16);
  // All faces in storage order (what finite_faces_begin filters), each
  // vertex loaded once and the infinite ones skipped by hand: half the
  // instructions of the filtered iterator and CGAL::squared_distance, which
  // computes the same (dx^2 + dy^2).
  const Delaunay::Vertex_handle infinite = dt.infinite_vertex();
  const auto short_edge = [short_edge2](const Point2& a, const Point2& b) {
    const double dx = a.x() - b.x(), dy = a.y() - b.y();
    return dx * dx + dy * dy < short_edge2;
  };
  for (auto f = dt.all_faces_begin(); f != dt.all_faces_end(); ++f) {
    const Delaunay::Vertex_handle v0 = f->vertex(0), v1 = f->vertex(1), v2 = f->vertex(2);
    if (v0 == infinite || v1 == infinite || v2 == infinite) continue;
    const Point2& p0 = v0->point();
    const Point2& p1 = v1->point();
    const Point2& p2 = v2->point();
    if (short_edge(p0, p1) || short_edge(p1, p2) || short_edge(p2, p0)) {
      triangles.clear();
      return Outcome::kDuplicates;
    }
    const std::uint32_t i0 = v0->info() & ~kCopyBit;
    const std::uint32_t i1 = v1->info() & ~kCopyBit;
    const std::uint32_t i2 = v2->info() & ~kCopyBit;
    if (w.full_circle) {
      const Point2* p[3] = {&p0, &p1, &p2};
      if (!seamKeeps(w, p, i0, i1, i2)) continue;
    }
    // CGAL's faces are counter-clockwise in (azimuth, elevation); azimuth
    // grows to the left, so seen from the sensor that is clockwise: reverse
    // them (dropFlatTriangles checks the result).
    triangles.push_back({i0, i2, i1});
  }
  return Outcome::kDone;
}

// ---------------------------------------------------------------------------
// The triangulation in parts (several threads, the same triangles).
//
// The sites S (points and seam copies, all distinct) are cut by elevation y
// into K parts at cuts c_1 < ... < c_{K-1} (c_0 = -inf, c_K = +inf), quantiles
// of a fixed sample of the sites; site s belongs to part k when
// c_k <= y(s) < c_{k+1}. Part k triangulates V_k: the sites it holds,
// H_k = { s : L_k <= y(s) <= U_k } (its own range widened by a band of its
// neighbours'; L_0 = -inf, U_{K-1} = +inf), plus the others' sites it is
// made to insert below. CGAL's Delaunay triangulation with its symbolic
// perturbation is the unique one of the perturbed (generic) points: a
// triangle T of sites of a set X is in DT(X) iff no other site of X is in
// T's perturbed circumdisk (for an infinite face: strictly outside its hull
// edge, or on it between its ends), a property of T and each site alone.
//
// A face F of DT(V_k) is examined when one of its vertices lies in k's own
// range. It is certified when no site of S outside V_k is in its disk:
// proven by its disk missing the bounding boxes of the sites below L_k and
// above U_k (with a bound on the rounding, Circumdisk), or, for the few
// that do not (big disks: the slivers along the scan's border, gaps; disks
// near a band's edge; infinite faces), by exact tests against the sites of
// a grid (SiteGrid). A certified face is in DT(S), and is kept when k owns
// it: its lowest vertex (by y) lies in k's own range (one owner per
// triangle). The sites a doubtful face has in its disk are inserted into
// DT(V_k), which destroys exactly the faces that have them in their disks:
// never a certified one. The faces that insertion makes are all at the new
// sites, and are examined in turn, until no examined face has any (or,
// after kMaxRounds, the part gives up and the scan is triangulated in one
// part).
//
// Then every T in DT(S) that k owns is a face of DT(V_k): take a point x
// inside T next to its lowest vertex A (in k's own range, so in V_k). x lies
// in a face F of DT(V_k) at A, examined. If F is finite, it is certified,
// so in DT(S), and overlaps T: F = T. If F is infinite, x lies outside its
// hull edge, so a vertex B of T does, strictly; B is not in V_k, and lies
// at or above A (A is T's lowest), where SiteGrid::hullConflicts would have
// found it. So the kept faces are DT(S), each once. As a check (the
// fallback makes a slip cost time, not triangles), they are counted: for
// distinct sites in dimension 2, DT(S) has 2|S| - 2 - h finite faces, h
// the sites on the boundary of the convex hull (collinear ones included). h
// comes from the parts: a site on S's hull boundary is on the hull boundary
// of every subset holding it, so the union of the parts' hull vertices holds
// every such site (and every extreme point); the number of them on the
// boundary of their own hull (exact orientation tests) is h.
//
// Duplicates: an exact duplicate pair lies in the same parts (same y), whose
// triangulation then has fewer vertices than sites. A short edge of any
// part's face is a close pair of S, and S has one iff DT(S) has a short
// edge (a site's nearest neighbour is a Delaunay neighbour), which the
// examined faces include: kDuplicates from any part is what the one-part
// code finds.

// Below this many sites a scan is triangulated in one part: the bands and
// the checks cost more than the parts save. Above, on 2+ threads, parts of
// at least kSitesPerPart sites, a power of two of them (the thread counts
// machines have), at least 2 and at most kMaxParts. The result does not
// depend on it.
constexpr std::size_t kMinSitesForParts = 20000;
constexpr std::size_t kSitesPerPart = 500000;
constexpr std::size_t kMaxParts = 8;
// Rounds of inserting the other parts' sites found in a part's faces.
constexpr int kMaxRounds = 4;
// Band on each side of a part's own range, as a share of all sites.
constexpr double kBandShare = 0.03;
// Least gap (rad) between a certified circumdisk and another part's sites,
// on top of the bound on its rounding.
constexpr double kBandSlackRad = 1e-9;

std::size_t partCount(std::size_t sites) {
  if (sites < kMinSitesForParts) return 1;
  return std::clamp<std::size_t>(std::bit_floor(sites / kSitesPerPart), 2, kMaxParts);
}

struct PartPlan {
  std::vector<double> cut;     // K + 1 values, -inf and +inf at the ends
  std::vector<double> lo, hi;  // the y range of sites each part holds
};

// The cuts and bands at quantiles of y over a fixed sample of the sites;
// false if they do not separate (y nearly constant).
bool planParts(const std::vector<Point2>& sites, std::size_t parts, PartPlan& plan) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  const std::size_t step = std::max<std::size_t>(1, sites.size() / 8192);
  std::vector<double> sample;
  sample.reserve(sites.size() / step + 1);
  for (std::size_t i = 0; i < sites.size(); i += step) sample.push_back(sites[i].y());
  std::sort(sample.begin(), sample.end());
  const auto quantile = [&](double q) {
    const double at = std::clamp(q, 0.0, 1.0) * static_cast<double>(sample.size() - 1);
    return sample[static_cast<std::size_t>(at)];
  };
  plan.cut.assign(parts + 1, 0.0);
  plan.lo.assign(parts, -kInf);
  plan.hi.assign(parts, kInf);
  plan.cut.front() = -kInf;
  plan.cut.back() = kInf;
  const double share = 1.0 / static_cast<double>(parts);
  for (std::size_t k = 1; k < parts; ++k) {
    plan.cut[k] = quantile(static_cast<double>(k) * share);
    if (!(plan.cut[k] > plan.cut[k - 1])) return false;
  }
  for (std::size_t k = 0; k < parts; ++k) {
    if (k > 0)
      plan.lo[k] = std::min(plan.cut[k], quantile(static_cast<double>(k) * share - kBandShare));
    if (k + 1 < parts) {
      plan.hi[k] =
          std::max(plan.cut[k + 1], quantile(static_cast<double>(k + 1) * share + kBandShare));
    }
  }
  return true;
}

// An axis-aligned box of sites (empty: x0 > x1).
struct Box {
  double x0 = std::numeric_limits<double>::infinity(), x1 = -x0, y0 = x0, y1 = -x0;
  bool empty() const { return x0 > x1; }
  void add(const Point2& p) {
    x0 = std::min(x0, p.x()), x1 = std::max(x1, p.x());
    y0 = std::min(y0, p.y()), y1 = std::max(y1, p.y());
  }
};

// The circumdisk of a CCW triangle (a, b, c), for tests proven despite
// rounding. The centre a + u is computed as usual; its error is bounded by
// about a thousand roundings of the terms it is made of, times the
// cancellation in the determinant (the differences of coordinates are exact
// or correct to one rounding, by the Sterbenz lemma). A point q is outside
// when dist(a + u, q) - |u| exceeds twice that bound, tested as
// |w|^2 - 2 w.u for w = q - a: no cancellation of the huge radius of a
// sliver along a border row.
class Circumdisk {
 public:
  Circumdisk(const Point2& a, const Point2& b, const Point2& c) : a_(a) {
    const double bx = b.x() - a.x(), by = b.y() - a.y();
    const double cx = c.x() - a.x(), cy = c.y() - a.y();
    const double p1 = bx * cy, p2 = by * cx;
    const double det = p1 - p2;
    if (!(det > 0)) return;
    const double b2 = bx * bx + by * by, c2 = cx * cx + cy * cy;
    ux_ = (cy * b2 - by * c2) / (2 * det);
    uy_ = (bx * c2 - cx * b2) / (2 * det);
    const double cancel = (std::abs(p1) + std::abs(p2)) / det;
    u_err_ =
        kRel * ((std::abs(cy * b2) + std::abs(by * c2) + std::abs(bx * c2) + std::abs(cx * b2)) /
                    (2 * det) +
                (std::abs(ux_) + std::abs(uy_)) * (1 + cancel));
    u_len_ = std::sqrt(ux_ * ux_ + uy_ * uy_);
    ok_ = std::isfinite(u_len_) && std::isfinite(u_err_);
  }

  // Whether the disk, closed, misses the closed box: proven (false when that
  // cannot be told).
  bool misses(const Box& box) const {
    if (box.empty()) return true;
    return outside(std::clamp(a_.x() + ux_, box.x0, box.x1),
                   std::clamp(a_.y() + uy_, box.y0, box.y1));
  }
  // Whether q is strictly outside the disk: proven (false when that cannot
  // be told).
  bool outside(double qx, double qy) const {
    if (!ok_) return false;
    const double wx = qx - a_.x(), wy = qy - a_.y();
    const double w2 = wx * wx + wy * wy;
    const double lhs = w2 - 2 * (wx * ux_ + wy * uy_);
    const double lhs_err = kRel * (w2 + 2 * (std::abs(wx * ux_) + std::abs(wy * uy_)));
    return lhs - lhs_err >
           2 * u_err_ * (std::sqrt(w2) + 2 * u_len_) + kBandSlackRad * kBandSlackRad;
  }

 private:
  static constexpr double kRel = 1e-13;
  Point2 a_;
  double ux_ = 0, uy_ = 0, u_err_ = 0, u_len_ = 0;
  bool ok_ = false;
};

// Whether the circumdisk of the CCW triangle (a, b, c) lies strictly inside
// lo < y < hi: the quick test for the many small, well-shaped triangles
// (the determinant's cancellation below 1000), whose circumcentre is then
// correct to far better than the 1e-9 relative and 1e-12 rad of slack.
// False when it cannot tell (Circumdisk then decides).
inline bool diskInStrip(const Point2& a, const Point2& b, const Point2& c, double lo, double hi) {
  const double bx = b.x() - a.x(), by = b.y() - a.y();
  const double cx = c.x() - a.x(), cy = c.y() - a.y();
  const double p1 = bx * cy, p2 = by * cx;
  const double det = p1 - p2;
  if (!(std::abs(p1) + std::abs(p2) < 1e3 * det)) return false;
  const double b2 = bx * bx + by * by, c2 = cx * cx + cy * cy;
  const double inv = 0.5 / det;
  const double ux = (cy * b2 - by * c2) * inv, uy = (bx * c2 - cx * b2) * inv;
  const double r2 = (ux * ux + uy * uy) * (1 + 1e-9);
  const double y = a.y() + uy;
  const double below = y - lo - 1e-12, above = hi - y - 1e-12;
  return below > 0 && below * below > r2 && above > 0 && above * above > r2;
}

// Whether the closed box lies strictly on the right of the line through u
// and v (inside a hull edge (u, v) seen as an infinite face; exact).
bool boxInside(const Point2& u, const Point2& v, const Box& b) {
  return CGAL::orientation(u, v, Point2(b.x0, b.y0)) == CGAL::RIGHT_TURN &&
         CGAL::orientation(u, v, Point2(b.x1, b.y0)) == CGAL::RIGHT_TURN &&
         CGAL::orientation(u, v, Point2(b.x0, b.y1)) == CGAL::RIGHT_TURN &&
         CGAL::orientation(u, v, Point2(b.x1, b.y1)) == CGAL::RIGHT_TURN;
}

// All sites in a grid of cells with their bounding boxes, to find the few
// of another part's that may lie in a big circumdisk or outside a part's
// hull edge. Built once, by the first part that needs it.
class SiteGrid {
 public:
  explicit SiteGrid(const std::vector<Point2>& sites) : sites_(sites) {
    // About 64 sites a cell, at most 64 x 64 cells, in blocks of 8 x 8.
    const auto side = static_cast<int>(std::sqrt(static_cast<double>(sites.size()) / 64.0));
    cells_ = std::clamp((side + kBlock - 1) / kBlock * kBlock, kBlock, 64);
    Box all;
    for (const Point2& p : sites) all.add(p);
    x0_ = all.x0, y0_ = all.y0;
    sx_ = cells_ / std::max(all.x1 - all.x0, 1e-300),
    sy_ = cells_ / std::max(all.y1 - all.y0, 1e-300);
    const std::size_t count = static_cast<std::size_t>(cells_) * cells_;
    std::vector<std::uint32_t> cell(sites.size());
    start_.assign(count + 1, 0);
    for (std::size_t i = 0; i < sites.size(); ++i) {
      cell[i] = cellOf(sites[i]);
      ++start_[cell[i] + 1];
    }
    for (std::size_t c = 0; c < count; ++c) start_[c + 1] += start_[c];
    index_.resize(sites.size());
    boxes_.assign(count, Box{});
    std::vector<std::uint32_t> fill(start_.begin(), start_.end() - 1);
    for (std::size_t i = 0; i < sites.size(); ++i) {
      index_[fill[cell[i]]++] = static_cast<std::uint32_t>(i);
      boxes_[cell[i]].add(sites[i]);
    }
    const int blocks = cells_ / kBlock;
    blocks_.assign(static_cast<std::size_t>(blocks) * blocks, Box{});
    for (int cy = 0; cy < cells_; ++cy) {
      for (int cx = 0; cx < cells_; ++cx) {
        const Box& b = boxes_[static_cast<std::size_t>(cy) * cells_ + cx];
        if (b.empty()) continue;
        Box& block = blocks_[static_cast<std::size_t>(cy / kBlock) * blocks + cx / kBlock];
        block.add(Point2(b.x0, b.y0));
        block.add(Point2(b.x1, b.y1));
      }
    }
  }

  // Appends the sites here that lie outside the hull edge (u, v) of a
  // triangulation (its inside on the right: (u, v) as an infinite face
  // has them) or on it between u and v: the sites whose insertion would
  // change that edge (exact).
  // Only sites outside lo <= y <= hi and at or above y_min are looked at.
  void hullConflicts(const Point2& u, const Point2& v, double lo, double hi, double y_min,
                     std::vector<std::uint32_t>& out) const {
    forCells(
        [&](const Box& b) {
          return (b.y0 >= lo && b.y1 <= hi) || b.y1 < y_min || boxInside(u, v, b);
        },
        [&](std::uint32_t i) {
          const Point2& q = sites_[i];
          if ((q.y() >= lo && q.y() <= hi) || q.y() < y_min) return;
          const CGAL::Orientation o = CGAL::orientation(u, v, q);
          if (o == CGAL::LEFT_TURN ||
              (o == CGAL::COLLINEAR && CGAL::collinear_are_strictly_ordered_along_line(u, q, v))) {
            out.push_back(i);
          }
        });
  }

  // Appends the sites here that lie in the CCW face's circumdisk, perturbed
  // as the triangulation `dt` decides it (exact). Only sites outside
  // lo <= y <= hi are looked at. A face of dt has none of dt's other
  // vertices in it, so what this finds is not in dt.
  void conflicts(const Delaunay& dt, const Point2& p0, const Point2& p1, const Point2& p2,
                 double lo, double hi, std::vector<std::uint32_t>& out) const {
    const Circumdisk disk(p0, p1, p2);
    forCells([&](const Box& b) { return (b.y0 >= lo && b.y1 <= hi) || disk.misses(b); },
             [&](std::uint32_t i) {
               const Point2& q = sites_[i];
               if ((q.y() >= lo && q.y() <= hi) || disk.outside(q.x(), q.y())) return;
               if (q == p0 || q == p1 || q == p2) return;
               if (dt.side_of_oriented_circle(p0, p1, p2, q, true) == CGAL::ON_POSITIVE_SIDE)
                 out.push_back(i);
             });
  }

 private:
  static constexpr int kBlock = 8;

  // visit(site) for the sites of every non-empty cell whose box, and whose
  // block's box, skip(box) does not rule out.
  template <class Skip, class Visit>
  void forCells(const Skip& skip, const Visit& visit) const {
    const int blocks = cells_ / kBlock;
    for (int by = 0; by < blocks; ++by) {
      for (int bx = 0; bx < blocks; ++bx) {
        const Box& block = blocks_[static_cast<std::size_t>(by) * blocks + bx];
        if (block.empty() || skip(block)) continue;
        for (int cy = by * kBlock; cy < (by + 1) * kBlock; ++cy) {
          for (int cx = bx * kBlock; cx < (bx + 1) * kBlock; ++cx) {
            const std::size_t c = static_cast<std::size_t>(cy) * cells_ + cx;
            if (boxes_[c].empty() || skip(boxes_[c])) continue;
            for (std::uint32_t k = start_[c]; k < start_[c + 1]; ++k) visit(index_[k]);
          }
        }
      }
    }
  }

  std::uint32_t cellOf(const Point2& p) const {
    const int cx = std::clamp(static_cast<int>((p.x() - x0_) * sx_), 0, cells_ - 1);
    const int cy = std::clamp(static_cast<int>((p.y() - y0_) * sy_), 0, cells_ - 1);
    return static_cast<std::uint32_t>(cy * cells_ + cx);
  }

  const std::vector<Point2>& sites_;
  int cells_ = kBlock;  // per side
  double x0_ = 0, y0_ = 0, sx_ = 0, sy_ = 0;
  std::vector<std::uint32_t> start_, index_;
  std::vector<Box> boxes_, blocks_;
};

struct PartResult {
  Outcome outcome = Outcome::kDone;
  std::vector<Triangle> triangles;  // kept ones, after the seam window
  std::size_t kept = 0;             // certified owned faces
  std::vector<std::uint32_t> hull;  // site indices on the hull of DT(H_k)
};

template <class GridOf>
void triangulatePart(const std::vector<Point2>& sites, const std::vector<std::uint32_t>& copy_of,
                     std::size_t n, const SeamWindow& w, double short_edge2, const PartPlan& plan,
                     std::size_t k, const GridOf& grid_of, PartResult& out) {
  const double lo = plan.lo[k], hi = plan.hi[k];
  const double own_lo = plan.cut[k], own_hi = plan.cut[k + 1];
  std::vector<std::uint32_t> held;
  held.reserve(sites.size() / (plan.cut.size() - 1) + sites.size() / 8);
  Box others[2];  // the sites below and above those held
  for (std::size_t i = 0; i < sites.size(); ++i) {
    const double y = sites[i].y();
    if (y < lo)
      others[0].add(sites[i]);
    else if (y > hi)
      others[1].add(sites[i]);
    else
      held.push_back(static_cast<std::uint32_t>(i));
  }
  std::vector<Point2> local(held.size());
  for (std::size_t j = 0; j < held.size(); ++j) local[j] = sites[held[j]];

  Delaunay dt;
  {
    const std::vector<std::uint32_t> order = insertionOrder(local);
    Delaunay::Face_handle hint;
    for (const std::uint32_t j : order) {
      const Delaunay::Vertex_handle v = dt.insert(local[j], hint);
      v->info() = held[j];
      hint = v->face();
    }
  }
  if (dt.number_of_vertices() != held.size()) {
    out.outcome = Outcome::kDuplicates;
    return;
  }
  if (dt.dimension() < 2) {
    out.outcome = Outcome::kFallback;
    return;
  }
  std::vector<Point2>().swap(local);
  std::vector<std::uint32_t>().swap(held);

  const auto infoOf = [&](std::uint32_t site) {
    return site < n ? site : (copy_of[site - n] | kCopyBit);
  };
  const auto keep = [&](Delaunay::Face_handle f) {
    const Point2* p[3] = {&f->vertex(0)->point(), &f->vertex(1)->point(), &f->vertex(2)->point()};
    const std::uint32_t i0 = infoOf(f->vertex(0)->info()) & ~kCopyBit;
    const std::uint32_t i1 = infoOf(f->vertex(1)->info()) & ~kCopyBit;
    const std::uint32_t i2 = infoOf(f->vertex(2)->info()) & ~kCopyBit;
    ++out.kept;
    if (w.full_circle && !seamKeeps(w, p, i0, i1, i2)) return;
    out.triangles.push_back({i0, i2, i1});  // clockwise from the sensor, as in triangulateOnePart
  };
  const auto own = [&](const Point2& q) { return q.y() >= own_lo && q.y() < own_hi; };
  // Sorts a finite face into kept (owned and certified by the boxes),
  // doubtful (to test against the grid's sites) or neither (another part's);
  // infinite faces at this part's sites are doubtful: outside their hull
  // edge, the whole scan may have triangles this part does not.
  std::vector<Delaunay::Face_handle> doubtful;
  const auto examine = [&](Delaunay::Face_handle f) {
    if (dt.is_infinite(f)) {
      const int i = f->index(dt.infinite_vertex());
      if (own(f->vertex(Delaunay::ccw(i))->point()) || own(f->vertex(Delaunay::cw(i))->point())) {
        doubtful.push_back(f);
      }
      return true;
    }
    const Point2& p0 = f->vertex(0)->point();
    const Point2& p1 = f->vertex(1)->point();
    const Point2& p2 = f->vertex(2)->point();
    if (CGAL::squared_distance(p0, p1) < short_edge2 ||
        CGAL::squared_distance(p1, p2) < short_edge2 ||
        CGAL::squared_distance(p2, p0) < short_edge2) {
      return false;
    }
    if (!own(p0) && !own(p1) && !own(p2)) return true;
    bool certified = diskInStrip(p0, p1, p2, lo, hi);
    if (!certified) {
      const Circumdisk disk(p0, p1, p2);
      certified = disk.misses(others[0]) && disk.misses(others[1]);
    }
    if (certified) {
      const double min_y = std::min({p0.y(), p1.y(), p2.y()});
      if (min_y >= own_lo && min_y < own_hi) keep(f);
    } else {
      doubtful.push_back(f);  // a big disk, or one near the band's edge
    }
    return true;
  };
  out.triangles.reserve(2 * dt.number_of_vertices() / (plan.cut.size() - 1) + 16);
  for (auto f = dt.all_faces_begin(); f != dt.all_faces_end(); ++f) {
    if (!examine(f)) {
      out.outcome = Outcome::kDuplicates;
      return;
    }
  }
  // The doubtful faces (few) are tested against the other parts' sites
  // near them. The sites found in one are inserted: they are in no kept
  // face's disk, so every kept face stays; the faces they make are all at
  // them, and are examined in turn.
  std::vector<std::uint32_t> conflicts;
  std::vector<Delaunay::Vertex_handle> inserted;
  std::vector<Delaunay::Face_handle> fresh;
  const std::size_t max_extra = dt.number_of_vertices() / 16 + 64;
  std::size_t extra = 0;
  for (int round = 0; !doubtful.empty(); ++round) {
    const SiteGrid& grid = grid_of();
    conflicts.clear();
    for (const Delaunay::Face_handle f : doubtful) {
      const std::size_t before = conflicts.size();
      if (dt.is_infinite(f)) {
        // A triangle of this part's that the edge hides has its lowest
        // vertex at one of the edge's own ends, so it lies above that.
        const int i = f->index(dt.infinite_vertex());
        const Point2& u = f->vertex(Delaunay::ccw(i))->point();
        const Point2& v = f->vertex(Delaunay::cw(i))->point();
        const double y_min = own(u) && own(v) ? std::min(u.y(), v.y()) : own(u) ? u.y() : v.y();
        // Most hull edges face away from every other site: first the boxes.
        const auto inside = [&](Box b) {
          b.y0 = std::max(b.y0, y_min);
          return b.empty() || b.y0 > b.y1 || boxInside(u, v, b);
        };
        if (inside(others[0]) && inside(others[1])) continue;
        grid.hullConflicts(u, v, lo, hi, y_min, conflicts);
        continue;
      }
      const Point2& p0 = f->vertex(0)->point();
      const Point2& p1 = f->vertex(1)->point();
      const Point2& p2 = f->vertex(2)->point();
      grid.conflicts(dt, p0, p1, p2, lo, hi, conflicts);
      const double min_y = std::min({p0.y(), p1.y(), p2.y()});
      if (conflicts.size() == before && min_y >= own_lo && min_y < own_hi) keep(f);
    }
    doubtful.clear();
    if (conflicts.empty()) break;
    std::sort(conflicts.begin(), conflicts.end());
    conflicts.erase(std::unique(conflicts.begin(), conflicts.end()), conflicts.end());
    extra += conflicts.size();
    if (round == kMaxRounds || extra > max_extra) {
      out.outcome = Outcome::kFallback;
      return;
    }
    const std::size_t expected = dt.number_of_vertices() + conflicts.size();
    inserted.clear();
    Delaunay::Face_handle hint;
    for (const std::uint32_t i : conflicts) {
      inserted.push_back(dt.insert(sites[i], hint));
      inserted.back()->info() = i;
      hint = inserted.back()->face();
    }
    if (dt.number_of_vertices() != expected) {
      out.outcome = Outcome::kDuplicates;
      return;
    }
    fresh.clear();
    for (const Delaunay::Vertex_handle v : inserted) {
      Delaunay::Face_circulator f = dt.incident_faces(v), done = f;
      do {
        fresh.push_back(f);
      } while (++f != done);
    }
    std::sort(fresh.begin(), fresh.end());
    fresh.erase(std::unique(fresh.begin(), fresh.end()), fresh.end());
    for (const Delaunay::Face_handle f : fresh) {
      if (!examine(f)) {
        out.outcome = Outcome::kDuplicates;
        return;
      }
    }
  }
  Delaunay::Vertex_circulator v = dt.incident_vertices(dt.infinite_vertex()), done = v;
  do {
    out.hull.push_back(v->info());
  } while (++v != done);
}

// The number of `points` on the boundary of their convex hull, collinear
// ones included (Andrew's monotone chain popping right turns only), with
// exact orientation tests. The points are distinct and not all collinear.
std::size_t hullBoundaryCount(std::vector<Point2> points) {
  std::sort(points.begin(), points.end());
  points.erase(std::unique(points.begin(), points.end()), points.end());
  const auto chain = [](auto first, auto last) {
    std::vector<Point2> c;
    for (; first != last; ++first) {
      while (c.size() >= 2 &&
             CGAL::orientation(c[c.size() - 2], c.back(), *first) == CGAL::RIGHT_TURN)
        c.pop_back();
      c.push_back(*first);
    }
    return c.size();
  };
  return chain(points.begin(), points.end()) + chain(points.rbegin(), points.rend()) - 2;
}

// The triangulation in parts on up to `threads` threads; kFallback when the
// parts cannot show they hold all of it (see above). `parts` is K.
Outcome triangulateInParts(const std::vector<Point2>& sites,
                           const std::vector<std::uint32_t>& copy_of, std::size_t n,
                           const SeamWindow& w, double short_edge_rad, std::size_t parts,
                           unsigned threads, std::vector<std::vector<Triangle>>& pieces) {
  PartPlan plan;
  if (!planParts(sites, parts, plan)) return Outcome::kFallback;
  const double short_edge2 = short_edge_rad * short_edge_rad;
  std::vector<PartResult> results(parts);
  std::once_flag grid_once;
  std::unique_ptr<SiteGrid> grid;
  const auto grid_of = [&]() -> const SiteGrid& {
    std::call_once(grid_once, [&] { grid = std::make_unique<SiteGrid>(sites); });
    return *grid;
  };
  forEachIndex(parts, threads, [&](std::size_t k) {
    triangulatePart(sites, copy_of, n, w, short_edge2, plan, k, grid_of, results[k]);
  });
#if defined(__GLIBC__)
  // The workers' triangulations were freed into their own malloc arenas,
  // where the rest of the pipeline (on this thread) cannot reuse them: give
  // them back.
  if (threads > 1) malloc_trim(0);
#endif

  for (const auto& r : results) {
    if (r.outcome == Outcome::kDuplicates) return Outcome::kDuplicates;
  }
  std::size_t kept = 0;
  std::vector<Point2> hull;
  for (const auto& r : results) {
    if (r.outcome != Outcome::kDone) return Outcome::kFallback;
    kept += r.kept;
    for (const std::uint32_t s : r.hull) hull.push_back(sites[s]);
  }
  if (kept != 2 * sites.size() - 2 - hullBoundaryCount(std::move(hull))) return Outcome::kFallback;
  pieces.clear();
  for (auto& r : results) pieces.push_back(std::move(r.triangles));
  return Outcome::kDone;
}

}  // namespace

Outcome triangulateAngular(const AngularPoints& pts, const AngularOptions& options,
                           AngularTriangles& out) {
  const std::size_t n = pts.size();
  const SeamWindow w = seamWindow(options.full_circle);
  std::vector<Point2> sites;
  std::vector<std::uint32_t> copy_of;
  makeSites(pts, w, sites, copy_of);
  // One thread gains nothing from parts (the result is the same).
  std::size_t& parts = out.parts;
  parts = options.force_parts > 0 ? options.force_parts
          : options.threads > 1   ? partCount(sites.size())
                                  : 1;
  if (parts > 1) {
    const Outcome o = triangulateInParts(sites, copy_of, n, w, options.short_edge_rad, parts,
                                         options.threads, out.pieces);
    if (o != Outcome::kFallback) return o;
    parts = 1;
  }
  out.pieces.resize(1);
  return triangulateOnePart(sites, copy_of, n, w, options.short_edge_rad, out.pieces[0]);
}

}  // namespace ta::detail
