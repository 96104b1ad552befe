#include <catch2/catch.hpp>
#include <cmath>
#include <map>
#include <numbers>
#include <tuple>

#include "ta/meshing/pipeline.hpp"
#include "ta/sim/lidar.hpp"
#include "ta/sim/site.hpp"
#include "ta/traverse/height_grid.hpp"
#include "ta/traverse/route.hpp"

// Routes planned on the atlas's own measures (simulated 360 deg scans, meshed
// by the pipeline, rasterized, costed, merged), then checked against the
// simulator's terrain model — its generating surface, rock list and pipe —
// sampled every 0.05 m along the polyline, never against the cost map.

namespace {

using namespace ta::traverse;
using Poses = std::vector<ta::sim::RoverPose2d>;

constexpr double kSampleM = 0.05;

const ta::sim::Site& site() {
  static const ta::sim::Site s = ta::sim::Site::build(ta::sim::SiteParams{}).value();
  return s;
}

// The height grid of a 360 deg scan of 60k points from `pose`, meshed
// points-only (the surface proof changes nothing these tests look at).
const HeightGrid& scanHeights(const ta::sim::RoverPose2d& pose) {
  static std::map<std::tuple<double, double, double>, HeightGrid> cache;
  const auto key = std::make_tuple(pose.x_m, pose.y_m, pose.yaw_deg);
  if (const auto it = cache.find(key); it != cache.end()) return it->second;
  ta::sim::LidarParams lidar;
  lidar.pan = true;
  lidar.target_points = 60000;
  ta::sim::ScanRequest request;
  request.rover = pose;
  request.scan_index = cache.size();
  const auto sim = ta::sim::simulateScan(site(), request, lidar);
  REQUIRE(sim.ok());
  ta::meshing::MeshingParams meshing;
  meshing.prove_surface = false;
  const auto meshed = ta::meshing::meshScan(sim->scan, meshing);
  REQUIRE(meshed.ok());
  auto heights = rasterizeHeights(meshed->mesh, sim->scan.meta.T_WS);
  REQUIRE(heights.ok());
  return cache.emplace(key, std::move(heights).value()).first->second;
}

// The site's cost map for `profile` from scans at `poses`.
CostGrid siteCosts(const Poses& poses, const RoverProfile& profile) {
  std::vector<CostGrid> grids;
  std::vector<const CostGrid*> each;
  std::vector<std::int64_t> ids;
  for (std::size_t k = 0; k < poses.size(); ++k) {
    const auto id = static_cast<std::int64_t>(k + 1);
    grids.push_back(computeCosts(scanHeights(poses[k]), profile, id));
    ids.push_back(id);
  }
  for (const CostGrid& g : grids) each.push_back(&g);
  return mergeCosts(
      GridWindow::covering(0, 0, ta::sim::kSiteSizeXM - 0.01, ta::sim::kSiteSizeYM - 0.01), profile,
      each, ids, ids);
}

// The polyline's points every kSampleM, both ends included.
std::vector<Eigen::Vector2d> samples(const std::vector<Eigen::Vector2d>& line) {
  std::vector<Eigen::Vector2d> out;
  for (std::size_t k = 1; k < line.size(); ++k) {
    const double len = (line[k] - line[k - 1]).norm();
    for (double s = 0; s < len; s += kSampleM)
      out.push_back(line[k - 1] + (line[k] - line[k - 1]) * (s / len));
  }
  out.push_back(line.back());
  return out;
}

// Tilt (deg) of the least-squares plane of the generating surface (hill,
// craters, swell; no roughness, no rocks) over the disc of radius_m at p,
// sampled every 0.05 m.
double truthSlopeDeg(const Eigen::Vector2d& p, double radius_m) {
  Eigen::Matrix3d ata = Eigen::Matrix3d::Zero();
  Eigen::Vector3d atb = Eigen::Vector3d::Zero();
  for (double dy = -radius_m; dy <= radius_m; dy += 0.05)
    for (double dx = -radius_m; dx <= radius_m; dx += 0.05) {
      if (dx * dx + dy * dy > radius_m * radius_m) continue;
      const Eigen::Vector3d row(1, dx, dy);
      ata += row * row.transpose();
      atb += row * site().smoothGroundAt(p.x() + dx, p.y() + dy);
    }
  const Eigen::Vector3d plane = ata.ldlt().solve(atb);
  return std::atan(std::hypot(plane[1], plane[2])) * 180 / std::numbers::pi;
}

// Horizontal distance from p to a rock's footprint ellipse (0 inside it).
double distanceToRock(const ta::sim::Rock& rock, const Eigen::Vector2d& p) {
  const double c = std::cos(rock.yaw_rad), s = std::sin(rock.yaw_rad);
  const double u = (p.x() - rock.x_m) * c + (p.y() - rock.y_m) * s;
  const double v = -(p.x() - rock.x_m) * s + (p.y() - rock.y_m) * c;
  const double a = rock.semi_major_m, b = rock.semi_minor_m;
  if ((u * u) / (a * a) + (v * v) / (b * b) <= 1) return 0;
  double best = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 720; ++k) {
    const double t = k * std::numbers::pi / 360;
    best = std::min(best, std::hypot(u - a * std::cos(t), v - b * std::sin(t)));
  }
  return best;
}

// Where p lies inside the pipe (between its opening and its cap, within its
// inner radius), the height between its inner floor and roof there.
std::optional<double> pipeClearanceM(const Eigen::Vector2d& p) {
  const ta::sim::Pipe& pipe = site().pipe();
  const Eigen::Vector2d d = p - pipe.opening_center_w.head<2>();
  const double along = d.dot(pipe.axis);
  const double lateral = -d.x() * pipe.axis.y() + d.y() * pipe.axis.x();
  if (along < 0 || along > pipe.length_m - pipe.wall_m || std::abs(lateral) >= pipe.inner_radius_m)
    return std::nullopt;
  return 2 * std::sqrt(pipe.inner_radius_m * pipe.inner_radius_m - lateral * lateral);
}

void requireItsOwnCheckPasses(const CostGrid& grid, const RoverProfile& profile, const Route& route,
                              const UnknownGround& unknown) {
  const auto check = checkRoute(grid, profile, route.points_w, 0, unknown);
  REQUIRE(check.ok());
  CHECK(check->safe());
}

double straightM(const RouteRequest& r) {
  return (r.to_w - r.from_w).norm();
}

// Scans around the hill: its foot east of the cliff, both ends, the gentle
// west side and the top.
const Poses kHillPoses = {{37, 15, 0}, {37, 24, 0}, {29, 24, 0},  {24, 15, 0},
                          {29, 6, 0},  {37, 6, 0},  {32.5, 15, 0}};
const Poses kRockPoses = {{42, 15, 0}, {47, 15, 0}, {52, 15, 0},
                          {57, 15, 0}, {47, 21, 0}, {52, 9, 0}};
// In front of the pipe's opening, looking in.
const Poses kTunnelPoses = {{9, 18.5, 90}, {9, 16, 90}};

// The route over the scans at `poses` into the pipe (request.to_w inside it)
// for `low`: found, its own check passes, and the roof stands at least
// height_m above it at every sample under the rover's centre and sides; for
// a rover of 1.6 m, taller than the pipe's 1.5 m, it is refused for the
// ceiling.
void requireRouteIntoTunnel(const Poses& poses, const RoverProfile& low,
                            const RouteRequest& request) {
  const CostGrid grid = siteCosts(poses, low);
  const auto route = planRoute(grid, low, request);
  INFO((route.ok() ? std::string("routed") : route.error().detail));
  REQUIRE(route.ok());
  std::size_t inside = 0;
  for (const Eigen::Vector2d& p : samples(route->points_w)) {
    // The rover's centre and its sides, a cell short of radius_m across.
    for (const double side : {-1.0, 0.0, 1.0}) {
      const auto clearance = pipeClearanceM(p + Eigen::Vector2d(side * (low.radius_m - 0.1), 0));
      if (!clearance) continue;
      ++inside;
      CHECK(*clearance >= low.height_m);
    }
  }
  CHECK(inside > 100);
  requireItsOwnCheckPasses(grid, low, *route, request.unknown);
  RoverProfile tall = low;
  tall.height_m = 1.6;
  const auto refused = planRoute(siteCosts(poses, tall), tall, request);
  REQUIRE_FALSE(refused.ok());
  CHECK(refused.error().where == "route.lethal");
  CHECK(refused.error().detail.find("ceiling") != std::string::npos);
}

}  // namespace

TEST_CASE("a route from the flat ground to the hill top goes around the cliff by the gentle side") {
  RoverProfile profile;
  profile.radius_m = 0.6;
  profile.max_slope_deg = 25;
  const CostGrid grid = siteCosts(kHillPoses, profile);
  RouteRequest request;
  request.from_w = {37, 15.2};  // the flat foot of the cliff
  request.to_w = {31, 15};      // the top, 2 m west of the cliff's edge
  REQUIRE(site().hillHeightAt(31, 15) > 2.3);
  const auto route = planRoute(grid, profile, request);
  REQUIRE(route.ok());
  // The cliff is ~2.5 m high over ~1 m: the way round the hill's end is
  // several times the straight line.
  CHECK(route->properties.length_m > 2 * straightM(request));
  CHECK(route->properties.max_slope_deg < profile.max_slope_deg);
  double worst_deg = 0;
  for (const Eigen::Vector2d& p : samples(route->points_w))
    worst_deg = std::max(worst_deg, truthSlopeDeg(p, profile.radius_m));
  INFO("steepest true footprint along the route: " << worst_deg << " deg");
  CHECK(worst_deg < profile.max_slope_deg);
  requireItsOwnCheckPasses(grid, profile, *route, request.unknown);
}

TEST_CASE("a route through the rock field keeps radius_m from every rock taller than max_step_m") {
  RoverProfile profile;
  profile.radius_m = 0.4;
  profile.max_slope_deg = 25;
  profile.max_step_m = 0.25;
  profile.max_roughness_m = 0.3;
  const CostGrid grid = siteCosts(kRockPoses, profile);
  RouteRequest request;
  request.from_w = {41, 15};
  request.to_w = {58, 15};
  const auto route = planRoute(grid, profile, request);
  REQUIRE(route.ok());
  CHECK(route->properties.max_step_m < profile.max_step_m);
  std::size_t tall = 0;
  double nearest_m = std::numeric_limits<double>::infinity();
  for (const ta::sim::Rock& rock : site().rocks()) {
    if (rock.height_m <= profile.max_step_m) continue;
    ++tall;
    for (const Eigen::Vector2d& p : samples(route->points_w))
      nearest_m = std::min(nearest_m, distanceToRock(rock, p));
  }
  INFO(tall << " rocks taller than max_step_m; the nearest lies " << nearest_m
            << " m from the route");
  CHECK(tall > 20);
  CHECK(nearest_m >= profile.radius_m);
  requireItsOwnCheckPasses(grid, profile, *route, request.unknown);
}

TEST_CASE("a route into the closed tunnel obeys height_m") {
  RoverProfile low;
  low.radius_m = 0.25;
  low.max_slope_deg = 30;
  low.height_m = 0.6;
  RouteRequest request;
  request.from_w = {9, 17};
  request.to_w = {9, 24};  // 2.5 m inside the pipe
  REQUIRE(pipeClearanceM(request.to_w));
  requireRouteIntoTunnel(kTunnelPoses, low, request);
}

TEST_CASE("a route off the scanned area is refused or crosses unknown ground as the request says") {
  RoverProfile profile;
  profile.radius_m = 0.3;
  const CostGrid grid = siteCosts(kTunnelPoses, profile);
  RouteRequest request;
  request.from_w = {9, 17};
  request.to_w = {9, 29};  // behind the pipe's closed end: no scan saw it
  const auto forbidden = planRoute(grid, profile, request);
  REQUIRE_FALSE(forbidden.ok());
  CHECK(forbidden.error().where == "route.unknown");
  request.unknown.forbid = false;
  request.unknown.cost = 0.5;
  const auto allowed = planRoute(grid, profile, request);
  REQUIRE(allowed.ok());
  CHECK(allowed->properties.unknown_share > 0);
  CHECK(allowed->properties.unknown_share < 0.5);
  requireItsOwnCheckPasses(grid, profile, *allowed, request.unknown);
  // And the same route is unsafe where it leaves the scans, if unknown is forbidden.
  const auto strict = checkRoute(grid, profile, allowed->points_w, 0, UnknownGround{});
  REQUIRE(strict.ok());
  REQUIRE_FALSE(strict->safe());
  CHECK(strict->unsafe.back().reason == "unknown");
  request.to_w = {70, 15};
  CHECK(planRoute(grid, profile, request).error().where == "route.outside");
}

TEST_CASE(
    "an oblique scan of the tunnel hands the merge no lethal cells, and the route still goes in") {
  RoverProfile low;
  low.radius_m = 0.25;
  low.max_slope_deg = 30;
  low.height_m = 0.6;
  // A scan 1.8 m east of the pipe's mouth sees the floor just inside it
  // (finer than the scans from the south, so the per-cell rule's choice)
  // but not the roof, and the inner wall as floor within the footprints.
  Poses poses = kTunnelPoses;
  poses.push_back({10.8, 21, 0});
  RouteRequest request;
  request.from_w = {9, 17};
  request.to_w = {9, 24};
  {
    // The per-cell rule alone: the mouth's cells are lethal steps and
    // roughness, and the way in is shut.
    CostMapBuilder rule_only(
        GridWindow::covering(0, 0, ta::sim::kSiteSizeXM - 0.01, ta::sim::kSiteSizeYM - 0.01));
    for (std::size_t k = 0; k < poses.size(); ++k) {
      const auto id = static_cast<std::int64_t>(k + 1);
      rule_only.add(computeCosts(scanHeights(poses[k]), low, id), id, id);
    }
    const CostGrid grid = std::move(rule_only).finish();
    const CellCost& mouth = grid.cells[grid.window.index((*grid.window.cellOf(8.95, 21.65))[0],
                                                         (*grid.window.cellOf(8.95, 21.65))[1])];
    CHECK(mouth.lethal());
    CHECK(grid.source[grid.window.index((*grid.window.cellOf(8.95, 21.65))[0],
                                        (*grid.window.cellOf(8.95, 21.65))[1])] == 3);
    CHECK_FALSE(planRoute(grid, low, request).ok());
  }
  requireRouteIntoTunnel(poses, low, request);
}
