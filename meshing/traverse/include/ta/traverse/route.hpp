#pragma once
// Routes on a merged cost grid (cost.hpp) for one rover profile (issue 23).
//
// Passability: a cell is blocked when its centre lies within radius_m of a
// lethal cell's centre (lethal cells inflated by the footprint), when it is
// unknown and the request forbids unknown ground, or outside the grid. The
// blocked_by bits say why: the lethal_by bits of the lethal cells that block
// it, kBlockedUnknown, kBlockedOutside.
//
// planRoute: A* over the 8-connected cells (no corner cutting past a blocked
// cell), minimising the sum over the path of length x (1 + cost_weight x
// cost), cost the cell's (unknown_cost on allowed unknown ground); then the
// path is pulled straight wherever a straight segment crosses no blocked
// cell and costs no more, so routes are any-angle. A returned route passes
// checkRoute with the same grid, profile and unknown policy.

#include <Eigen/Core>
#include <cstddef>
#include <cstdint>
#include <string>
#include <vector>

#include "ta/core/result.hpp"
#include "ta/traverse/cost.hpp"
#include "ta/traverse/profile.hpp"

namespace ta::traverse {

inline constexpr std::uint8_t kBlockedUnknown = 16;
inline constexpr std::uint8_t kBlockedOutside = 32;

// Words for blocked_by bits: "slope", "step+roughness", "unknown", "outside".
std::string blockedWords(std::uint8_t blocked_by);

struct UnknownGround {
  bool forbid = true;  // unknown cells blocked
  double cost = 0.5;   // else their cost, in [0, 1)
};

struct RouteRequest {
  Eigen::Vector2d from_w = Eigen::Vector2d::Zero();  // site frame, metres
  Eigen::Vector2d to_w = Eigen::Vector2d::Zero();
  UnknownGround unknown;
  double cost_weight = 4.0;  // w, in [0, 100]
  // The search's bounds: cells expanded, and the grid's area.
  std::size_t max_expanded_cells = 4'000'000;
  // 20,000 m^2 is 2M cells of 0.1 m: about 160 MB of grids while it runs.
  double max_area_m2 = 20'000;
};

// What a polyline crosses, measured cell by cell along it.
struct RouteProperties {
  double length_m = 0;       // horizontal length in W
  double max_slope_deg = 0;  // terrain tilt under the footprint, known cells
  double max_pitch_deg = 0;  // tilt along the heading: atan |gradient . heading|
  double max_step_m = 0;     // of the cells measured on a mesh
  double unknown_share = 0;  // share of length_m on unknown ground, [0, 1]
  double dem_share = 0;      // share of length_m on cells known only by the DEM
  double cost = 0;           // sum of length x (1 + w x cost)
};

struct Route {
  std::vector<Eigen::Vector2d> points_w;  // from_w first, to_w last
  RouteProperties properties;
  std::size_t expanded_cells = 0;
};

// Checks a request's fields. Errors: kInvalid naming the field ("from",
// "to", "unknown.cost", "cost_weight", "max_expanded_cells").
Status validateRouteRequest(const RouteRequest& request);

// The cheapest route from from_w to to_w (above). Errors: those of
// validateRouteRequest and validateProfile ("profile."); kBusy "route.budget"
// when the grid's area passes max_area_m2 or the search expands more than
// max_expanded_cells; kUnprocessable when there is no route, `where` naming
// the reason: "route.outside" (an end off the grid), "route.lethal" (an end
// on or within radius_m of lethal ground, or lethal ground in the way),
// "route.unknown" (an end on unknown ground, or unknown ground in the way,
// with unknown forbidden); `detail` says which end and what limits.
Result<Route> planRoute(const CostGrid& grid, const RoverProfile& profile,
                        const RouteRequest& request);

// A stretch of a checked polyline that is not safe: from_m .. to_m along it.
struct UnsafeStretch {
  double from_m = 0, to_m = 0;
  Eigen::Vector2d from_w = Eigen::Vector2d::Zero(), to_w = Eigen::Vector2d::Zero();
  std::uint8_t blocked_by = 0;
  std::string reason;  // blockedWords(blocked_by)
};

struct RouteCheck {
  std::vector<UnsafeStretch> unsafe;  // in order along the polyline
  RouteProperties properties;
  bool safe() const { return unsafe.empty(); }
};

// Checks a polyline (a corridor when half_width_m > 0: every cell centre
// within half_width_m of a cell the polyline crosses counts too) against the
// grid's passability for the profile: the stretches that cross blocked
// cells, and the polyline's properties (cost_weight as a route's). Errors:
// kInvalid "polyline" with fewer than 2 points or a non-finite one,
// "half_width_m" outside [0, 50], the profile's and "unknown.cost".
Result<RouteCheck> checkRoute(const CostGrid& grid, const RoverProfile& profile,
                              const std::vector<Eigen::Vector2d>& polyline_w, double half_width_m,
                              const UnknownGround& unknown, double cost_weight = 4.0);

}  // namespace ta::traverse
