#include "ta/sim/lidar.hpp"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <map>
#include <set>
#include <utility>
#include <vector>

#include "sim/site_fixture.hpp"

namespace {

using ta::TerrainClass;
using ta::sim::LidarParams;
using ta::sim::RoverPose2d;
using ta::sim::ScanRequest;
using ta::sim::SimulatedScan;
using ta::sim::Site;
using ta::sim::SurfaceKind;

using ta::test::defaultSite;

LidarParams smallScan(std::size_t points = 3000) {
  LidarParams p;
  p.target_points = points;
  return p;
}

SimulatedScan scanAt(const RoverPose2d& pose, const LidarParams& params, std::uint64_t index = 0) {
  ScanRequest request;
  request.rover = pose;
  request.scan_index = index;
  auto scan = ta::sim::simulateScan(defaultSite(), request, params);
  REQUIRE(scan.ok());
  return std::move(scan).value();
}

Eigen::Vector3d toSite(const SimulatedScan& s, std::size_t i) {
  return s.scan.meta.T_WS.apply(s.scan.cloud.points_s[i].cast<double>());
}

double rockShare(const SimulatedScan& s) {
  const auto rocks = std::count(s.kinds.begin(), s.kinds.end(), SurfaceKind::kRock);
  return static_cast<double>(rocks) / static_cast<double>(s.kinds.size());
}

// Open flat ground: west of the pipe and the hill, looking away from both.
const RoverPose2d kFlatPose{10.0, 8.0, 180.0};
// South of the pipe opening (9, 21.5), looking north into it.
const RoverPose2d kTunnelPose{9.0, 18.0, 90.0};

}  // namespace

TEST_CASE("points of a noise-free scan of flat ground lie on the terrain surface within 1 mm") {
  LidarParams params = smallScan();
  params.noise_sigma_m = 0;
  const SimulatedScan s = scanAt(kFlatPose, params);
  REQUIRE(s.scan.meta.truth->terrain_class == TerrainClass::kFlat);
  REQUIRE(s.scan.cloud.size() == s.kinds.size());
  double worst = 0;
  for (std::size_t i = 0; i < s.scan.cloud.size(); ++i) {
    const Eigen::Vector3d p = toSite(s, i);
    const double surface = s.kinds[i] == SurfaceKind::kPipe
                               ? *defaultSite().pipe().topZ(p.x(), p.y())
                               : defaultSite().heightAt(p.x(), p.y());
    worst = std::max(worst, std::abs(p.z() - surface));
  }
  CHECK(worst < 0.001);
}

TEST_CASE("points of a scan of flat ground lie on the ground within the range noise") {
  const LidarParams params = smallScan();
  REQUIRE(params.noise_sigma_m == 0.005);
  const SimulatedScan s = scanAt(kFlatPose, params);
  REQUIRE(s.scan.meta.truth->terrain_class == TerrainClass::kFlat);
  REQUIRE(std::count(s.kinds.begin(), s.kinds.end(), SurfaceKind::kPipe) == 0);
  const double sigma = params.noise_sigma_m;
  std::size_t on_ground = 0, off_by_more_than_noise = 0;
  // Range residuals: each point against a noise-free re-cast of its own ray.
  double sum = 0, sum2 = 0;
  std::size_t within_4_sigma = 0, rays = 0;
  const Eigen::Vector3d origin = s.scan.meta.T_WS.translation_m;
  for (std::size_t i = 0; i < s.scan.cloud.size(); ++i) {
    const Eigen::Vector3d p = toSite(s, i);
    const double dz = std::abs(p.z() - defaultSite().heightAt(p.x(), p.y()));
    // A rock's steep side turns a few mm along the ray into more in z.
    const double allowance = s.kinds[i] == SurfaceKind::kRock ? 0.05 : 0.0;
    on_ground += dz <= 4 * sigma + allowance;
    off_by_more_than_noise += dz > 1e-4;
    const Eigen::Vector3d dir = (p - origin).normalized();
    const auto truth = defaultSite().castRay(origin, dir, params.max_range_m);
    if (!truth) continue;
    const double e = (p - origin).norm() - truth->range_m;
    sum += e;
    sum2 += e * e;
    within_4_sigma += std::abs(e) <= 4 * sigma;
    ++rays;
  }
  const auto n = static_cast<double>(s.scan.cloud.size());
  CHECK(on_ground >= 0.99 * n);
  CHECK(off_by_more_than_noise > 0.5 * n);  // the noise is really there
  REQUIRE(rays > 0.99 * n);
  const double mean = sum / static_cast<double>(rays);
  const double std_dev = std::sqrt(sum2 / static_cast<double>(rays) - mean * mean);
  CHECK(std::abs(mean) < 0.1 * sigma);
  CHECK(std_dev == Approx(sigma).epsilon(0.15));
  CHECK(within_4_sigma >= 0.99 * static_cast<double>(rays));
}

TEST_CASE("a scan into the tunnel has points above one another at the same x, y") {
  const SimulatedScan s = scanAt(kTunnelPose, smallScan());
  const Site& site = defaultSite();
  REQUIRE(std::count(s.kinds.begin(), s.kinds.end(), SurfaceKind::kPipe) > 100);
  // Per 5 cm site cell: lowest and highest point.
  std::map<std::pair<int, int>, std::pair<double, double>> cells;
  std::size_t under_the_roof = 0;
  for (std::size_t i = 0; i < s.scan.cloud.size(); ++i) {
    const Eigen::Vector3d p = toSite(s, i);
    const std::pair<int, int> key{static_cast<int>(std::floor(p.x() / 0.05)),
                                  static_cast<int>(std::floor(p.y() / 0.05))};
    auto [it, fresh] = cells.try_emplace(key, p.z(), p.z());
    if (!fresh) {
      it->second.first = std::min(it->second.first, p.z());
      it->second.second = std::max(it->second.second, p.z());
    }
    under_the_roof += p.z() < site.surfaceTopAt(p.x(), p.y()) - 0.5;
  }
  std::size_t stacked_in_pipe = 0;
  for (const auto& [key, z] : cells) {
    const double x = (key.first + 0.5) * 0.05, y = (key.second + 0.5) * 0.05;
    if (z.second - z.first > 0.5 && site.pipe().inFootprint(x, y)) ++stacked_in_pipe;
  }
  CHECK(stacked_in_pipe >= 5);
  // Points no 2.5D surface could hold: half a metre below its top.
  CHECK(under_the_roof >= 50);
}

TEST_CASE("no point lies beyond the maximum range") {
  // From the west edge looking east: the site runs 57 m ahead.
  const RoverPose2d long_view{3.0, 15.0, 0.0};
  for (const double max_range_m : {50.0, 10.0}) {
    INFO("max_range_m " << max_range_m);
    LidarParams params = smallScan();
    params.max_range_m = max_range_m;
    const SimulatedScan s = scanAt(long_view, params);
    float farthest = 0;
    for (const auto& p : s.scan.cloud.points_s) farthest = std::max(farthest, p.norm());
    CHECK(farthest <= max_range_m + 1e-4);
    CHECK(farthest > 0.8 * max_range_m);  // the limit, not the view, ends the scan
    CHECK(s.scan.meta.sensor.max_range_m == max_range_m);
    CHECK(s.scan.cloud.size() == Approx(3000).epsilon(0.1));
  }
}

TEST_CASE("the share of points that hit rocks is higher in the rock field than in the flat zone") {
  const std::vector<RoverPose2d> flat = {{10, 8, 180}, {8, 5, 200}, {6, 15, 180}};
  const std::vector<RoverPose2d> field = {{45, 15, 0}, {44, 25, 300}, {50, 5, 90}};
  double flat_share = 0, field_share = 0;
  for (const auto& pose : flat) {
    const SimulatedScan s = scanAt(pose, smallScan());
    CHECK(s.scan.meta.truth->terrain_class == TerrainClass::kFlat);
    flat_share += rockShare(s) / 3;
  }
  for (const auto& pose : field) {
    const SimulatedScan s = scanAt(pose, smallScan());
    CHECK(s.scan.meta.truth->terrain_class == TerrainClass::kObstacles);
    field_share += rockShare(s) / 3;
  }
  CHECK(field_share > 0.08);
  CHECK(field_share > 3 * flat_share);
}

TEST_CASE("the returned point count is within 10 % of target_points") {
  struct Case {
    RoverPose2d pose;
    LidarParams params;
  };
  LidarParams pan = smallScan(5000);
  pan.pan = true;
  LidarParams narrow = smallScan(8000);
  narrow.hfov_deg = 20;
  narrow.vfov_deg = 30;
  LidarParams sky = smallScan(4000);
  sky.sensor_pitch_deg = 15;  // more than half the rays see sky
  const std::vector<Case> cases = {
      {kFlatPose, smallScan(3000)},
      {{22, 15, 0}, smallScan(20000)},
      {{30, 10, 45}, pan},
      {{50, 5, 90}, narrow},
      {{3, 15, 0}, sky},
  };
  for (const Case& c : cases) {
    const SimulatedScan s = scanAt(c.pose, c.params);
    INFO("target " << c.params.target_points << " got " << s.scan.cloud.size());
    CHECK(s.scan.cloud.size() == Approx(static_cast<double>(c.params.target_points)).epsilon(0.1));
    CHECK(s.rays_cast ==
          static_cast<std::size_t>(s.azimuth_steps) * static_cast<std::size_t>(s.elevation_steps));
  }
}

TEST_CASE("the truth label follows the zone the scan sees: hill, rock field, flat ground") {
  const SimulatedScan hill = scanAt({22, 15, 0}, smallScan());
  CHECK(hill.scan.meta.truth->terrain_class == TerrainClass::kHill);
  CHECK(hill.scan.meta.truth->fraction[1] > 0.9);
  const SimulatedScan field = scanAt({50, 5, 90}, smallScan());
  CHECK(field.scan.meta.truth->terrain_class == TerrainClass::kObstacles);
  CHECK(field.scan.meta.truth->fraction[2] > 0.9);
  const SimulatedScan flat = scanAt(kFlatPose, smallScan());
  CHECK(flat.scan.meta.truth->terrain_class == TerrainClass::kFlat);
  for (const auto* s : {&hill, &field, &flat}) {
    const auto& f = s->scan.meta.truth->fraction;
    CHECK(f[0] + f[1] + f[2] == Approx(1.0));
  }
  // Looking at the hill from the flat zone: a mixed scan, with both shares.
  const SimulatedScan mixed = scanAt({6, 10, 0}, smallScan());
  CHECK(mixed.scan.meta.truth->fraction[0] > 0.2);
  CHECK(mixed.scan.meta.truth->fraction[1] > 0.2);
}

TEST_CASE("the rover takes its pitch and roll from the ground under it") {
  const Site& site = defaultSite();
  const LidarParams params = smallScan();
  // The hill's west slope rises to the east.
  const auto uphill = ta::sim::placeRover(site, {22, 15, 0}, params);
  REQUIRE(uphill.ok());
  CHECK(uphill->pitch_deg > 5);
  CHECK(std::abs(uphill->roll_deg) < 2);
  const auto across = ta::sim::placeRover(site, {24, 15, 90}, params);
  REQUIRE(across.ok());
  CHECK(across->roll_deg < -5);  // facing north, the left (west) side is lower
  CHECK(std::abs(across->pitch_deg) < 2);
  CHECK(across->slope_deg == Approx(std::abs(across->roll_deg)).margin(1.0));
  // The sensor stands mast_height_m above the ground along the rover's up axis.
  const Eigen::Vector3d mast = uphill->T_WS.translation_m - uphill->T_WR.translation_m;
  CHECK(mast.norm() == Approx(params.mast_height_m));
  CHECK(uphill->T_WR.translation_m.z() == Approx(site.heightAt(22, 15)).margin(0.03));
  const auto level = ta::sim::placeRover(site, kFlatPose, params);
  REQUIRE(level.ok());
  CHECK(level->slope_deg < 2);
}

TEST_CASE("one scan is the same on one thread, two threads and all cores") {
  LidarParams params = smallScan(20000);
  params.threads = 1;
  const SimulatedScan one = scanAt({22, 15, 0}, params, 7);
  params.threads = 2;
  const SimulatedScan two = scanAt({22, 15, 0}, params, 7);
  params.threads = 0;
  const SimulatedScan all = scanAt({22, 15, 0}, params, 7);
  for (const SimulatedScan* other : {&two, &all}) {
    REQUIRE(other->scan.cloud.size() == one.scan.cloud.size());
    CHECK(std::memcmp(other->scan.cloud.points_s.data(), one.scan.cloud.points_s.data(),
                      one.scan.cloud.size() * sizeof(Eigen::Vector3f)) == 0);
    CHECK(other->kinds == one.kinds);
    CHECK(other->scan.meta.scan_id == one.scan.meta.scan_id);
  }
  // Another scan index draws other noise on the same rays.
  const SimulatedScan other_index = scanAt({22, 15, 0}, params, 8);
  REQUIRE(other_index.scan.cloud.size() > 0);
  CHECK(other_index.scan.cloud.points_s.front() != one.scan.cloud.points_s.front());
}

TEST_CASE("a scan's metadata carries its pose, sensor and id") {
  LidarParams params = smallScan();
  params.pan = true;
  params.mast_height_m = 1.2;
  ScanRequest request;
  request.rover = {30, 10, 45};
  request.scan_index = 3;
  request.rover_id = "rover-7";
  request.captured_at_ms = 1797084000000 + 5000;
  const auto s = ta::sim::simulateScan(defaultSite(), request, params);
  REQUIRE(s.ok());
  const ta::ScanMeta& meta = s->scan.meta;
  CHECK(meta.scan_id == ta::sim::deriveScanId(1, 3));
  CHECK(meta.rover_id == "rover-7");
  CHECK(meta.captured_at_ms == request.captured_at_ms);
  CHECK(meta.sensor.hfov_deg == 360);
  CHECK(meta.sensor.mast_height_m == 1.2);
  CHECK(meta.sensor.model == params.model);
  CHECK(meta.T_WS.translation_m == s->placement.T_WS.translation_m);
  CHECK(ta::validatePose(meta.T_WS).ok());
  CHECK(ta::validateSensorInfo(meta.sensor).ok());
}

TEST_CASE("lidar parameter validation rejects bad values with the field named") {
  struct Case {
    LidarParams params;
    const char* where;
  };
  auto with = [](auto change) {
    LidarParams p;
    change(p);
    return p;
  };
  const std::vector<Case> cases = {
      {with([](LidarParams& p) { p.target_points = 10; }), "lidar.target_points"},
      {with([](LidarParams& p) { p.target_points = 50'000'000; }), "lidar.target_points"},
      {with([](LidarParams& p) { p.hfov_deg = 0; }), "lidar.hfov_deg"},
      {with([](LidarParams& p) { p.vfov_deg = 200; }), "lidar.vfov_deg"},
      {with([](LidarParams& p) { p.sensor_pitch_deg = std::nan(""); }), "lidar.sensor_pitch_deg"},
      {with([](LidarParams& p) { p.mast_height_m = 0; }), "lidar.mast_height_m"},
      {with([](LidarParams& p) { p.max_range_m = 0.5; }), "lidar.max_range_m"},
      {with([](LidarParams& p) { p.noise_sigma_m = -0.001; }), "lidar.noise_sigma_m"},
      {with([](LidarParams& p) { p.threads = 1000; }), "lidar.threads"},
      {with([](LidarParams& p) { p.model = ""; }), "lidar.model"},
  };
  for (const Case& c : cases) {
    INFO(c.where);
    const auto status = ta::sim::validateLidarParams(c.params);
    REQUIRE_FALSE(status.ok());
    CHECK(status.error().where == c.where);
    ScanRequest request;
    request.rover = kFlatPose;
    const auto scan = ta::sim::simulateScan(defaultSite(), request, c.params);
    REQUIRE_FALSE(scan.ok());
    CHECK(scan.error().where == c.where);
  }
  LidarParams pan;
  pan.pan = true;
  pan.hfov_deg = 0;  // ignored with pan
  CHECK(ta::sim::validateLidarParams(pan).ok());
}

TEST_CASE("a pose off the site, not finite, or seeing nothing is rejected as pose") {
  const LidarParams params = smallScan();
  for (const RoverPose2d& bad :
       {RoverPose2d{70, 5, 0}, RoverPose2d{5, -1, 0}, RoverPose2d{5, 5, std::nan("")}}) {
    const auto placed = ta::sim::placeRover(defaultSite(), bad, params);
    REQUIRE_FALSE(placed.ok());
    CHECK(placed.error().where == "pose");
  }
  // Pointed at the sky from the edge: nothing to return.
  LidarParams up = smallScan();
  up.sensor_pitch_deg = 80;
  up.vfov_deg = 10;
  ScanRequest request;
  request.rover = {1, 15, 180};
  const auto scan = ta::sim::simulateScan(defaultSite(), request, up);
  REQUIRE_FALSE(scan.ok());
  CHECK(scan.error().where == "pose");
}

TEST_CASE("deriveScanId gives distinct, stable, version 4 UUIDs") {
  std::set<std::string> seen;
  for (std::uint64_t i = 0; i < 1000; ++i) {
    const ta::ScanId id = ta::sim::deriveScanId(1, i);
    const std::string text = id.str();
    REQUIRE(text.size() == 36);
    REQUIRE(text[14] == '4');
    REQUIRE(std::string("89ab").find(text[19]) != std::string::npos);
    REQUIRE(ta::ScanId::parse(text).ok());
    REQUIRE(*ta::ScanId::parse(text) == id);
    seen.insert(text);
  }
  CHECK(seen.size() == 1000);
  CHECK(ta::sim::deriveScanId(1, 5) == ta::sim::deriveScanId(1, 5));
  CHECK(ta::sim::deriveScanId(2, 5) != ta::sim::deriveScanId(1, 5));
  CHECK_FALSE(ta::sim::deriveScanId(0, 0).isNil());
}
