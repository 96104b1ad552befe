#pragma once
// What the benchmarks share: a clock, an exit on the first error naming the
// benchmark, quantiles, the simulated demo campaign ingested into an atlas
// file through the real ingest (as `atlas ingest` would store it), and the
// region-query benchmarks' atlas of many small submaps.

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <chrono>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <sstream>
#include <string>
#include <utility>
#include <vector>

#include "ta/core/result.hpp"
#include "ta/meshing/pipeline.hpp"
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
// A comma-separated list of positive counts ("1,2,4"), or fail naming it.
inline std::vector<std::size_t> countList(const char* text) {
  std::vector<std::size_t> out;
  std::stringstream ss(text);
  std::string item;
  while (std::getline(ss, item, ',')) {
    char* end = nullptr;
    const unsigned long v = std::strtoul(item.c_str(), &end, 10);
    if (item.empty() || *end || v == 0) fail("'" + std::string(text) + "' is not a list of counts");
    out.push_back(v);
  }
  return out;
}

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

// The scan id of the region atlases' submap n.
inline ScanId boxScanId(std::uint64_t n) {
  std::array<std::uint8_t, 16> b{};
  for (int i = 0; i < 8; ++i) b[15 - i] = static_cast<std::uint8_t>(n >> (8 * i));
  b[0] = 0xbe;
  b[6] = 0x40;
  b[8] = 0x80;
  return ScanId(b);
}

// A submap the size of a real one's box (a 12 m square ahead of the sensor,
// rising by relief_m across it), at a pose: queued as a tiny scan, stored
// with one two-triangle meshed scan. Region queries read rows and the index,
// never blobs, so the mesh size does not matter to them. Real boxes differ
// in height and relief; boxes all in one plane would degrade the R*Tree (its
// split heuristics compare volumes, all zero then), which no atlas of real
// terrain does.
inline void addBoxSubmap(storage::Atlas& atlas, std::uint64_t n, double x, double y, double yaw,
                         double z = 0.5, double relief_m = 1.0) {
  Scan scan;
  scan.meta.scan_id = boxScanId(n);
  scan.meta.rover_id = "rover-" + std::to_string(n % 3);
  scan.meta.captured_at_ms = 1'800'000'000'000 + static_cast<std::int64_t>(n) * 180'000;
  scan.meta.T_WS.translation_m = {x, y, z};
  scan.meta.T_WS.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(yaw, Eigen::Vector3d::UnitZ()));
  scan.cloud.points_s = {{2, 0, -0.5f}, {2, 1, -0.5f}, {3, 0, -0.5f}};
  must(atlas.enqueueScan(scan, scan.meta.captured_at_ms));
  meshing::MeshedScan m;
  const float top = static_cast<float>(relief_m - 0.5);
  m.mesh.vertices_s = {{2, -6, -0.5f}, {14, -6, top}, {14, 6, top}, {2, 6, -0.5f}};
  m.mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  m.full_resolution = m.mesh;
  m.statistics.slope_histogram.counts.assign(18, 0);
  m.statistics.slope_histogram.area_fraction.assign(18, 0.0);
  m.statistics.slope_histogram_full = m.statistics.slope_histogram;
  storage::SubmapSource src;
  src.meta = scan.meta;
  src.input_points = 3;
  src.decimation.reserved_error_m = 0.0015;
  src.software = benchName();
  must(atlas.storeSubmap(src, m));
}

// Constant density: about one submap per 100 m^2, like a rover scanning
// every few metres, over a square of side sqrt(100 n) m from the origin.
inline double regionSide(std::size_t n) {
  return std::sqrt(static_cast<double>(n) * 100.0);
}

}  // namespace ta::bench
