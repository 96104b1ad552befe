#pragma once
// The simulated LIDAR: an ILRIS-3D-like raster scanner on a rover mast.
//
// Rover frame R: x forward, y left, z up, origin on the ground plane fitted
// under the rover's 1.0 m x 0.7 m footprint (so pitch and roll come from the
// terrain). Sensor frame S (pose.hpp): origin mast_height_m above R's origin
// along R's z; for the 40 x 40 deg raster, S is R pitched by sensor_pitch_deg
// (negative looks down) so the field is not mostly sky; for the 360 deg pan, S
// is R itself and the elevation window is centred on sensor_pitch_deg.
//
// Raster: equal angular steps in azimuth (about S's z, positive to the left)
// and elevation (positive up); rows run from the top elevation down, columns
// from left (+azimuth) to right. Ray k = row * azimuth_steps + column. The step
// is chosen from target_points: a coarse pre-pass (~4096 rays) estimates the
// fraction of rays that return, and the raster is sized so the returned count
// lands near the target (one correction pass if the first is off by > 8 %).
//
// Returns: range + N(0, noise_sigma_m) along the ray; a return whose true or
// noisy range exceeds max_range_m (or whose noisy range is <= 0) is dropped.
// Each ray's noise is a Gaussian from hash(site seed, scan index, ray index),
// so a scan is bit-identical whatever the thread count.

#include <cstdint>
#include <string>
#include <vector>

#include "ta/core/ids.hpp"
#include "ta/core/pose.hpp"
#include "ta/core/result.hpp"
#include "ta/core/scan.hpp"
#include "ta/sim/site.hpp"

namespace ta::sim {

// 2026-12-12T14:00:00Z: the capture time of scan 0 unless told otherwise.
inline constexpr std::int64_t kSimBaseTimeMs = 1797084000000;
inline constexpr double kRoverLengthM = 1.0;
inline constexpr double kRoverWidthM = 0.7;

// Where the rover stands: position in W and heading (yaw from +x/east,
// counter-clockwise, degrees). z, pitch and roll come from the terrain.
struct RoverPose2d {
  double x_m = 0;
  double y_m = 0;
  double yaw_deg = 0;
};

struct LidarParams {
  std::size_t target_points = 31000;  // returned points wanted per scan (paper average ~31.2k)
  bool pan = false;                   // 360 deg azimuth instead of hfov_deg
  double hfov_deg = 40.0;             // raster width (ignored with pan)
  double vfov_deg = 40.0;             // raster height (also the pan's vertical field)
  double sensor_pitch_deg = -10.0;    // boresight elevation relative to the rover
  double mast_height_m = 0.5;
  double max_range_m = 50.0;
  double noise_sigma_m = 0.005;  // Gaussian range noise, 1 sigma
  unsigned threads = 1;          // worker threads; 0 = all hardware threads
  std::string model = "sim-ilris";
};

// Checks ranges of the LIDAR parameters. Errors name the field under "lidar.".
Status validateLidarParams(const LidarParams& params);

struct RoverPlacement {
  RoverPose2d pose;
  Pose T_WR;                  // rover body in W
  Pose T_WS;                  // sensor in W (the scan's pose)
  double pitch_deg = 0;       // nose up positive: asin of R's x axis' z
  double roll_deg = 0;        // left side up positive: atan2(y_R.z, z_R.z)
  double slope_deg = 0;       // tilt of the fitted ground plane
  double max_residual_m = 0;  // largest ground deviation from that plane
};

// Puts the rover at `pose`: fits a plane z = a + b x + c y by least squares to
// 6 x 5 heightfield samples over the footprint, aligns R's z with the plane
// normal and R's x with the heading projected on the plane, and raises the
// sensor mast_height_m along R's z. Errors: pose outside the site or not
// finite ("pose"), invalid params.
Result<RoverPlacement> placeRover(const Site& site, const RoverPose2d& pose,
                                  const LidarParams& params);

struct ScanRequest {
  RoverPose2d rover;
  std::uint64_t scan_index = 0;  // keys the scan id and the noise
  std::string rover_id = "sim-rover-1";
  std::int64_t captured_at_ms = kSimBaseTimeMs;
};

struct SimulatedScan {
  Scan scan;  // points in S, meta with T_WS, sensor, truth
  RoverPlacement placement;
  std::vector<SurfaceKind> kinds;  // per returned point: what the ray struck
  int azimuth_steps = 0;
  int elevation_steps = 0;
  double step_deg = 0;        // angular step of the final raster
  std::size_t rays_cast = 0;  // of the final raster
};

// Simulates one scan. Points are in S as floats, in ray order. meta.truth
// holds the class of the zone covering most of the scan's visible area and
// the fraction per class: noise-free hits are rasterised onto 0.25 m site
// cells and each covered cell counts for the zone at its centre.
// Errors: invalid params or pose; "pose" when the sensor sees no terrain
// within max_range_m.
Result<SimulatedScan> simulateScan(const Site& site, const ScanRequest& request,
                                   const LidarParams& params);

struct ScanPreview {
  double hit_fraction = 0;  // share of rays that return within max range
  ScanTruth truth;          // as in simulateScan, from the coarse raster
  std::size_t rays = 0;
};

// A cheap noise-free look from a placement with about `rays` rays: what
// simulateScan uses to size its raster, and campaigns use to aim the rover.
ScanPreview previewScan(const Site& site, const RoverPlacement& placement,
                        const LidarParams& params, std::size_t rays);

// The scan id of scan `scan_index` of a site seed: a UUID whose 122 free bits
// come from a hash of both, with version 4 and the RFC 4122 variant set.
ScanId deriveScanId(std::uint64_t seed, std::uint64_t scan_index);

// The scan id of a scan at a given pose (a campaign's `poses`, `atlas
// simulate --at`): a UUID as deriveScanId's, from a hash of the site seed and
// the scan's own content (rover id, capture time, T_WS, every point's
// coordinates and intensity). The same arguments give the same scan, hence
// the same id; scans at other poses, or of other settings, get other ids,
// none of them the index-keyed id a sampled campaign gives its scans.
ScanId contentScanId(std::uint64_t seed, const Scan& scan);

}  // namespace ta::sim
