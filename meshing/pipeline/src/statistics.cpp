// The scan statistics (DESIGN.md, "Scan statistics"). Choices the table
// leaves open, made here:
//  - Degenerate (zero-area) triangles are counted: they are in the triangle
//    count, the histogram counts and the count-weighted slope statistics, at
//    the least slope a plane through them can have (the inclination of the
//    line they lie on). With no area they weigh nothing in the area-weighted
//    statistics and the area fractions.
//  - max_elevation_m and relief_m use every vertex of the final mesh (the
//    pipeline's meshes are compact: every vertex is in a triangle).
//  - A zero viewable area (effective_range_m = 0) gives coverage 0; a mesh of
//    zero area gives area fractions of 0.
//  - Coverage is the union of the triangles' projections inside the sector
//    (sectorCoveragePct), not the summed projected area over the sector's:
//    that sum counts overlapping ground twice and ground outside the sector
//    too, and went past 100 % on 7 of 121 submaps of a campaign.
// Every pass is linear in the mesh size, with no hashing: this runs on the
// full-resolution mesh of 500k-point scans.
#include "ta/meshing/statistics.hpp"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <functional>
#include <limits>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include "parallel_chunks.hpp"
#include "scalar_vec3.hpp"

namespace ta::meshing {
namespace {

// Slopes this far below a bin edge count in the bin above it: the slope
// computed for a plane at exactly 45 deg can round to 44.99999999999 deg, and
// it belongs in the bin that starts at 45.
constexpr double kBinEdgeSlackDeg = 1e-9;

// A triangle whose doubled area is at most this fraction of its longest edge
// squared (the sine of its largest angle, roughly) is degenerate: its normal
// is rounding noise, so it has no slope of its own.
constexpr double kDegenerateSine = 1e-12;

// The most bins a histogram may have (slope_bin_deg >= 0.01 deg).
constexpr double kMaxBins = 9000;

std::size_t binCount(double bin_deg) {
  // validateStatisticsParams guarantees a whole number in [1, kMaxBins]; the
  // clamp keeps a release build defined if a caller skipped validation.
  const double bins = std::round(90.0 / bin_deg);
  return static_cast<std::size_t>(std::clamp(std::isfinite(bins) ? bins : 1.0, 1.0, kMaxBins));
}

// Mean and population variance under non-negative weights, one pass
// (West 1979): no per-triangle storage and no E[x^2] - E[x]^2 cancellation,
// which would swamp the ~0 spread of a plane.
class WeightedMoments {
 public:
  void add(double x, double w) {
    if (!(w > 0)) return;
    weight_ += w;
    const double delta = x - mean_;
    mean_ += (w / weight_) * delta;
    m2_ += w * delta * (x - mean_);
  }
  double mean() const { return weight_ > 0 ? mean_ : 0.0; }
  double stddev() const { return weight_ > 0 ? std::sqrt(std::max(0.0, m2_ / weight_)) : 0.0; }

 private:
  double weight_ = 0;
  double mean_ = 0;
  double m2_ = 0;
};

struct TriangleGeometry {
  double area_m2 = 0;
  double projected_area_m2 = 0;  // on the site xy plane
  double cos_slope = 1;          // |n_z| of the unit normal in W: the slope is its acos
  bool degenerate = false;
};

// z in W of a vector in S: row 2 of R_WS dotted with it, summed as Eigen
// sums a row of a (column-major) matrix, x + (y + z), so the bits are those
// of R_WS.row(2).dot(v) (scalar_vec3.hpp).
struct WorldZ {
  explicit WorldZ(const Eigen::Matrix3d& R_WS) : x(R_WS(2, 0)), y(R_WS(2, 1)), z(R_WS(2, 2)) {}
  double of(const Vec3& v) const { return x * v.x + (y * v.y + z * v.z); }
  double x, y, z;
};

// Geometry of one triangle, computed from its vertices in S with the normal
// turned into W by R_WS: lengths, areas and angles are invariant under the
// rigid T_WS, so mapping the normal alone equals mapping every vertex, with
// less rounding (float inputs stay exact in double) and a third of the work.
// Inlined into the per-triangle loops: as a call, passing the vertices and
// returning the result through memory cost a sixth of the histogram.
[[gnu::always_inline]] inline TriangleGeometry triangleGeometry(const Vec3& a, const Vec3& b,
                                                                const Vec3& c,
                                                                const WorldZ& world_z) {
  const Vec3 ab = b - a, ac = c - a, bc = c - b;
  const Vec3 cross_s = cross(ab, ac);
  const double twice_area = norm(cross_s);
  TriangleGeometry g;
  g.area_m2 = 0.5 * twice_area;
  const double n_z = world_z.of(cross_s);  // z of the (unnormalized) normal in W
  g.projected_area_m2 = 0.5 * std::abs(n_z);
  // Longest edge: the reference scale for degeneracy, and the line a
  // degenerate triangle lies on.
  const double ab_sq = squaredNorm(ab), ac_sq = squaredNorm(ac), bc_sq = squaredNorm(bc);
  const double longest_sq = std::max(std::max(ab_sq, ac_sq), bc_sq);
  g.degenerate = !(twice_area > kDegenerateSine * longest_sq);
  if (!g.degenerate) {
    g.cos_slope = std::min(1.0, std::abs(n_z) / twice_area);
  } else if (longest_sq > 0) {
    // Every plane through the line holds the triangle; take the least steep,
    // whose slope is the line's own inclination (flat for a single point).
    // The first of the longest edges in the order ab, ac, bc (picked here,
    // off the common path, so the edges need not leave registers).
    const Vec3& longest = ab_sq == longest_sq ? ab : ac_sq == longest_sq ? ac : bc;
    const double rise = std::min(1.0, std::abs(world_z.of(longest)) / std::sqrt(longest_sq));
    g.cos_slope = std::sqrt(1.0 - rise * rise);
  }
  return g;
}

double slopeDeg(const TriangleGeometry& g) {
  return std::acos(g.cos_slope) * (180.0 / std::numbers::pi);
}

Vec3 vertexAt(const Mesh& mesh, std::uint32_t i) {
  assert(i < mesh.vertices_s.size() && "triangle index out of range");
  return toVec3(mesh.vertices_s[i]);
}

// The slope bins as cosines: bin(c) for the cosine c of a slope is the
// number of bin edges at or below the slope, counted against the cosines of
// the edges (no acos per triangle; the full-resolution mesh needs none
// otherwise). Edge k (k = 1 .. bins - 1) starts bin k; the slack moves it
// down so a slope within rounding of the edge lands above it.
//
// A table over c narrows the count to the edges near c, with the same
// comparisons (c <= cos_edge) and hence the same bins as counting every
// edge: cell j of kCells holds the c with j <= c * kCells < j + 1 (exact:
// kCells is a power of two, so c * kCells is not rounded), and with the
// cosines non-increasing in k (checked; the plain count otherwise),
//  - every edge k < first_[j] = #{k : cos_edge_k >= (j + 1) / kCells} has
//    cos_edge_k > c, so it counts, and
//  - every edge k >= last_[j] = #{k : cos_edge_k >= j / kCells} has
//    cos_edge_k < j / kCells <= c, so it does not;
// the edges between them are compared one by one as before, and the count
// of those is the first that fails (the passing ones form a prefix).
class SlopeBins {
 public:
  explicit SlopeBins(double bin_deg) : bin_deg_(bin_deg), bins_(binCount(bin_deg)) {
    for (std::size_t k = 1; k < bins_; ++k) {
      cos_edge_.push_back(
          std::cos((static_cast<double>(k) * bin_deg - kBinEdgeSlackDeg) * std::numbers::pi / 180));
    }
    non_increasing_ = std::is_sorted(cos_edge_.rbegin(), cos_edge_.rend());
    if (!non_increasing_) return;
    first_.resize(kCells + 1);
    last_.resize(kCells + 1);
    const auto atOrAbove = [&](double x) {
      return static_cast<std::uint32_t>(
          std::partition_point(cos_edge_.begin(), cos_edge_.end(),
                               [x](double edge) { return edge >= x; }) -
          cos_edge_.begin());
    };
    for (std::size_t j = 0; j <= kCells; ++j) {
      first_[j] = atOrAbove(static_cast<double>(j + 1) / kCells);
      last_[j] = atOrAbove(static_cast<double>(j) / kCells);
    }
  }

  double binDeg() const { return bin_deg_; }
  std::size_t bins() const { return bins_; }

  [[gnu::always_inline]] std::size_t binOf(double c) const {
    if (non_increasing_ && c >= 0 && c <= 1) {
      const std::size_t cell = static_cast<std::size_t>(c * kCells);
      std::size_t bin = first_[cell];
      const std::size_t last = last_[cell];
      if (last - bin > kLinearEdges) {
        return static_cast<std::size_t>(
            std::partition_point(cos_edge_.begin() + static_cast<std::ptrdiff_t>(bin),
                                 cos_edge_.begin() + static_cast<std::ptrdiff_t>(last),
                                 [c](double edge) { return c <= edge; }) -
            cos_edge_.begin());
      }
      while (bin < last && c <= cos_edge_[bin]) ++bin;
      return bin;
    }
    // Without the table (c outside [0, 1], i.e. NaN, or cosines out of
    // order), as before it. A slope of exactly 90 deg passes every edge and
    // lands in the last bin, not past it.
    if (cos_edge_.size() > kLinearEdgesUntabled) {
      return static_cast<std::size_t>(std::partition_point(cos_edge_.begin(), cos_edge_.end(),
                                                           [c](double edge) { return c <= edge; }) -
                                      cos_edge_.begin());
    }
    std::size_t bin = 0;
    for (const double edge : cos_edge_) bin += c <= edge;
    return bin;
  }

 private:
  static constexpr std::size_t kCells = 4096;
  static constexpr std::size_t kLinearEdges = 8;
  static constexpr std::size_t kLinearEdgesUntabled = 32;
  double bin_deg_;
  std::size_t bins_;
  std::vector<double> cos_edge_;
  bool non_increasing_ = false;
  std::vector<std::uint32_t> first_, last_;
};

// Counts triangles into the slope bins, with their areas.
class SlopeBinner {
 public:
  explicit SlopeBinner(const SlopeBins& bins) : bins_(&bins) {
    histogram_.bin_deg = bins.binDeg();
    histogram_.counts.assign(bins.bins(), 0);
    histogram_.area_fraction.assign(bins.bins(), 0.0);
    bin_area_m2_.assign(bins.bins(), 0.0);
  }

  [[gnu::always_inline]] void add(const TriangleGeometry& g) {
    const std::size_t bin = bins_->binOf(g.cos_slope);
    ++histogram_.counts[bin];
    bin_area_m2_[bin] += g.area_m2;
    total_area_m2_ += g.area_m2;
  }

  // Adds what `other` counted, as if its triangles had come after this
  // one's.
  void merge(const SlopeBinner& other) {
    for (std::size_t i = 0; i < bin_area_m2_.size(); ++i) {
      histogram_.counts[i] += other.histogram_.counts[i];
      bin_area_m2_[i] += other.bin_area_m2_[i];
    }
    total_area_m2_ += other.total_area_m2_;
  }

  SlopeHistogram finish() && {
    // A mesh of zero area has no area to share out: the fractions stay 0.
    if (total_area_m2_ > 0) {
      for (std::size_t i = 0; i < bin_area_m2_.size(); ++i) {
        histogram_.area_fraction[i] = bin_area_m2_[i] / total_area_m2_;
      }
    }
    return std::move(histogram_);
  }

 private:
  const SlopeBins* bins_;
  SlopeHistogram histogram_;
  std::vector<double> bin_area_m2_;
  double total_area_m2_ = 0;
};

// The histogram of a big mesh in chunks of triangles, binned on whichever
// thread takes a chunk and merged in chunk order, so the sums are the same
// for any thread count.
class ChunkedHistogram {
 public:
  ChunkedHistogram(const Mesh& mesh, const WorldZ& world_z, const SlopeBins& bins)
      : mesh_(&mesh),
        world_z_(world_z),
        bins_(&bins),
        chunks_(chunkCount(mesh.triangles.size(), kChunk), SlopeBinner(bins)) {}

  std::size_t chunks() const { return chunks_.size(); }

  void bin(std::size_t c) {
    const std::size_t end = std::min(mesh_->triangles.size(), (c + 1) * kChunk);
    for (std::size_t k = c * kChunk; k < end; ++k) {
      const Triangle& t = mesh_->triangles[k];
      chunks_[c].add(triangleGeometry(vertexAt(*mesh_, t[0]), vertexAt(*mesh_, t[1]),
                                      vertexAt(*mesh_, t[2]), world_z_));
    }
  }

  SlopeHistogram finish() && {
    SlopeBinner binner(*bins_);
    for (const auto& chunk : chunks_) binner.merge(chunk);
    return std::move(binner).finish();
  }

 private:
  static constexpr std::size_t kChunk = 1 << 14;
  const Mesh* mesh_;
  WorldZ world_z_;
  const SlopeBins* bins_;
  std::vector<SlopeBinner> chunks_;
};

// Total length of the edges used by exactly one triangle. Hash-free and
// linear for bounded vertex degree: each undirected edge is filed under its
// lower vertex (a counting sort into a CSR table), then each vertex's short
// list of upper vertices is sorted and runs of length one are boundary edges.
// Self-loops (a triangle naming a vertex twice) have no length and are skipped.
double boundaryLength(const Mesh& mesh) {
  const std::size_t n = mesh.vertices_s.size();
  std::vector<std::uint32_t> start(n + 1, 0);
  for (const Triangle& t : mesh.triangles) {
    for (int e = 0; e < 3; ++e) {
      const std::uint32_t u = t[e], v = t[(e + 1) % 3];
      assert(u < n && v < n && "triangle index out of range");
      if (u != v) ++start[std::min(u, v) + 1];
    }
  }
  for (std::size_t i = 0; i < n; ++i) start[i + 1] += start[i];
  std::vector<std::uint32_t> upper(start[n]);
  std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
  for (const Triangle& t : mesh.triangles) {
    for (int e = 0; e < 3; ++e) {
      const std::uint32_t u = t[e], v = t[(e + 1) % 3];
      if (u != v) upper[fill[std::min(u, v)]++] = std::max(u, v);
    }
  }
  double length_m = 0;
  for (std::size_t lo = 0; lo < n; ++lo) {
    const auto first = upper.begin() + start[lo], last = upper.begin() + start[lo + 1];
    std::sort(first, last);
    for (auto it = first; it != last;) {
      auto run_end = it + 1;
      while (run_end != last && *run_end == *it) ++run_end;
      if (run_end - it == 1) {
        length_m += norm(vertexAt(mesh, *it) - vertexAt(mesh, static_cast<std::uint32_t>(lo)));
      }
      it = run_end;
    }
  }
  return length_m;
}

// Depth of field: the largest sensor-to-point distance once the `drop`
// farthest points are set aside; 0 when no point remains. The sensor is the
// origin of S and T_WS is rigid, so distances in S are the distances in W.
double effectiveRange(const Mesh& full_mesh, std::size_t drop) {
  const std::size_t n = full_mesh.vertices_s.size();
  if (drop >= n) return 0.0;
  // The drop + 1 largest squared ranges in a min-heap: its top is the
  // answer. One pass with no copy of the ranges; a point costs a comparison
  // with the top, and a heap step (log of drop) only when it beats it.
  const auto rangeSq = [&](std::size_t i) {
    return full_mesh.vertices_s[i].cast<double>().squaredNorm();
  };
  std::vector<double> largest;
  largest.reserve(drop + 1);
  const auto greater = std::greater<double>();
  for (std::size_t i = 0; i < n; ++i) {
    const double r2 = rangeSq(i);
    if (largest.size() <= drop) {
      largest.push_back(r2);
      std::push_heap(largest.begin(), largest.end(), greater);
    } else if (r2 > largest.front()) {
      std::pop_heap(largest.begin(), largest.end(), greater);
      largest.back() = r2;
      std::push_heap(largest.begin(), largest.end(), greater);
    }
  }
  return std::sqrt(largest.front());
}

}  // namespace

namespace {

// coverage_pct's scan lines (sectorCoveragePct), run as a sweep over the
// edges of the projection rather than its triangles. Along a line, the
// number of triangles over a point changes only where the line crosses an
// edge, by the triangles that start there (on its +u side) less the ones
// that end there; the union is where that count is positive. An edge shared
// by a triangle on each side changes nothing, and in a mesh seen from above
// nearly every edge is one, so only the others are cut: the outer boundary,
// holes and shadows, folds and overhangs. A line then costs the edges it
// crosses of those, not every triangle under it (31 lines a triangle at 31k
// points). Lines cross an edge on [its lower end, its upper end) in v, so a
// line through a corner meets exactly two edges of each triangle it crosses.

// An edge of the projection whose triangles do not cancel, from its lower
// end (pu, pv) to its upper end (ru, rv), pv < rv.
struct CoverEdge {
  double pu, pv, ru, rv;
  int weight;  // triangles on its +u side less those on its -u side
};

// The mesh seen from above in the sector's frame: u along the sensor's
// heading on W's xy plane, v to its left, the sensor at the origin (the
// translation cancels).
struct SectorView {
  double half_rad = 0;  // half the opening
  bool full_disc = false;
  std::vector<CoverEdge> edges;  // by their lower vertex index
};

SectorView viewFromAbove(const Mesh& mesh_s, const Pose& T_WS, double hfov_deg) {
  SectorView view;
  view.half_rad = std::min(hfov_deg, 360.0) * std::numbers::pi / 360.0;
  view.full_disc = hfov_deg >= 360.0;
  const Eigen::Matrix3d R_WS = T_WS.rotation.normalized().toRotationMatrix();
  Eigen::Vector2d heading(R_WS(0, 0), R_WS(1, 0));
  heading = heading.norm() > 1e-9 ? heading.normalized() : Eigen::Vector2d(1, 0);
  const std::size_t n = mesh_s.vertices_s.size();
  std::vector<Eigen::Vector2d> q(n);
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3d d = R_WS * mesh_s.vertices_s[i].cast<double>();
    q[i] = {heading.x() * d.x() + heading.y() * d.y(), -heading.y() * d.x() + heading.x() * d.y()};
  }
  // Each triangle's edges with the side it lies on, filed under the edge's
  // lower vertex index (a counting sort, as boundaryLength does; room for
  // every edge, filled with the ones that count), so the weights of an
  // edge's triangles meet. Triangles with no projected area cover nothing;
  // level edges cross no line.
  struct Side {
    std::uint32_t upper;
    int weight;
  };
  std::vector<std::uint32_t> start(n + 1, 0);
  for (const Triangle& tri : mesh_s.triangles) {
    assert(tri[0] < n && tri[1] < n && tri[2] < n && "triangle index out of range");
    for (int e = 0; e < 3; ++e) ++start[std::min(tri[e], tri[(e + 1) % 3]) + 1];
  }
  for (std::size_t i = 0; i < n; ++i) start[i + 1] += start[i];
  std::vector<Side> sides(start[n]);
  std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
  for (const Triangle& tri : mesh_s.triangles) {
    const Eigen::Vector2d &a = q[tri[0]], &b = q[tri[1]], &c = q[tri[2]];
    const double twice = (b - a).x() * (c - a).y() - (c - a).x() * (b - a).y();
    if (!(std::abs(twice) > 0)) continue;
    for (int e = 0; e < 3; ++e) {
      const std::uint32_t x = tri[e], y = tri[(e + 1) % 3];
      if (!(q[x].y() != q[y].y())) continue;
      // Counter-clockwise, the triangle is on the left of x -> y: on the -u
      // side when that edge goes up in v.
      const int weight = (twice > 0) == (q[y].y() > q[x].y()) ? -1 : 1;
      sides[fill[std::min(x, y)]++] = {std::max(x, y), weight};
    }
  }
  for (std::size_t lower = 0; lower < n; ++lower) {
    // A vertex's few edges, sorted by their upper vertex (insertion sort).
    Side* const first = sides.data() + start[lower];
    Side* const last = sides.data() + fill[lower];
    for (Side* it = first + 1; it < last; ++it) {
      const Side moving = *it;
      Side* to = it;
      for (; to > first && moving.upper < to[-1].upper; --to) *to = to[-1];
      *to = moving;
    }
    for (Side* it = first; it != last;) {
      int weight = 0;
      Side* run_end = it;
      for (; run_end != last && run_end->upper == it->upper; ++run_end) weight += run_end->weight;
      if (weight != 0) {
        const Eigen::Vector2d *p = &q[lower], *r = &q[it->upper];
        if (p->y() > r->y()) std::swap(p, r);
        view.edges.push_back({p->x(), p->y(), r->x(), r->y(), weight});
      }
      it = run_end;
    }
  }
  return view;
}

// An edge's cut by a line, with the last line it crosses.
struct Cut {
  double u;
  int weight;
  int last;
  std::uint32_t edge;
};

// Whether a comes first along a line: by u, and where u ties, the triangles
// that start there before the ones that end, so ground covered on both sides
// of the point stays one run.
[[gnu::always_inline]] inline bool cutBefore(const Cut& a, const Cut& b) {
  return a.u < b.u || (a.u == b.u && a.weight > b.weight);
}

// The scan lines across one sector of radius range_m (> 0, finite).
class SectorLines {
 public:
  SectorLines(const SectorView& view, double range_m) : view_(&view), range_m_(range_m) {
    // Lines v = v_k across the sector's extent in v, one through each strip's
    // middle.
    v_max_ = view.half_rad >= std::numbers::pi / 2 ? range_m : range_m * std::sin(view.half_rad);
    dv_ = 2 * v_max_ / kCoverageLines;
    cot_half_ = view.full_disc ? 0.0 : std::cos(view.half_rad) / std::sin(view.half_rad);
    // The edges by the first line they cross (a counting sort), with the
    // last.
    const std::size_t n = view.edges.size();
    std::vector<int> first(n, -1);
    last_.assign(n, -1);
    start_.assign(kCoverageLines + 1, 0);
    for (std::size_t i = 0; i < n; ++i) {
      const CoverEdge& e = view.edges[i];
      if (!std::isfinite(e.pv) || !std::isfinite(e.rv)) continue;
      const int f = firstLineAtOrAbove(e.pv), l = firstLineAtOrAbove(e.rv) - 1;
      if (f > l) continue;
      first[i] = f;
      last_[i] = l;
      ++start_[static_cast<std::size_t>(f) + 1];
    }
    for (int k = 0; k < kCoverageLines; ++k) start_[k + 1] += start_[k];
    by_first_.resize(start_[kCoverageLines]);
    std::vector<std::uint32_t> fill(start_.begin(), start_.end() - 1);
    for (std::size_t i = 0; i < n; ++i) {
      if (first[i] >= 0) by_first_[fill[first[i]]++] = static_cast<std::uint32_t>(i);
    }
  }

  double lineV(int k) const { return -v_max_ + (k + 0.5) * dv_; }

  // The sector's chord on line k: [lo, hi] in u, empty when lo > hi.
  void chord(double v, double& lo, double& hi) const {
    const double w = std::sqrt(std::max(0.0, range_m_ * range_m_ - v * v));
    lo = view_->full_disc ? -w : std::max(-w, std::abs(v) * cot_half_);
    hi = w;
  }

  // The covered length of the lines, summed in line order then along each
  // line.
  double coveredLength() const {
    double covered = 0;
    std::vector<Cut> active;
    std::vector<Cut> entering, merged;
    bool sorted = false;  // whether active is in the previous line's order
    for (int k = 0; k < kCoverageLines; ++k) {
      const double v = lineV(k);
      // Drops the edges past their last line, cuts the others and restores
      // the order along the line with an insertion sort (a line's order is
      // nearly the last one's), in one pass: the shifts only overwrite
      // entries already read.
      std::size_t kept = 0;
      for (std::size_t i = 0; i < active.size(); ++i) {
        Cut c = active[i];
        if (c.last < k) continue;
        c.u = cutAt(view_->edges[c.edge], v);
        std::size_t j = kept++;
        for (; sorted && j > 0 && cutBefore(c, active[j - 1]); --j) active[j] = active[j - 1];
        active[j] = c;
      }
      active.resize(kept);
      if (!sorted) {
        std::sort(active.begin(), active.end(), cutBefore);
        sorted = true;
      }
      if (start_[k] < start_[k + 1]) {
        entering.clear();
        for (std::uint32_t j = start_[k]; j < start_[k + 1]; ++j) {
          const std::uint32_t i = by_first_[j];
          const CoverEdge& e = view_->edges[i];
          entering.push_back({cutAt(e, v), e.weight, last_[i], i});
        }
        std::sort(entering.begin(), entering.end(), cutBefore);
        merged.resize(active.size() + entering.size());
        std::merge(active.begin(), active.end(), entering.begin(), entering.end(), merged.begin(),
                   cutBefore);
        active.swap(merged);
      }
      double lo, hi;
      chord(v, lo, hi);
      if (!(lo < hi)) continue;
      // The union's runs, clipped to the chord: disjoint, so a chord covered
      // whole counts hi - lo exactly.
      int count = 0;
      double start = 0;
      for (const Cut& c : active) {
        const int before = count;
        count += c.weight;
        if (before <= 0 && count > 0) {
          start = c.u;
        } else if (before > 0 && count <= 0) {
          const double u0 = std::max(start, lo), u1 = std::min(c.u, hi);
          if (u0 < u1) covered += u1 - u0;
        }
      }
    }
    return covered;
  }

 private:
  static double cutAt(const CoverEdge& e, double v) {
    return e.pu + (v - e.pv) / (e.rv - e.pv) * (e.ru - e.pu);
  }

  // The first line k with lineV(k) >= v, kCoverageLines if none: the
  // rounded estimate, then moved to where lineV itself says.
  int firstLineAtOrAbove(double v) const {
    const double estimate = std::ceil((v + v_max_) / dv_ - 0.5);
    int k = static_cast<int>(std::clamp(estimate, 0.0, static_cast<double>(kCoverageLines)));
    while (k > 0 && lineV(k - 1) >= v) --k;
    while (k < kCoverageLines && lineV(k) < v) ++k;
    return k;
  }

  const SectorView* view_;
  double range_m_;
  double v_max_, dv_, cot_half_;
  std::vector<int> last_;                // per edge: its last line, -1 for none
  std::vector<std::uint32_t> start_;     // by_first_[start_[k], start_[k + 1]) start at line k
  std::vector<std::uint32_t> by_first_;  // edges by their first line
};

double coveragePct(const SectorView& view, double range_m) {
  if (!(range_m > 0) || !std::isfinite(range_m)) return 0.0;
  const SectorLines lines(view, range_m);
  double sector = 0;
  for (int k = 0; k < kCoverageLines; ++k) {
    double lo, hi;
    lines.chord(lines.lineV(k), lo, hi);
    if (lo < hi) sector += hi - lo;
  }
  // The same spacing for both, so it cancels; covered <= sector line by line.
  return sector > 0 ? lines.coveredLength() / sector * 100.0 : 0.0;
}

}  // namespace

double sectorCoveragePct(const Mesh& mesh_s, const Pose& T_WS, double hfov_deg, double range_m) {
  if (!(range_m > 0) || !(hfov_deg > 0) || !std::isfinite(range_m) || mesh_s.triangles.empty())
    return 0.0;
  return coveragePct(viewFromAbove(mesh_s, T_WS, hfov_deg), range_m);
}

Status validateStatisticsParams(const StatisticsParams& params, const std::string& where) {
  const double bin = params.slope_bin_deg;
  if (!std::isfinite(bin) || bin < 90.0 / kMaxBins || bin > 90.0) {
    return Error::invalid(where + ".slope_bin_deg", "must be within [0.01, 90] degrees");
  }
  const double bins = std::round(90.0 / bin);
  if (std::abs(bins * bin - 90.0) > 1e-9 * 90.0) {
    char shown[32];
    std::snprintf(shown, sizeof(shown), "%.10g", bin);
    return Error::invalid(
        where + ".slope_bin_deg",
        std::string("must divide 90 degrees into whole bins (") + shown + " does not)");
  }
  return {};
}

namespace {

// Everything but the full-resolution histogram, from the final mesh, with
// the effective range given.
ScanStatistics finalMeshStatistics(const Mesh& final_mesh, const Pose& T_WS,
                                   const SensorInfo& sensor, const StatisticsParams& params,
                                   double effective_range_m) {
  assert(validateStatisticsParams(params).ok());
  const Eigen::Matrix3d R_WS = T_WS.rotation.normalized().toRotationMatrix();
  const WorldZ world_z(R_WS);
  ScanStatistics s;

  const SlopeBins bins(params.slope_bin_deg);
  SlopeBinner binner(bins);
  WeightedMoments by_count, by_area;
  for (const Triangle& t : final_mesh.triangles) {
    const TriangleGeometry g =
        triangleGeometry(vertexAt(final_mesh, t[0]), vertexAt(final_mesh, t[1]),
                         vertexAt(final_mesh, t[2]), world_z);
    s.total_area_m2 += g.area_m2;
    s.projected_area_m2 += g.projected_area_m2;
    // A degenerate triangle still counts as a triangle (the paper's
    // count-weighted statistics and the histogram counts sum to the triangle
    // count), at the least slope its line allows; it has no area, hence no
    // weight in the area-weighted statistics or the area fractions.
    const double slope_deg = slopeDeg(g);
    by_count.add(slope_deg, 1.0);
    if (!g.degenerate) by_area.add(slope_deg, g.area_m2);
    binner.add(g);
  }
  s.slope_histogram = std::move(binner).finish();
  s.mean_slope_deg = by_count.mean();
  s.slope_std_deg = by_count.stddev();
  s.mean_slope_area_deg = by_area.mean();
  s.slope_std_area_deg = by_area.stddev();

  s.perimeter_m = boundaryLength(final_mesh);

  if (!final_mesh.vertices_s.empty()) {
    // Only z in W is needed: z_w = row 2 of R_WS . p_s + t_z.
    double z_min = std::numeric_limits<double>::infinity(), z_max = -z_min;
    for (const auto& p : final_mesh.vertices_s) {
      const double z_w = R_WS.row(2).dot(p.cast<double>()) + T_WS.translation_m.z();
      z_min = std::min(z_min, z_w);
      z_max = std::max(z_max, z_w);
    }
    const double ground_z_w = T_WS.translation_m.z() - sensor.mast_height_m;
    s.max_elevation_m = z_max - ground_z_w;
    s.relief_m = z_max - z_min;
  }

  s.effective_range_m = effective_range_m;
  // sectorCoveragePct at both radii, the projection made once.
  if (sensor.hfov_deg > 0 && !final_mesh.triangles.empty()) {
    const SectorView view = viewFromAbove(final_mesh, T_WS, sensor.hfov_deg);
    s.coverage_pct = coveragePct(view, s.effective_range_m);
    s.coverage_max_range_pct = coveragePct(view, sensor.max_range_m);
  }
  return s;
}

}  // namespace

ScanStatistics computeStatistics(const Mesh& final_mesh, const Mesh& full_mesh, const Pose& T_WS,
                                 const SensorInfo& sensor, const StatisticsParams& params,
                                 unsigned threads) {
  const double effective_range_m = effectiveRange(full_mesh, params.effective_range_drop);
  const WorldZ world_z(T_WS.rotation.normalized().toRotationMatrix());
  const SlopeBins bins(params.slope_bin_deg);
  ChunkedHistogram full(full_mesh, world_z, bins);
  // The final mesh's statistics are one more item beside the full-resolution
  // histogram's chunks, the first handed out, so on more than one thread
  // they run while the others bin rather than before them.
  ScanStatistics s;
  forEachIndex(full.chunks() + 1, std::clamp(threads, 1u, 256u), [&](std::size_t i) {
    if (i == 0) {
      s = finalMeshStatistics(final_mesh, T_WS, sensor, params, effective_range_m);
    } else {
      full.bin(i - 1);
    }
  });
  s.slope_histogram_full = std::move(full).finish();
  return s;
}

ScanStatistics storedMeshStatistics(const Mesh& stored_mesh_s, const Pose& T_WS,
                                    const SensorInfo& sensor, const StatisticsParams& params,
                                    double effective_range_m,
                                    const SlopeHistogram& slope_histogram_full) {
  ScanStatistics s = finalMeshStatistics(stored_mesh_s, T_WS, sensor, params, effective_range_m);
  s.slope_histogram_full = slope_histogram_full;
  return s;
}

}  // namespace ta::meshing
