#include "ta/sim/cell_truth.hpp"

#include <array>
#include <catch2/catch.hpp>

namespace {

using ta::TerrainClass;

const ta::sim::Site& site() {
  static const ta::sim::Site s = ta::sim::Site::build(ta::sim::SiteParams{}).value();
  return s;
}

}  // namespace

TEST_CASE(
    "a cell holding the centre of a rock 0.3 m across or more is obstacles, a smaller rock is "
    "not") {
  const ta::sim::Rock* big = nullptr;
  const ta::sim::Rock* small = nullptr;
  for (const ta::sim::Rock& rock : site().rocks()) {
    if (rock.x_m < 40) continue;
    if (!big && 2 * rock.semi_major_m >= 0.5) big = &rock;
    if (!small && 2 * rock.semi_major_m < 0.2) small = &rock;
  }
  REQUIRE(big);
  REQUIRE(small);
  // 2 m cells of the site's lattice.
  const auto corner = [](double v) { return 2.0 * std::floor(v / 2.0); };
  CHECK(ta::sim::cellTruth(site(), corner(big->x_m), corner(big->y_m)) == TerrainClass::kObstacles);
  // A 2 cm cell around the small rock holds no other rock's centre.
  const double x0 = small->x_m - 0.01, y0 = small->y_m - 0.01;
  std::size_t centres = 0;
  for (const ta::sim::Rock& rock : site().rocks())
    centres += rock.x_m >= x0 && rock.x_m < x0 + 0.02 && rock.y_m >= y0 && rock.y_m < y0 + 0.02;
  REQUIRE(centres == 1);
  CHECK(ta::sim::cellTruth(site(), x0, y0, 0.02) != TerrainClass::kObstacles);
}

TEST_CASE(
    "the hill's gentle side and its cliff are hill, the flat zone and the ground past the cliff "
    "are flat") {
  CHECK(ta::sim::meanGeneratingSlopeDeg(site(), 24, 14, 2) > 5);
  CHECK(ta::sim::meanGeneratingSlopeDeg(site(), 32, 14, 2) > 5);
  CHECK(ta::sim::meanGeneratingSlopeDeg(site(), 4, 4, 2) < 5);
  CHECK(ta::sim::meanGeneratingSlopeDeg(site(), 36, 14, 2) < 5);
  // By class, with the rock rule first: count over the whole site.
  std::array<int, 3> zone_hill{}, zone_field{};
  for (double y = 0; y < 30; y += 2)
    for (double x = 0; x < 60; x += 2) {
      const auto truth = static_cast<int>(ta::sim::cellTruth(site(), x, y));
      if (x >= 40) ++zone_field[truth];
      if (site().hillHeightAt(x + 1, y + 1) > 1.0) ++zone_hill[truth];
    }
  // The rock field is mostly obstacles (its crater bowls hold no rocks); the
  // hill's high ground mostly hill.
  CHECK(zone_field[2] > 0.7 * 150);
  CHECK(zone_hill[1] > zone_hill[0] + zone_hill[2]);
}
