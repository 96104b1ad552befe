#pragma once
// Private to the pipeline (meshing/pipeline/src): the triangulation in elevation parts, on several
// threads, with the same triangles as in one part (triangulate_parts.cpp
// has the proof).

#include <cstddef>
#include <vector>

#include "triangulate_seam.hpp"

namespace ta::meshing::detail {

// How many parts triangulateAngular asks of a scan of `sites` sites on
// several threads: 1 below 20000 (the bands and checks cost more than the
// parts save), else a power of two, one per 500k sites, in [2, 8]. The
// result does not depend on it.
std::size_t partCount(std::size_t sites);

// What triangulateInParts is asked for.
struct PartsOptions {
  double short_edge_rad = 0;  // a closer pair is a duplicate (0: only coincidence)
  std::size_t parts = 2;      // K
  unsigned threads = 1;
};

// The triangulation of `sites` in options.parts parts on up to
// options.threads threads, into `pieces` (one per part, after the seam
// window); kFallback when the parts cannot show they hold all of it,
// kDuplicates as in one part.
Outcome triangulateInParts(const SiteSet& sites, const SeamWindow& w, const PartsOptions& options,
                           std::vector<std::vector<Triangle>>& pieces);

}  // namespace ta::meshing::detail
