#pragma once
// Private to decimate.cpp and measure.cpp: measureMaxError with a starting
// triangle per point.

#include <Eigen/Core>
#include <cstdint>
#include <vector>

#include "ta/core/mesh.hpp"

namespace ta::meshing {

// measureMaxError(points, mesh), the same exact value, with `hints[i]` a
// triangle of `mesh` likely nearest to points[i] (out of range: none). The
// hints only choose where each search starts; any hints give the same answer.
// `threads` share the start distances; the answer is the same for any count.
double measureMaxErrorFrom(const std::vector<Eigen::Vector3f>& points, const Mesh& mesh,
                           const std::vector<std::uint32_t>& hints, unsigned threads = 1);

}  // namespace ta::meshing
