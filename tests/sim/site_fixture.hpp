#pragma once
// The default simulated site, built once per test binary (a build takes about half a second),
// and single scans of it.

#include <catch2/catch.hpp>
#include <cstddef>
#include <utility>

#include "ta/sim/lidar.hpp"
#include "ta/sim/site.hpp"

namespace ta::test {

inline const ta::sim::Site& defaultSite() {
  static const ta::sim::Site site = ta::sim::Site::build(ta::sim::SiteParams{}).value();
  return site;
}

// A scan of about `points` points with `noise_m` range noise, from the rover at (x, y) facing
// yaw_deg, on the default site.
inline ta::Scan simulatedScan(double x, double y, double yaw_deg, double noise_m,
                              std::size_t points) {
  ta::sim::LidarParams lidar;
  lidar.target_points = points;
  lidar.noise_sigma_m = noise_m;
  ta::sim::ScanRequest request;
  request.rover = {x, y, yaw_deg};
  auto sim = ta::sim::simulateScan(defaultSite(), request, lidar);
  REQUIRE(sim.ok());
  return std::move(sim->scan);
}

}  // namespace ta::test
