#pragma once
// What `atlas report` reads from an atlas: every submap's record with the
// ground truth its scan's sidecar carried (a simulator campaign's label) and
// whether the raw scan is still kept (then Table 1 can re-mesh it).

#include <optional>
#include <vector>

#include "ta/core/result.hpp"
#include "ta/core/scan.hpp"
#include "ta/storage/atlas.hpp"

namespace ta::storage {

struct ReportSubmap {
  SubmapRecord record;
  std::optional<ScanTruth> truth;  // from the stored sidecar; absent for real scans
  bool raw_kept = false;
};

// Every submap, by id, from one snapshot. A sidecar that no longer parses
// leaves truth empty rather than failing the report.
Result<std::vector<ReportSubmap>> reportSubmaps(Atlas& atlas);

}  // namespace ta::storage
