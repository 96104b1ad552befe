#pragma once
// What the benchmarks share: a clock, an exit on the first error naming the
// benchmark, quantiles, and the simulated demo campaign ingested into an
// atlas file through the real ingest (as `atlas ingest` would store it).

#include <algorithm>
#include <chrono>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <utility>
#include <vector>

#include "ta/core/result.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/sim/lidar.hpp"
#include "ta/sim/site.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/ingest.hpp"

namespace ta::bench {

using Clock = std::chrono::steady_clock;

inline double msSince(Clock::time_point t) {
  return std::chrono::duration<double, std::milli>(Clock::now() - t).count();
}

// The benchmark's name, for its error messages; each main sets it first.
inline const char*& benchName() {
  static const char* name = "bench";
  return name;
}

[[noreturn]] inline void fail(const std::string& message) {
  std::fprintf(stderr, "%s: %s\n", benchName(), message.c_str());
  std::exit(1);
}

template <typename T>
T must(Result<T> r) {
  if (!r.ok()) fail(r.error().message());
  return std::move(r).value();
}

inline void must(const Status& s) {
  if (!s.ok()) fail(s.error().message());
}

// The q-quantile of v (0 for none): the value at rank floor(q * n).
inline double quantile(std::vector<double> v, double q) {
  if (v.empty()) return 0;
  std::sort(v.begin(), v.end());
  return v[std::min(v.size() - 1, static_cast<std::size_t>(q * static_cast<double>(v.size())))];
}

// The scans of `params` from `site`, simulated in memory at the poses
// runCampaign chooses, each enqueued and meshed into `atlas` (which labels
// it with the default model); exits naming the scan that was not stored.
inline void ingestCampaign(storage::Atlas& atlas, const sim::Site& site,
                           const sim::CampaignParams& params) {
  for (std::size_t i = 0; i < params.scan_count; ++i) {
    const auto pose =
        must(sim::chooseCampaignPose(site, params, i, static_cast<TerrainClass>(i % 3)));
    sim::ScanRequest request;
    request.rover = pose;
    request.scan_index = i;
    request.captured_at_ms =
        params.base_time_ms + static_cast<std::int64_t>(i) * params.time_step_ms;
    const auto simulated = must(sim::simulateScan(site, request, params.lidar));
    must(atlas.enqueueScan(simulated.scan, 0));
    const auto out = must(storage::processNextScan(atlas, {}));
    if (!out || !out->submap) fail("scan " + std::to_string(i) + " not stored");
  }
}

}  // namespace ta::bench
