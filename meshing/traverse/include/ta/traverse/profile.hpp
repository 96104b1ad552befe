#pragma once
// A rover profile: the limits of one vehicle that turn terrain measures into
// costs (cost.hpp) and routes (route.hpp). Lengths in metres, angles in
// degrees; one spelling across this struct, the JSON of /v1/profiles, the
// columns of schema/0011's rover_profiles (where an atlas keeps its named
// profiles, "default" among them) and the flags of `atlas profile set`.

#include <string>
#include <string_view>

#include "ta/core/result.hpp"

namespace ta::traverse {

struct RoverProfile {
  // The steepest ground it may stand on: the tilt of the least-squares plane
  // of the floor within radius_m.
  double max_slope_deg = 20;
  // The highest step a wheel climbs: max - min floor height within wheel_m.
  double max_step_m = 0.2;
  // The largest distance of the floor from that plane within radius_m.
  double max_roughness_m = 0.15;
  // The footprint's radius: measures are taken over it and lethal cells are
  // inflated by it. At least two cells (0.2 m), so the route grid of 0.1 m
  // is at most radius_m / 2.
  double radius_m = 0.5;
  // The height it needs under a ceiling.
  double height_m = 1.0;
  // The span a step is measured over: the diameter of the disc around a cell
  // whose floor heights count (about a wheel's contact length).
  double wheel_m = 0.3;
};

// Checks a profile's ranges: max_slope_deg in (0, 60], max_step_m and
// max_roughness_m in (0, 2], radius_m in [0.2, 5], height_m in (0, 10],
// wheel_m in [0.1, 2], each finite. Errors: kInvalid naming the field under
// `where` ("profile.radius_m").
Status validateProfile(const RoverProfile& profile, const std::string& where = "profile");

// Checks a profile's name: 1 to 64 characters of [A-Za-z0-9_.-], not
// starting with '.'. Errors: kInvalid at `where`.
Status validateProfileName(std::string_view name, const std::string& where = "name");

}  // namespace ta::traverse
