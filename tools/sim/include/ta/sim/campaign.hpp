#pragma once
// Campaigns: many simulated scans written to a folder the way a rover would
// deliver them, with a manifest of ground truth.
//
// Layout of the output folder:
//   scan_000.ply   binary little-endian PLY, points in the sensor frame S
//   scan_000.json  the sidecar (sidecar.hpp): scan id, rover, time, T_WS, truth
//   ...
//   manifest.json  seed, site/lidar/campaign options, and per scan: files,
//                  scan id, intended and labelled class, class fractions,
//                  point count, rover pose
//
// Class balance: scan i intends zone i mod 3 (flat, hill, obstacles); its pose
// is drawn in a region that looks at that zone, then kept only if it is valid
// (checkCampaignPose) and a coarse preview sees mostly the intended zone. Up
// to 60 valid draws are previewed (invalid ones are skipped cheaply, at most
// 20000 draws in all: in the rock field only ~1 % of draws are valid); the
// best previewed draw wins if none is good enough. The label in the sidecar is
// always computed from what the full scan saw, never copied from the intent.

#include <cstdint>
#include <filesystem>
#include <functional>
#include <string>
#include <vector>

#include "ta/core/result.hpp"
#include "ta/core/scan.hpp"
#include "ta/sim/lidar.hpp"
#include "ta/sim/site.hpp"

namespace ta::sim {

struct CampaignParams {
  std::size_t scan_count = 91;     // as in the paper's Table 1
  std::vector<RoverPose2d> poses;  // if non-empty: scan exactly these, no sampling
  std::string rover_id = "sim-rover-1";
  std::int64_t base_time_ms = kSimBaseTimeMs;  // capture time of scan 0
  std::int64_t time_step_ms = 180'000;         // between consecutive scans
  double edge_margin_m = 2.0;                  // sampled poses keep this far from the site edge
  LidarParams lidar;
};

// Checks ranges (scan_count <= 10000, rover id charset, margin, lidar).
// Errors name the field under "campaign." or "lidar.".
Status validateCampaignParams(const CampaignParams& params);

// Whether a placement is a pose a rover could hold: inside the site by
// margin_m, ground slope <= 15 deg, footprint within 8 cm of a plane, no rock
// under the footprint, at least 1 m from the pipe and off the crater bowls.
// Errors ("pose") say which rule failed.
Status checkCampaignPose(const Site& site, const RoverPlacement& placement, double margin_m);

// The pose of campaign scan `index`, intended to see `intended` (see the file
// comment). Deterministic in (site seed, index). Errors: no valid pose found.
Result<RoverPose2d> chooseCampaignPose(const Site& site, const CampaignParams& params,
                                       std::size_t index, TerrainClass intended);

// Campaign scan `index` as runCampaign simulates it: at its chosen pose
// (or params.poses[index], then named by its content), intended to see the
// class the campaign cycles through, with its rover id and capture time.
// Errors: no valid pose found, or the simulation's (where prefixed "scan N").
struct CampaignScan {
  RoverPose2d pose;
  TerrainClass intended = TerrainClass::kFlat;  // given poses: the class it saw
  SimulatedScan sim;
};
Result<CampaignScan> simulateCampaignScan(const Site& site, const CampaignParams& params,
                                          std::size_t index);

struct CampaignScanRecord {
  std::size_t index = 0;
  std::string ply_file;  // file names inside the output folder
  std::string sidecar_file;
  ScanMeta meta;
  std::size_t point_count = 0;
  TerrainClass intended = TerrainClass::kFlat;
  RoverPose2d pose;
};

struct CampaignReport {
  std::vector<CampaignScanRecord> scans;
  std::string manifest_file = "manifest.json";
};

using CampaignProgress = std::function<void(const CampaignScanRecord& record, std::size_t total)>;

// Simulates the campaign and writes it to out_dir (created if missing; files
// written atomically). `progress` is called after each scan is written.
// The bytes written depend only on the site, the params minus lidar.threads.
// Errors: invalid params, no valid pose, file system failures (kIo).
Result<CampaignReport> runCampaign(const Site& site, const CampaignParams& params,
                                   const std::filesystem::path& out_dir,
                                   const CampaignProgress& progress = {});

}  // namespace ta::sim
