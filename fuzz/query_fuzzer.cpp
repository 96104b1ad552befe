// A query string from a client, parsed as every handler does
// (QueryParams::parse), then read as the region filters of /v1/submaps and
// /v1/classification (bbox, class, rover_id, from, to, limit, cursor). None
// crashes; a region it accepts is one storage accepts (no NaN in the box,
// finite x and y, min <= max, limit in range).

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "fuzz_check.hpp"
#include "handlers.hpp"
#include "query.hpp"
#include "ta/storage/records.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ta;
  using namespace ta::api;
  const auto query = QueryParams::parse(fuzz::bytesOf(data, size));
  if (!query.ok()) {
    TA_FUZZ_CHECK_NAMED(query);
    return 0;
  }
  (void)query->allowOnly({"bbox", "limit"});
  const QueryParams rest = query->without({"cells", "cell_m"});
  for (const bool paged : {true, false}) {
    const auto region = regionQueryOf(rest, paged);
    if (!region.ok()) {
      TA_FUZZ_CHECK_NAMED(region);
      continue;
    }
    if (region->box) {
      for (int k = 0; k < 3; ++k) {
        const double lo = region->box->min_m[k], hi = region->box->max_m[k];
        // A 2D box spans every z: -inf..+inf (records.hpp).
        if (k < 2) TA_FUZZ_CHECK(std::isfinite(lo) && std::isfinite(hi));
        TA_FUZZ_CHECK(lo <= hi);
      }
    }
    TA_FUZZ_CHECK(region->limit >= 1 && region->limit <= storage::kMaxRegionLimit);
  }
  return 0;
}
