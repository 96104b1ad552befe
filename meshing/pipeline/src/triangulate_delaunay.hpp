#pragma once
// Private to the pipeline (meshing/pipeline/src): CGAL's Delaunay triangulation of the sites in
// angular space, the vocabulary the files behind triangulateAngular share
// (triangulate_delaunay.cpp, _order, _seam, _parts, _certify). CGAL stays
// behind this header: triangulate_steps.hpp, which the pipeline sees, has
// none of it.

#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Exact_predicates_inexact_constructions_kernel.h>
#include <CGAL/Triangulation_data_structure_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <cstddef>
#include <cstdint>
#include <vector>

#include "triangulate_steps.hpp"

namespace ta::meshing::detail {

using Kernel = CGAL::Exact_predicates_inexact_constructions_kernel;
// A vertex's info is its site's point index, kCopyBit set for a seam copy
// (the parts store the site index instead, and translate).
using VertexBase = CGAL::Triangulation_vertex_base_with_info_2<std::uint32_t, Kernel>;
using Tds = CGAL::Triangulation_data_structure_2<VertexBase>;
using Delaunay = CGAL::Delaunay_triangulation_2<Kernel, Tds>;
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
