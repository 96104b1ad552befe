#pragma once
// Private to the pipeline (meshing/pipeline/src): the sites the angular
// Delaunay triangulation inserts, as CGAL points, and their insertion order.
// Only CGAL's kernel, not its triangulation: the files that make or order
// sites (triangulate_seam, triangulate_order) need no more, and compile in a
// fraction of the time.

#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>

#include <cstddef>
#include <cstdint>
#include <vector>

#include "triangulate_steps.hpp"

namespace ta::meshing::detail {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
using Point2 = Kernel::Point_2;

// The sites to triangulate (makeSites, triangulate_seam.hpp): site k < n is
// angular point k, its azimuth on the kAzimuthQuantum grid; for a 360 deg
// scan, sites n + j are the seam copies, of point copy_of[j].
struct SiteSet {
  std::vector<Point2> sites;
  std::vector<std::uint32_t> copy_of;
  std::size_t n = 0;  // the angular points
};

// The order to insert the sites in: a biased randomized insertion order
// (BRIO: a shuffle, then rounds of a quarter of the remaining size, as
// CGAL's spatial_sort does), each round in Morton order on a 16-bit grid.
// CGAL's own sort (Hilbert order by median splits over 8-byte indices)
// takes a third of its insertion time on a 500k-point raster; this takes
// under a tenth, and the insertion is as fast. Delaunay with CGAL's symbolic
// perturbation does not depend on the order, so neither does the mesh.
// (triangulate_order.cpp)
std::vector<std::uint32_t> insertionOrder(const std::vector<Point2>& sites);

}  // namespace ta::meshing::detail
