#pragma once
// triangulateScan with the number of elevation parts forced, for the tests
// (the parts give the one-part triangles) and bench/triangulate_bench (what
// the parts cost). Not part of the module's interface.

#include <cstddef>

#include "ta/meshing/triangulate.hpp"

namespace ta::meshing::detail {

// force_parts: 0 chooses as triangulateScan does; 1 is the one-part
// triangulation; K > 1 tries K parts (falling back to one part). parts_used
// (if not null) gets the parts the result was made in.
Result<Triangulation> triangulateScanInParts(const PointCloud& cloud, const CropParams& params,
                                             unsigned threads, std::size_t force_parts,
                                             std::size_t* parts_used = nullptr);

}  // namespace ta::meshing::detail
