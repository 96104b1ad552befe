// The triangulation in parts (several threads, the same triangles), see
// triangulate_parts.hpp.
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

#include <algorithm>
#include <bit>
#include <cstddef>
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
#include "triangulate_certify.hpp"
#include "triangulate_parts.hpp"

namespace ta::meshing::detail {
namespace {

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

// Where the parts are cut (planParts): c_0 .. c_K, and the range H_k of the
// sites part k holds, [lo[k], hi[k]].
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

// What part k made (PartTriangulation).
struct PartResult {
  Outcome outcome = Outcome::kDone;
  std::vector<Triangle> triangles;  // kept ones, after the seam window
  std::size_t kept = 0;             // certified owned faces
  std::vector<std::uint32_t> hull;  // site indices on the hull of DT(H_k)
};

// The site grid, built by the first part that asks for it (most scans need
// none): the sites must outlive it.
class LazySiteGrid {
 public:
  explicit LazySiteGrid(const std::vector<Point2>& sites) : sites_(sites) {}

  // The grid, built on the first call (by one thread; the others wait).
  const SiteGrid& get() {
    std::call_once(once_, [&] { grid_ = std::make_unique<SiteGrid>(sites_); });
    return *grid_;
  }

 private:
  const std::vector<Point2>& sites_;
  std::once_flag once_;
  std::unique_ptr<SiteGrid> grid_;
};

// What every part reads: the sites, the seam window, the plan, the squared
// short-edge tolerance, and the shared site grid.
struct PartJob {
  const SiteSet& set;
  const SeamWindow& w;
  double short_edge2;
  const PartPlan& plan;
  LazySiteGrid& grid;
};

// Part k's triangulation (see the proof above): DT(V_k) of the sites it
// holds, its faces examined, the doubtful ones tested against the grid and
// the sites found inserted, in rounds; the kept faces, the count of the
// certified owned ones and the hull go to `out`.
class PartTriangulation {
 public:
  PartTriangulation(const PartJob& job, std::size_t k, PartResult& out)
      : job_(job),
        held_{job.plan.lo[k], job.plan.hi[k]},
        own_lo_(job.plan.cut[k]),
        own_hi_(job.plan.cut[k + 1]),
        out_(out) {}

  // kDone with `out` filled; kDuplicates or kFallback as triangulateInParts.
  Outcome run() {
    if (const Outcome o = triangulateHeld(); o != Outcome::kDone) return o;
    out_.triangles.reserve(2 * dt_.number_of_vertices() / (job_.plan.cut.size() - 1) + 16);
    for (auto f = dt_.all_faces_begin(); f != dt_.all_faces_end(); ++f) {
      if (!examine(f)) return Outcome::kDuplicates;
    }
    if (const Outcome o = resolveDoubtful(); o != Outcome::kDone) return o;
    collectHull();
    return Outcome::kDone;
  }

 private:
  Outcome triangulateHeld();
  Outcome resolveDoubtful();
  void findConflicts(const SiteGrid& grid, std::vector<std::uint32_t>& conflicts);
  void hullEdgeConflicts(Delaunay::Face_handle f, const SiteGrid& grid,
                         std::vector<std::uint32_t>& conflicts) const;
  bool insertSites(const std::vector<std::uint32_t>& conflicts,
                   std::vector<Delaunay::Vertex_handle>& inserted);
  bool examineFresh(const std::vector<Delaunay::Vertex_handle>& inserted,
                    std::vector<Delaunay::Face_handle>& fresh);
  void collectHull();

  // A vertex info as triangulateOnePart stores it, from a site index.
  std::uint32_t infoOf(std::uint32_t site) const {
    return site < job_.set.n ? site : (job_.set.copy_of[site - job_.set.n] | kCopyBit);
  }
  bool own(const Point2& q) const { return q.y() >= own_lo_ && q.y() < own_hi_; }
  void keep(Delaunay::Face_handle f);
  bool examine(Delaunay::Face_handle f);

  const PartJob& job_;
  const YRange held_;             // the y range of the sites held, H_k
  const double own_lo_, own_hi_;  // the part's own range
  Box others_[2];                 // the sites below and above those held
  Delaunay dt_;
  std::vector<Delaunay::Face_handle> doubtful_;
  PartResult& out_;
};

// Triangulates the sites held, H_k; the others' bounding boxes to others_.
Outcome PartTriangulation::triangulateHeld() {
  const std::vector<Point2>& sites = job_.set.sites;
  const double lo = held_.lo, hi = held_.hi;
  std::vector<std::uint32_t> held;
  held.reserve(sites.size() / (job_.plan.cut.size() - 1) + sites.size() / 8);
  for (std::size_t i = 0; i < sites.size(); ++i) {
    const double y = sites[i].y();
    if (y < lo)
      others_[0].add(sites[i]);
    else if (y > hi)
      others_[1].add(sites[i]);
    else
      held.push_back(static_cast<std::uint32_t>(i));
  }
  std::vector<Point2> local(held.size());
  for (std::size_t j = 0; j < held.size(); ++j) local[j] = sites[held[j]];
  {
    const std::vector<std::uint32_t> order = insertionOrder(local);
    Delaunay::Face_handle hint;
    for (const std::uint32_t j : order) {
      const Delaunay::Vertex_handle v = dt_.insert(local[j], hint);
      v->info() = held[j];
      hint = v->face();
    }
  }
  if (dt_.number_of_vertices() != held.size()) return Outcome::kDuplicates;
  if (dt_.dimension() < 2) return Outcome::kFallback;
  return Outcome::kDone;
}

// Keeps an owned, certified face: counted, and its triangle kept if the
// seam window keeps it.
void PartTriangulation::keep(Delaunay::Face_handle f) {
  const SeamWindow& w = job_.w;
  const Point2* p[3] = {&f->vertex(0)->point(), &f->vertex(1)->point(), &f->vertex(2)->point()};
  const std::uint32_t i0 = infoOf(f->vertex(0)->info()) & ~kCopyBit;
  const std::uint32_t i1 = infoOf(f->vertex(1)->info()) & ~kCopyBit;
  const std::uint32_t i2 = infoOf(f->vertex(2)->info()) & ~kCopyBit;
  ++out_.kept;
  if (w.full_circle && !seamKeeps(w, p, i0, i1, i2)) return;
  out_.triangles.push_back({i0, i2, i1});  // clockwise from the sensor, as in triangulateOnePart
}

// Sorts a finite face into kept (owned and certified by the boxes),
// doubtful (to test against the grid's sites) or neither (another part's);
// infinite faces at this part's sites are doubtful: outside their hull
// edge, the whole scan may have triangles this part does not. False: the
// face has a short edge (duplicates).
bool PartTriangulation::examine(Delaunay::Face_handle f) {
  if (dt_.is_infinite(f)) {
    const int i = f->index(dt_.infinite_vertex());
    if (own(f->vertex(Delaunay::ccw(i))->point()) || own(f->vertex(Delaunay::cw(i))->point())) {
      doubtful_.push_back(f);
    }
    return true;
  }
  const double short_edge2 = job_.short_edge2;
  const Point2& p0 = f->vertex(0)->point();
  const Point2& p1 = f->vertex(1)->point();
  const Point2& p2 = f->vertex(2)->point();
  if (CGAL::squared_distance(p0, p1) < short_edge2 ||
      CGAL::squared_distance(p1, p2) < short_edge2 ||
      CGAL::squared_distance(p2, p0) < short_edge2) {
    return false;
  }
  if (!own(p0) && !own(p1) && !own(p2)) return true;
  bool certified = diskInStrip(p0, p1, p2, held_.lo, held_.hi);
  if (!certified) {
    const Circumdisk disk(p0, p1, p2);
    certified = disk.misses(others_[0]) && disk.misses(others_[1]);
  }
  if (certified) {
    const double min_y = std::min({p0.y(), p1.y(), p2.y()});
    if (min_y >= own_lo_ && min_y < own_hi_) keep(f);
  } else {
    doubtful_.push_back(f);  // a big disk, or one near the band's edge
  }
  return true;
}

// The doubtful faces (few) are tested against the other parts' sites near
// them. The sites found in one are inserted: they are in no kept face's
// disk, so every kept face stays; the faces they make are all at them, and
// are examined in turn.
Outcome PartTriangulation::resolveDoubtful() {
  std::vector<std::uint32_t> conflicts;
  std::vector<Delaunay::Vertex_handle> inserted;
  std::vector<Delaunay::Face_handle> fresh;
  const std::size_t max_extra = dt_.number_of_vertices() / 16 + 64;
  std::size_t extra = 0;
  for (int round = 0; !doubtful_.empty(); ++round) {
    const SiteGrid& grid = job_.grid.get();
    conflicts.clear();
    findConflicts(grid, conflicts);
    if (conflicts.empty()) break;
    std::sort(conflicts.begin(), conflicts.end());
    conflicts.erase(std::unique(conflicts.begin(), conflicts.end()), conflicts.end());
    extra += conflicts.size();
    if (round == kMaxRounds || extra > max_extra) return Outcome::kFallback;
    if (!insertSites(conflicts, inserted)) return Outcome::kDuplicates;
    if (!examineFresh(inserted, fresh)) return Outcome::kDuplicates;
  }
  return Outcome::kDone;
}

// The other parts' sites in the doubtful faces, appended to `conflicts`;
// a finite doubtful face with none is certified, and kept if owned. Empties
// the doubtful list.
void PartTriangulation::findConflicts(const SiteGrid& grid, std::vector<std::uint32_t>& conflicts) {
  for (const Delaunay::Face_handle f : doubtful_) {
    const std::size_t before = conflicts.size();
    if (dt_.is_infinite(f)) {
      hullEdgeConflicts(f, grid, conflicts);
      continue;
    }
    const Point2& p0 = f->vertex(0)->point();
    const Point2& p1 = f->vertex(1)->point();
    const Point2& p2 = f->vertex(2)->point();
    grid.conflicts(dt_, f, held_, conflicts);
    const double min_y = std::min({p0.y(), p1.y(), p2.y()});
    if (conflicts.size() == before && min_y >= own_lo_ && min_y < own_hi_) keep(f);
  }
  doubtful_.clear();
}

// The other parts' sites that would change the hull edge of the infinite
// face f, appended to `conflicts`.
void PartTriangulation::hullEdgeConflicts(Delaunay::Face_handle f, const SiteGrid& grid,
                                          std::vector<std::uint32_t>& conflicts) const {
  // A triangle of this part's that the edge hides has its lowest vertex at
  // one of the edge's own ends, so it lies above that.
  const int i = f->index(dt_.infinite_vertex());
  const Point2& u = f->vertex(Delaunay::ccw(i))->point();
  const Point2& v = f->vertex(Delaunay::cw(i))->point();
  const double y_min = own(u) && own(v) ? std::min(u.y(), v.y()) : own(u) ? u.y() : v.y();
  // Most hull edges face away from every other site: first the boxes.
  const auto inside = [&](Box b) {
    b.y0 = std::max(b.y0, y_min);
    return b.empty() || b.y0 > b.y1 || boxInside(u, v, b);
  };
  if (inside(others_[0]) && inside(others_[1])) return;
  grid.hullConflicts(HullEdge{u, v, y_min}, held_, conflicts);
}

// Inserts the sites `conflicts` into the part's triangulation, their
// vertices to `inserted`; false if one was a duplicate.
bool PartTriangulation::insertSites(const std::vector<std::uint32_t>& conflicts,
                                    std::vector<Delaunay::Vertex_handle>& inserted) {
  const std::size_t expected = dt_.number_of_vertices() + conflicts.size();
  inserted.clear();
  Delaunay::Face_handle hint;
  for (const std::uint32_t i : conflicts) {
    inserted.push_back(dt_.insert(job_.set.sites[i], hint));
    inserted.back()->info() = i;
    hint = inserted.back()->face();
  }
  return dt_.number_of_vertices() == expected;
}

// Examines the faces at the `inserted` vertices, each once (in `fresh`);
// false if one has a short edge.
bool PartTriangulation::examineFresh(const std::vector<Delaunay::Vertex_handle>& inserted,
                                     std::vector<Delaunay::Face_handle>& fresh) {
  fresh.clear();
  for (const Delaunay::Vertex_handle v : inserted) {
    Delaunay::Face_circulator f = dt_.incident_faces(v), done = f;
    do {
      fresh.push_back(f);
    } while (++f != done);
  }
  std::sort(fresh.begin(), fresh.end());
  fresh.erase(std::unique(fresh.begin(), fresh.end()), fresh.end());
  for (const Delaunay::Face_handle f : fresh) {
    if (!examine(f)) return false;
  }
  return true;
}

// The site indices on the hull of the part's triangulation, to out_.hull.
void PartTriangulation::collectHull() {
  Delaunay::Vertex_circulator v = dt_.incident_vertices(dt_.infinite_vertex()), done = v;
  do {
    out_.hull.push_back(v->info());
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

// The parts' results as one: kDuplicates if any part found some; kFallback
// if any part gave up or the kept faces are not as many as DT(S) has (see
// above); else their triangles moved to `pieces`.
Outcome gatherParts(const std::vector<Point2>& sites, std::vector<PartResult>& results,
                    std::vector<std::vector<Triangle>>& pieces) {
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

std::size_t partCount(std::size_t sites) {
  if (sites < kMinSitesForParts) return 1;
  return std::clamp<std::size_t>(std::bit_floor(sites / kSitesPerPart), 2, kMaxParts);
}

Outcome triangulateInParts(const SiteSet& set, const SeamWindow& w, const PartsOptions& options,
                           std::vector<std::vector<Triangle>>& pieces) {
  const std::vector<Point2>& sites = set.sites;
  const std::size_t parts = options.parts;
  const unsigned threads = options.threads;
  PartPlan plan;
  if (!planParts(sites, parts, plan)) return Outcome::kFallback;
  const double short_edge2 = options.short_edge_rad * options.short_edge_rad;
  std::vector<PartResult> results(parts);
  LazySiteGrid grid(sites);
  const PartJob job{set, w, short_edge2, plan, grid};
  forEachIndex(parts, threads, [&](std::size_t k) {
    PartTriangulation part(job, k, results[k]);
    results[k].outcome = part.run();
  });
#if defined(__GLIBC__)
  // The workers' triangulations were freed into their own malloc arenas,
  // where the rest of the pipeline (on this thread) cannot reuse them: give
  // them back.
  if (threads > 1) malloc_trim(0);
#endif
  return gatherParts(sites, results, pieces);
}

}  // namespace ta::meshing::detail
