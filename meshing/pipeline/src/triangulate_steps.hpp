#pragma once
// Private to the pipeline (meshing/pipeline/src): the steps triangulateScan (triangulate.cpp) runs
// in order, and the vocabulary they pass along. Crop the cloud into angular points
// (triangulate_crop.cpp), put the seam where the scan has its gap (triangulate_seam.cpp), merge
// duplicates (triangulate_duplicates.cpp), Delaunay-triangulate in angular space
// (triangulate_delaunay.cpp, in parts by triangulate_parts.cpp), put the triangles in canonical
// order (triangulate_canonical.cpp) and drop the flat ones (triangulate_flat.cpp). Nothing here
// needs CGAL; what does is in triangulate_delaunay.hpp. Not part of the module's interface.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <numbers>
#include <string>
#include <vector>

#include "ta/core/mesh.hpp"
#include "ta/core/scan.hpp"
#include "ta/meshing/triangulate.hpp"

namespace ta::meshing::detail {

inline constexpr double kPi = std::numbers::pi;
// Points closer to the sensor than this (m) have no direction: dropped.
inline constexpr double kZeroRangeM = 1e-3;
// Azimuths are rounded to multiples of 2^-40 rad (1e-12 rad, far below the
// float resolution of the input points). On that grid, adding the period is
// exact, so the copies made for a 360 deg scan are exact translates of their
// originals and CGAL's exact predicates decide the same way on both sides of
// the seam. That includes the degenerate cases a raster is full of (every
// grid cell is cocircular): CGAL breaks those ties by a symbolic
// perturbation in lexicographic order, which a translation keeps, so the
// triangulation does not depend on insertion order.
inline constexpr double kAzimuthQuantum = 0x1p-40;
// Marks a seam copy in the vertex info; the rest is the point's index.
inline constexpr std::uint32_t kCopyBit = 1u << 31;

// The usable points in input order, in angular space. Azimuths lie in
// [-pi, pi), rotated (unless the scan is a full circle) so the largest
// azimuth gap straddles +-pi.
struct AngularPoints {
  std::vector<std::uint32_t> source;  // index into the input cloud
  std::vector<double> azimuth_rad;
  std::vector<double> elevation_rad;

  std::size_t size() const { return source.size(); }
};

// How a triangulation attempt ended. kDuplicates: two points coincide or lie
// closer than the short-edge tolerance (merge them and try again);
// kCollinear: the sites span no plane; kFallback: the parts could not show
// they hold the whole triangulation (triangulate in one part).
enum class Outcome { kDone, kDuplicates, kCollinear, kFallback };

// The usable points of `cloud` in angular space (not yet rotated to the
// seam), in input order, cropped in chunks on up to `threads` threads for a
// large scan (the same points as one pass). The dropped ones are counted in
// `report`.
AngularPoints cropScan(const PointCloud& cloud, const CropParams& params, unsigned threads,
                       TriangulationReport& report);

// What the crop kept and dropped, in words, for the "too few points" error.
std::string cropSummary(const TriangulationReport& r, double max_range_m);

// Puts the seam (azimuth +-pi) where the scan has no points: rotates the
// azimuths so the largest gap straddles it, and wraps them into [-pi, pi).
// Returns whether the scan is a full circle (largest gap below 30 deg): then
// the azimuths are only wrapped, and the seam is handled wherever it lies
// (triangulate_seam.hpp).
bool placeSeam(std::vector<double>& azimuth_rad);

// Whether every point lies within tol_rad of one line in angular space. The
// line runs from the first point to the point farthest from it; its distance
// to the rest is within a factor 2 of the set's true width, plenty for a
// test against a tolerance this small.
bool nearlyCollinear(const AngularPoints& pts, double tol_rad);

// Removes every point closer than tol_rad (in angular space, across +-pi
// too) to an earlier kept point; returns how many were removed. Runs only
// when the triangulation showed that duplicates exist: it sorts.
std::size_t mergeDuplicates(AngularPoints& pts, double tol_rad);

// What triangulateAngular is asked for.
struct AngularOptions {
  bool full_circle = false;   // the scan is a 360 deg pan (placeSeam)
  double short_edge_rad = 0;  // a closer pair is a duplicate (0: only coincidence)
  unsigned threads = 1;
  std::size_t force_parts = 0;  // 0: as the scan's size chooses
};

// What triangulateAngular made: the triangles in pieces (one per part) and
// how many parts made them (1 if the parts fell back).
struct AngularTriangles {
  std::vector<std::vector<Triangle>> pieces;
  std::size_t parts = 1;
};

// Delaunay-triangulates the points in angular space into `out.pieces` (one
// per part, triangles as indices into pts, CCW as seen from the sensor;
// their order is set by sortCanonically), in parts on up to
// `options.threads` threads when the scan is large enough. kDuplicates: two
// points coincide, or lie closer than short_edge_rad; the caller merges them
// and calls again. May throw what CGAL throws.
Outcome triangulateAngular(const AngularPoints& pts, const AngularOptions& options,
                           AngularTriangles& out);

// Puts the triangles in a canonical order: each rotated (winding kept) to
// start at its lowest vertex index, then sorted by that vertex (a counting
// sort) and, among those, by the second. In a mesh where each directed edge
// has one triangle the pair is a key, so the order depends on the set of
// triangles alone, not on how CGAL stored its faces (a memory order that
// follows the randomized insertion), and a triangulation built in parts
// gives the same list. In vertex (raster) order, every later stage's walk
// over the triangles also reads their vertices streaming through memory
// instead of at random.
//
// The triangles come in pieces (the parts', or one): a counting sort with
// the counts per piece, so each piece scatters into its own slots on its
// own thread; then the insertion sorts by ranges of vertices. `out`
// receives the list; the pieces are emptied.
void sortCanonicallyParallel(std::vector<std::vector<Triangle>>& pieces, std::size_t vertex_count,
                             unsigned threads, std::vector<Triangle>& out);

// sortCanonicallyParallel for one list on this thread.
void sortCanonically(std::vector<Triangle>& triangles, std::size_t vertex_count);

// The vertices (vertices_s[k] = points_s[source[k]]) and their squared
// norms in double, in chunks on up to `threads` threads. The norms are
// computed once per vertex rather than once per corner (the same operations
// on the same values, so the same bits). `norm2` brings a buffer to reuse:
// one already in memory spares the page faults of a fresh one.
void gatherVertices(const std::vector<Eigen::Vector3f>& points_s,
                    const std::vector<std::uint32_t>& source, unsigned threads,
                    std::vector<Eigen::Vector3f>& vertices_s, std::vector<double>& norm2);

// A straight line of (azimuth, elevation) is not a great circle, so a
// triangle that is nearly flat in angular space (the slivers the convex hull
// lays along a raster's border rows) can face the other way on the view
// sphere. It covers no solid angle and cannot be wound as mesh.hpp promises:
// leave it out. det[a, b, c] < 0 is that promise. Runs after
// sortCanonically, so the vertices are read in order.
void dropFlatTriangles(const std::vector<Eigen::Vector3f>& vertices_s,
                       const std::vector<double>& norm2, std::vector<Triangle>& triangles);

// dropFlatTriangles on several threads: ranges of triangles tested apart,
// the kept ones written out in order.
void dropFlatTrianglesParallel(const std::vector<Eigen::Vector3f>& vertices_s,
                               const std::vector<double>& norm2, std::vector<Triangle>& triangles,
                               unsigned threads);

}  // namespace ta::meshing::detail
