#include "ta/meshing/triangulate.hpp"

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <limits>
#include <new>
#include <numbers>
#include <string>
#include <utility>
#include <vector>

#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_data_structure_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <Eigen/Geometry>

namespace ta {
namespace {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using VertexBase = CGAL::Triangulation_vertex_base_with_info_2<std::uint32_t, Kernel>;
using Tds = CGAL::Triangulation_data_structure_2<VertexBase>;
using Delaunay = CGAL::Delaunay_triangulation_2<Kernel, Tds>;
using Point2 = Kernel::Point_2;

constexpr double kPi = std::numbers::pi;
constexpr double kZeroRangeM = 1e-3;
constexpr double kFullCircleGapRad = 30.0 * kPi / 180.0;
// Azimuth bins for the largest-gap search; with a min and max per bin the
// search is exact, the bins only make it linear time.
constexpr int kGapBins = 720;

// Azimuths are rounded to multiples of 2^-40 rad (1e-12 rad, far below the
// float resolution of the input points). On that grid, adding the period is
// exact, so the copies made for a 360 deg scan are exact translates of their
// originals and CGAL's exact predicates decide the same way on both sides of
// the seam. That includes the degenerate cases a raster is full of (every
// grid cell is cocircular): CGAL breaks those ties by a symbolic
// perturbation in lexicographic order, which a translation keeps, so the
// triangulation does not depend on insertion order.
constexpr double kAzimuthQuantum = 0x1p-40;
// Width of the azimuth band copied across the seam of a 360 deg scan. A
// triangle near the seam is kept only if its circumdisk lies inside the
// copied range, so triangles with circumradius below half of this always
// survive; larger ones there (sky, big shadows) are ones the shadow filter
// removes anyway.
constexpr double kSeamBandRad = 10.0 * kPi / 180.0;
// Slack on the circumdisk test, far above its rounding error.
constexpr double kSeamDiskSlackRad = 1e-6;
// The lower bound keeps mergeDuplicates' cell indices within 32 bits.
constexpr double kMinDuplicateAngleRad = 1e-8;
constexpr double kMaxDuplicateAngleRad = 1e-2;
// det of a triangle's unit directions below which it is taken as flat as
// seen from the sensor (1e-12 sr, far below any real raster cell and far
// above the rounding of the determinant).
constexpr double kMinSolidAngle = 1e-12;
// Marks a seam copy in the vertex info; the rest is the point's index.
constexpr std::uint32_t kCopyBit = 1u << 31;

// The usable points in input order, in angular space. Azimuths lie in
// [-pi, pi), rotated (unless the scan is a full circle) so the largest
// azimuth gap straddles +-pi.
struct AngularPoints {
  std::vector<std::uint32_t> source;  // index into the input cloud
  std::vector<double> azimuth_rad;
  std::vector<double> elevation_rad;

  std::size_t size() const { return source.size(); }
};

struct Gap {
  double width_rad = 0;
  double center_rad = 0;  // azimuth of the gap's middle
  bool straddles_seam = true;
};

Gap largestAzimuthGap(const std::vector<double>& azimuth_rad) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::vector<double> lo(kGapBins, kInf), hi(kGapBins, -kInf);
  for (const double a : azimuth_rad) {
    const int b = std::clamp(static_cast<int>((a + kPi) * (kGapBins / (2 * kPi))), 0, kGapBins - 1);
    lo[b] = std::min(lo[b], a);
    hi[b] = std::max(hi[b], a);
  }
  Gap best;
  int first = -1, prev = -1;
  for (int b = 0; b < kGapBins; ++b) {
    if (lo[b] == kInf) continue;
    if (first < 0) first = b;
    if (prev >= 0 && lo[b] - hi[prev] > best.width_rad) {
      best = {lo[b] - hi[prev], 0.5 * (lo[b] + hi[prev]), false};
    }
    prev = b;
  }
  if (first >= 0) {
    const double wrap = lo[first] + 2 * kPi - hi[prev];
    if (wrap >= best.width_rad) best = {wrap, 0, true};
  }
  return best;
}

// Whether every point lies within tol_rad of one line in angular space. The
// line runs from the first point to the point farthest from it; its distance
// to the rest is within a factor 2 of the set's true width, plenty for a
// test against a tolerance this small.
bool nearlyCollinear(const AngularPoints& pts, double tol_rad) {
  const double x0 = pts.azimuth_rad[0], y0 = pts.elevation_rad[0];
  std::size_t far = 0;
  double far2 = 0;
  for (std::size_t i = 1; i < pts.size(); ++i) {
    const double dx = pts.azimuth_rad[i] - x0, dy = pts.elevation_rad[i] - y0;
    const double d2 = dx * dx + dy * dy;
    if (d2 > far2) {
      far2 = d2;
      far = i;
    }
  }
  if (far2 <= tol_rad * tol_rad) return true;
  const double ux = pts.azimuth_rad[far] - x0, uy = pts.elevation_rad[far] - y0;
  const double len = std::sqrt(far2);
  for (std::size_t i = 1; i < pts.size(); ++i) {
    const double dx = pts.azimuth_rad[i] - x0, dy = pts.elevation_rad[i] - y0;
    if (std::abs(ux * dy - uy * dx) > tol_rad * len) return false;
  }
  return true;
}

// Removes every point closer than tol_rad (in angular space, across +-pi
// too) to an earlier kept point; returns how many were removed. Runs only
// when the triangulation showed that duplicates exist: it sorts.
std::size_t mergeDuplicates(AngularPoints& pts, double tol_rad) {
  const std::size_t n = pts.size();
  auto cellOf = [tol_rad](double v) { return static_cast<std::int64_t>(std::floor(v / tol_rad)); };
  auto keyOf = [](std::int64_t cx, std::int64_t cy) {
    return (static_cast<std::uint64_t>(cx) << 32) ^ (static_cast<std::uint64_t>(cy) & 0xFFFFFFFFu);
  };
  std::vector<std::pair<std::uint64_t, std::uint32_t>> cells(n);
  for (std::size_t i = 0; i < n; ++i) {
    cells[i] = {keyOf(cellOf(pts.azimuth_rad[i]), cellOf(pts.elevation_rad[i])), static_cast<std::uint32_t>(i)};
  }
  std::sort(cells.begin(), cells.end());
  std::vector<char> kept(n, 0);
  const double tol2 = tol_rad * tol_rad;
  for (std::size_t i = 0; i < n; ++i) {
    const double el = pts.elevation_rad[i];
    bool duplicate = false;
    for (const double wrap : {0.0, 2 * kPi, -2 * kPi}) {
      const double az = pts.azimuth_rad[i] + wrap;
      if (wrap != 0 && (az - tol_rad > kPi || az + tol_rad < -kPi)) continue;
      const std::int64_t cx = cellOf(az), cy = cellOf(el);
      for (std::int64_t dx = -1; dx <= 1 && !duplicate; ++dx) {
        for (std::int64_t dy = -1; dy <= 1 && !duplicate; ++dy) {
          const std::uint64_t key = keyOf(cx + dx, cy + dy);
          auto it = std::lower_bound(cells.begin(), cells.end(), std::make_pair(key, std::uint32_t{0}));
          for (; it != cells.end() && it->first == key; ++it) {
            const std::uint32_t j = it->second;
            if (!kept[j]) continue;  // only earlier points are kept so far
            const double ex = pts.azimuth_rad[j] - az, ey = pts.elevation_rad[j] - el;
            if (ex * ex + ey * ey < tol2) {
              duplicate = true;
              break;
            }
          }
        }
      }
      if (duplicate) break;
    }
    kept[i] = duplicate ? 0 : 1;
  }
  std::size_t out = 0;
  for (std::size_t i = 0; i < n; ++i) {
    if (!kept[i]) continue;
    pts.source[out] = pts.source[i];
    pts.azimuth_rad[out] = pts.azimuth_rad[i];
    pts.elevation_rad[out] = pts.elevation_rad[i];
    ++out;
  }
  pts.source.resize(out);
  pts.azimuth_rad.resize(out);
  pts.elevation_rad.resize(out);
  return n - out;
}

// Spreads the 16 bits of x to the even bits of the result.
std::uint32_t spreadBits(std::uint32_t x) {
  x = (x | (x << 8)) & 0x00FF00FFu;
  x = (x | (x << 4)) & 0x0F0F0F0Fu;
  x = (x | (x << 2)) & 0x33333333u;
  x = (x | (x << 1)) & 0x55555555u;
  return x;
}

// Sorts keys[begin, end) (Morton code in the high 32 bits, site index in
// the low ones) by the code, stably.
void sortByCode(std::vector<std::uint64_t>& keys, std::size_t begin, std::size_t end,
                std::vector<std::uint64_t>& scratch, std::vector<std::uint32_t>& counts) {
  if (end - begin < 4096) {
    std::sort(keys.begin() + static_cast<std::ptrdiff_t>(begin), keys.begin() + static_cast<std::ptrdiff_t>(end));
    return;
  }
  std::uint64_t* data = keys.data() + begin;
  const std::size_t n = end - begin;
  scratch.resize(n);
  for (const int shift : {32, 48}) {  // two LSD radix passes of 16 bits
    std::fill(counts.begin(), counts.end(), 0u);
    for (std::size_t i = 0; i < n; ++i) ++counts[(data[i] >> shift) & 0xFFFFu];
    std::uint32_t sum = 0;
    for (auto& c : counts) sum += std::exchange(c, sum);
    for (std::size_t i = 0; i < n; ++i) scratch[counts[(data[i] >> shift) & 0xFFFFu]++] = data[i];
    std::copy(scratch.begin(), scratch.end(), data);
  }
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
  const auto code = [&](const Point2& p) {
    const auto qx = static_cast<std::uint32_t>(std::min(65535.0, (p.x() - x0) * scale));
    const auto qy = static_cast<std::uint32_t>(std::min(65535.0, (p.y() - y0) * scale));
    return static_cast<std::uint64_t>(spreadBits(qx) | (spreadBits(qy) << 1)) << 32;
  };
  std::vector<std::uint64_t> keys(n), scratch;
  std::vector<std::uint32_t> counts(1u << 16);
  const auto sortRound = [&](std::size_t begin, std::size_t end) {
    for (std::size_t i = begin; i < end; ++i) keys[i] = code(sites[order[i]]) | order[i];
    sortByCode(keys, begin, end, scratch, counts);
    for (std::size_t i = begin; i < end; ++i) order[i] = static_cast<std::uint32_t>(keys[i]);
  };
  std::size_t end = n;
  for (; end > 64; end /= 4) sortRound(end / 4, end);
  sortRound(0, end);
  return order;
}

// Puts the triangles in a canonical order: each rotated (winding kept) to
// start at its lowest vertex index, then sorted by that vertex (a counting
// sort) and, among those, by the second. In a mesh where each directed edge
// has one triangle the pair is a key, so the order depends on the set of
// triangles alone, not on how CGAL stored its faces (a memory order that
// follows the randomized insertion), and a triangulation built in parts
// gives the same list. In vertex (raster) order, every later stage's walk
// over the triangles also reads their vertices streaming through memory
// instead of at random.
void sortCanonically(std::vector<Triangle>& triangles, std::size_t vertex_count) {
  for (auto& t : triangles) {
    if (t[1] < t[0] && t[1] < t[2]) t = {t[1], t[2], t[0]};
    else if (t[2] < t[0] && t[2] < t[1]) t = {t[2], t[0], t[1]};
  }
  std::vector<std::uint32_t> start(vertex_count + 1, 0);
  for (const auto& t : triangles) ++start[t[0] + 1];
  for (std::size_t v = 0; v < vertex_count; ++v) start[v + 1] += start[v];
  std::vector<Triangle> sorted(triangles.size());
  {
    std::vector<std::uint32_t> fill(start.begin(), start.end() - 1);
    for (const auto& t : triangles) sorted[fill[t[0]]++] = t;
  }
  // A vertex starts a handful of triangles: insertion sort on the second.
  for (std::size_t v = 0; v < vertex_count; ++v) {
    const auto first = sorted.begin() + start[v], last = sorted.begin() + start[v + 1];
    for (auto it = first + (first != last); it < last; ++it) {
      const Triangle t = *it;
      auto hole = it;
      for (; hole > first && (hole - 1)->at(1) > t[1]; --hole) *hole = *(hole - 1);
      *hole = t;
    }
  }
  triangles = std::move(sorted);
}

enum class Outcome { kDone, kDuplicates, kCollinear };

// Delaunay-triangulates the points in angular space into `triangles`
// (indices into pts, CCW as seen from the sensor). kDuplicates: two points
// coincide, or lie closer than short_edge_rad (0: not checked); the caller
// merges them and calls again. May throw what CGAL throws.
Outcome triangulateAngular(const AngularPoints& pts, bool full_circle, double short_edge_rad,
                           std::vector<Triangle>& triangles) {
  const std::size_t n = pts.size();
  const double period = std::round(2 * kPi / kAzimuthQuantum) * kAzimuthQuantum;
  const double half = 0.5 * period;

  // One point per site and, for the seam copies, which point they copy. The
  // vertex info is the point's index, with kCopyBit on copies.
  std::vector<Point2> sites;
  std::vector<std::uint32_t> copy_of;
  sites.reserve(full_circle ? n + n / 8 + 16 : n);
  for (std::size_t k = 0; k < n; ++k) {
    double az = std::round(pts.azimuth_rad[k] / kAzimuthQuantum) * kAzimuthQuantum;
    if (az >= half) az -= period;  // exact on the grid
    if (az < -half) az += period;
    sites.emplace_back(az, pts.elevation_rad[k]);
  }
  if (full_circle) {
    // Copy the points near the seam to the far side, so the triangles that
    // cross +-pi are built like any other.
    for (std::size_t k = 0; k < n; ++k) {
      const double az = sites[k].x(), el = sites[k].y();
      if (az < -half + kSeamBandRad) {
        sites.emplace_back(az + period, el);
        copy_of.push_back(static_cast<std::uint32_t>(k));
      }
      if (az >= half - kSeamBandRad) {
        sites.emplace_back(az - period, el);
        copy_of.push_back(static_cast<std::uint32_t>(k));
      }
    }
  }

  // What CGAL's range-of-pairs insert does (spatial sort, then insertion
  // with the last vertex as hint), with a faster sort and without its
  // copies of the points and infos.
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
  const double seam_lo = -half + kSeamBandRad, seam_hi = half - kSeamBandRad;
  const double disk_lo = -half - kSeamBandRad + kSeamDiskSlackRad;
  const double disk_hi = half + kSeamBandRad - kSeamDiskSlackRad;

  triangles.clear();
  triangles.reserve(2 * n + 16);
  for (auto f = dt.finite_faces_begin(); f != dt.finite_faces_end(); ++f) {
    const Point2& p0 = f->vertex(0)->point();
    const Point2& p1 = f->vertex(1)->point();
    const Point2& p2 = f->vertex(2)->point();
    if (CGAL::squared_distance(p0, p1) < short_edge2 || CGAL::squared_distance(p1, p2) < short_edge2 ||
        CGAL::squared_distance(p2, p0) < short_edge2) {
      triangles.clear();
      return Outcome::kDuplicates;
    }
    const std::uint32_t i0 = f->vertex(0)->info() & ~kCopyBit;
    const std::uint32_t i1 = f->vertex(1)->info() & ~kCopyBit;
    const std::uint32_t i2 = f->vertex(2)->info() & ~kCopyBit;
    if (full_circle) {
      // Every triangle of the periodic triangulation appears once per copy;
      // keep the one whose azimuth centroid lies in [-pi, pi). The sum is
      // exact on the azimuth grid, so a translate never lands on the same
      // side of the window edge as its original.
      const double x0 = p0.x(), x1 = p1.x(), x2 = p2.x();
      const double sum = x0 + x1 + x2;
      if (sum < -3 * half || sum >= 3 * half) continue;
      const double lo = std::min({x0, x1, x2}), hi = std::max({x0, x1, x2});
      if (lo < seam_lo || hi >= seam_hi) {
        // Near the seam, trust only triangles whose circumdisk lies inside
        // the copied range: no point outside it could have broken them, so
        // they are triangles of the periodic triangulation and both sides of
        // the seam agree on them.
        if (i0 == i1 || i1 == i2 || i2 == i0) continue;
        const double bx = x1 - x0, by = p1.y() - p0.y();
        const double cx = x2 - x0, cy = p2.y() - p0.y();
        const double d = 2 * (bx * cy - by * cx);
        const double b2 = bx * bx + by * by, c2 = cx * cx + cy * cy;
        const double ux = (cy * b2 - by * c2) / d, uy = (bx * c2 - cx * b2) / d;
        const double r = std::sqrt(ux * ux + uy * uy);
        if (!(x0 + ux - r >= disk_lo && x0 + ux + r <= disk_hi)) continue;
      }
    }
    // CGAL's faces are counter-clockwise in (azimuth, elevation); azimuth
    // grows to the left, so seen from the sensor that is clockwise: reverse
    // them (dropFlatTriangles checks the result).
    triangles.push_back({i0, i2, i1});
  }
  return Outcome::kDone;
}

// A straight line of (azimuth, elevation) is not a great circle, so a
// triangle that is nearly flat in angular space (the slivers the convex hull
// lays along a raster's border rows) can face the other way on the view
// sphere. It covers no solid angle and cannot be wound as mesh.hpp promises:
// leave it out. det[a, b, c] < 0 is that promise. Runs after
// sortCanonically, so the points are read in order.
void dropFlatTriangles(const std::vector<Eigen::Vector3f>& points_s, const std::vector<std::uint32_t>& source,
                       std::vector<Triangle>& triangles) {
  std::size_t kept = 0;
  for (const Triangle& t : triangles) {
    const Eigen::Vector3d a = points_s[source[t[0]]].cast<double>();
    const Eigen::Vector3d b = points_s[source[t[1]]].cast<double>();
    const Eigen::Vector3d c = points_s[source[t[2]]].cast<double>();
    const double det = a.dot(b.cross(c));
    const double scale = std::sqrt(a.squaredNorm() * b.squaredNorm() * c.squaredNorm());
    if (det < -kMinSolidAngle * scale) triangles[kept++] = t;
  }
  triangles.resize(kept);
}

std::string cropSummary(const TriangulationReport& r, double max_range_m) {
  char buf[256];
  std::snprintf(buf, sizeof(buf),
                "%zu of %zu input points usable (%zu non-finite, %zu at zero range, %zu beyond %g m, "
                "%zu merged as duplicates)",
                r.input_points - r.dropped_non_finite - r.dropped_zero_range - r.dropped_beyond_range -
                    r.merged_duplicates,
                r.input_points, r.dropped_non_finite, r.dropped_zero_range, r.dropped_beyond_range, max_range_m,
                r.merged_duplicates);
  return buf;
}

}  // namespace

Status validateCropParams(const CropParams& params, const std::string& where) {
  if (!std::isfinite(params.max_range_m) || params.max_range_m <= kZeroRangeM || params.max_range_m > 1e6) {
    return Error::invalid(where + ".max_range_m", "must be within (0.001, 1e6] m");
  }
  if (!std::isfinite(params.duplicate_angle_rad) || params.duplicate_angle_rad < kMinDuplicateAngleRad ||
      params.duplicate_angle_rad > kMaxDuplicateAngleRad) {
    return Error::invalid(where + ".duplicate_angle_rad", "must be within [1e-8, 0.01] rad");
  }
  return {};
}

Result<Triangulation> triangulateScan(const PointCloud& cloud, const CropParams& params) {
  TA_RETURN_IF_ERROR(validateCropParams(params));
  if (cloud.size() >= kCopyBit) {
    return Error::tooLarge("crop", "more than 2^31 - 1 points (" + std::to_string(cloud.size()) + ")");
  }
  Triangulation out;
  TriangulationReport& report = out.report;
  report.input_points = cloud.size();

  AngularPoints pts;
  pts.source.reserve(cloud.size());
  pts.azimuth_rad.reserve(cloud.size());
  pts.elevation_rad.reserve(cloud.size());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.points_s[i];
    if (!std::isfinite(p.x()) || !std::isfinite(p.y()) || !std::isfinite(p.z())) {
      ++report.dropped_non_finite;
      continue;
    }
    const double x = p.x(), y = p.y(), z = p.z();
    const double horizontal = std::sqrt(x * x + y * y);
    const double range = std::sqrt(x * x + y * y + z * z);
    if (range < kZeroRangeM) {
      ++report.dropped_zero_range;
      continue;
    }
    if (range > params.max_range_m) {
      ++report.dropped_beyond_range;
      continue;
    }
    pts.source.push_back(static_cast<std::uint32_t>(i));
    pts.azimuth_rad.push_back(std::atan2(y, x));
    pts.elevation_rad.push_back(std::atan2(z, horizontal));
  }
  const auto tooFew = [&]() {
    return Error::invalid("crop", "fewer than 3 usable points: " + cropSummary(report, params.max_range_m));
  };
  const auto collinear = [&]() {
    return Error::invalid("triangulate", "all " + std::to_string(pts.size()) +
                                             " usable points are collinear in angular space (azimuth, "
                                             "elevation): there is no surface to triangulate");
  };
  if (pts.size() < 3) return tooFew();

  const Gap gap = largestAzimuthGap(pts.azimuth_rad);
  report.full_circle = gap.width_rad < kFullCircleGapRad;
  if (!report.full_circle && !gap.straddles_seam) {
    // Put the largest gap on the seam, so a scan that looks backwards (its
    // azimuths straddling +-pi) is not cut in two. A full circle has its
    // seam handled wherever it lies.
    const double shift = gap.center_rad - kPi;
    for (double& a : pts.azimuth_rad) {
      a -= shift;
      if (a >= kPi) a -= 2 * kPi;
      if (a < -kPi) a += 2 * kPi;
    }
  } else {
    for (double& a : pts.azimuth_rad) {
      if (a >= kPi) a -= 2 * kPi;  // atan2 gives +pi; the seam convention is [-pi, pi)
    }
  }

  // Points spread less than the duplicate tolerance across a line are a
  // line: what they enclose is rounding, not a surface.
  const double collinear_tol = params.duplicate_angle_rad;
  if (nearlyCollinear(pts, collinear_tol)) {
    report.merged_duplicates += mergeDuplicates(pts, params.duplicate_angle_rad);
    if (pts.size() < 3) return tooFew();
    return collinear();
  }

  std::size_t usable = pts.size();
  try {
    std::vector<Triangle> triangles;
    // Most scans hold no duplicates: look for them in the triangulation, and
    // only when it shows some, merge (a sort) and triangulate again. The
    // margin covers the azimuth rounding, so no pair is missed.
    const double short_edge_rad = params.duplicate_angle_rad + 4 * kAzimuthQuantum;
    Outcome outcome = triangulateAngular(pts, report.full_circle, short_edge_rad, triangles);
    if (outcome == Outcome::kDuplicates) {
      report.merged_duplicates += mergeDuplicates(pts, params.duplicate_angle_rad);
      if (pts.size() < 3) return tooFew();
      if (nearlyCollinear(pts, collinear_tol)) return collinear();
      // Merged points lie at least the tolerance apart (a pair right at it
      // would trip the short-edge test), so only coincidence is checked.
      outcome = triangulateAngular(pts, report.full_circle, 0.0, triangles);
      usable = pts.size();
      if (outcome == Outcome::kDuplicates) {
        return Error::internal("triangulate", "coincident points survived duplicate merging");
      }
    }
    if (outcome == Outcome::kCollinear) return collinear();

    sortCanonically(triangles, pts.size());
    dropFlatTriangles(cloud.points_s, pts.source, triangles);
    out.mesh.vertices_s.resize(pts.size());
    for (std::size_t k = 0; k < pts.size(); ++k) out.mesh.vertices_s[k] = cloud.points_s[pts.source[k]];
    out.mesh.triangles = std::move(triangles);
    out.source_index = std::move(pts.source);
    {
      // A point can lose all its triangles (a flat sliver, or near the seam
      // of a 360 deg scan, see kSeamBandRad); such points are not vertices.
      std::vector<char> used(out.mesh.vertices_s.size(), 0);
      for (const auto& t : out.mesh.triangles) used[t[0]] = used[t[1]] = used[t[2]] = 1;
      if (std::find(used.begin(), used.end(), 0) != used.end()) {
        const std::vector<std::uint32_t> old = compactVertices(out.mesh);
        std::vector<std::uint32_t> source(old.size());
        for (std::size_t k = 0; k < old.size(); ++k) source[k] = out.source_index[old[k]];
        out.source_index = std::move(source);
      }
    }
  } catch (const std::bad_alloc&) {
    return Error::tooLarge("triangulate", "out of memory for " + std::to_string(pts.size()) + " points");
  } catch (const std::exception& e) {
    return Error::internal("triangulate", std::string("CGAL failed: ") + e.what());
  }
  report.vertices = out.mesh.vertices_s.size();
  report.triangles = out.mesh.triangles.size();
  if (report.triangles == 0) {
    return Error::invalid("triangulate",
                          "no triangle faces the sensor: the directions of the " + std::to_string(usable) +
                              " usable points lie in one plane through it (a great circle), or are too sparse");
  }
  return out;
}

}  // namespace ta
