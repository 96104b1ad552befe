// The Delaunay triangulation in angular space (triangulateAngular,
// triangulate_steps.hpp): the sites made, then triangulated in parts when
// the scan is large and there are threads, else (or when the parts fall
// back) in one part here.

#include "triangulate_delaunay.hpp"

#include <cstddef>
#include <cstdint>
#include <vector>

#include "triangulate_parts.hpp"
#include "triangulate_seam.hpp"

namespace ta::meshing::detail {
namespace {

// Inserts the sites into `dt` in insertionOrder, each vertex's info its
// point index (kCopyBit set for a seam copy): what CGAL's range-of-pairs
// insert does (spatial sort, then insertion with the last vertex as hint),
// with a faster sort and without its copies of the points and infos.
void insertSites(const SiteSet& set, Delaunay& dt) {
  const std::vector<Point2>& sites = set.sites;
  const std::vector<std::uint32_t>& copy_of = set.copy_of;
  const std::size_t n = set.n;
  const std::vector<std::uint32_t> order = insertionOrder(sites);
  Delaunay::Face_handle hint;
  for (const std::uint32_t i : order) {
    const Delaunay::Vertex_handle v = dt.insert(sites[i], hint);
    v->info() = i < n ? i : (copy_of[i - n] | kCopyBit);
    hint = v->face();
  }
}

// The face walk: the triangles of dt's finite faces (of n points) into
// `triangles`, those across the seam of a 360 deg scan as the window w
// keeps them; kDuplicates at the first edge shorter than short_edge_rad.
// The nearest neighbour of every point is one of its Delaunay neighbours,
// so any pair closer than the tolerance shows up as a short edge.
Outcome walkFaces(const Delaunay& dt, const SeamWindow& w, double short_edge_rad, std::size_t n,
                  std::vector<Triangle>& triangles) {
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

// The whole triangulation in one part. Takes the sites (freed early).
Outcome triangulateOnePart(SiteSet& set, const SeamWindow& w, double short_edge_rad,
                           std::vector<Triangle>& triangles) {
  Delaunay dt;
  insertSites(set, dt);
  // CGAL merges exactly equal points into one vertex.
  if (dt.number_of_vertices() != set.sites.size()) return Outcome::kDuplicates;
  std::vector<Point2>().swap(set.sites);  // the triangulation holds its own copy
  std::vector<std::uint32_t>().swap(set.copy_of);
  if (dt.dimension() < 2) return Outcome::kCollinear;
  return walkFaces(dt, w, short_edge_rad, set.n, triangles);
}

}  // namespace

Outcome triangulateAngular(const AngularPoints& pts, const AngularOptions& options,
                           AngularTriangles& out) {
  const SeamWindow w = seamWindow(options.full_circle);
  SiteSet set = makeSites(pts, w);
  // One thread gains nothing from parts (the result is the same).
  std::size_t& parts = out.parts;
  parts = options.force_parts > 0 ? options.force_parts
          : options.threads > 1   ? partCount(set.sites.size())
                                  : 1;
  if (parts > 1) {
    const PartsOptions parts_options{options.short_edge_rad, parts, options.threads};
    const Outcome o = triangulateInParts(set, w, parts_options, out.pieces);
    if (o != Outcome::kFallback) return o;
    parts = 1;
  }
  out.pieces.resize(1);
  return triangulateOnePart(set, w, options.short_edge_rad, out.pieces[0]);
}

}  // namespace ta::meshing::detail
