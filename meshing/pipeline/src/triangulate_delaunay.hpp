#pragma once
// Private to the pipeline (meshing/pipeline/src): CGAL's Delaunay
// triangulation of the sites in angular space, the vocabulary of the files
// that build and check it (triangulate_delaunay.cpp, _parts, _certify).
// CGAL stays behind this header and triangulate_sites.hpp:
// triangulate_steps.hpp, which the pipeline sees, has none of it.

#include <CGAL/Delaunay_triangulation_2.h>
#include <CGAL/Triangulation_data_structure_2.h>
#include <CGAL/Triangulation_vertex_base_with_info_2.h>

#include <cstddef>
#include <cstdint>
#include <vector>

#include "triangulate_sites.hpp"

namespace ta::meshing::detail {

// A vertex's info is its site's point index, kCopyBit set for a seam copy
// (the parts store the site index instead, and translate).
using VertexBase = CGAL::Triangulation_vertex_base_with_info_2<std::uint32_t, Kernel>;
using Tds = CGAL::Triangulation_data_structure_2<VertexBase>;
using Delaunay = CGAL::Delaunay_triangulation_2<Kernel, Tds>;

}  // namespace ta::meshing::detail
