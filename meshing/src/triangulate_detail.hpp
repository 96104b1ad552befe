#pragma once
// triangulateScan with the number of elevation parts forced, for the tests
// (the parts give the one-part triangles) and bench/triangulate_bench (what
// the parts cost). Not part of the module's interface.

#include <cstddef>

#include "ta/meshing/triangulate.hpp"

namespace ta::detail {

// force_parts: 0 chooses as triangulateScan does; 1 is the one-part
// triangulation; K > 1 tries K parts (falling back to one, report.parts 1).
Result<Triangulation> triangulateScanInParts(const PointCloud& cloud, const CropParams& params, unsigned threads,
                                             std::size_t force_parts);

}  // namespace ta::detail
