#include "ta/traverse/cost.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <numbers>

#include "support/height_meshes.hpp"

namespace {

using ta::Mesh;
using ta::Pose;
using namespace ta::traverse;

CostGrid costsOf(const Mesh& mesh, const RoverProfile& profile, std::int64_t id = 1) {
  auto heights = rasterizeHeights(mesh, Pose::identity());
  REQUIRE(heights.ok());
  return computeCosts(*heights, profile, id);
}

const CellCost& cellAt(const CostGrid& grid, double x, double y) {
  const auto cell = grid.window.cellOf(x, y);
  REQUIRE(cell);
  return grid.cells[grid.window.index((*cell)[0], (*cell)[1])];
}

}  // namespace

TEST_CASE("a plane of known slope measures that slope, no roughness and its rise over a wheel") {
  RoverProfile profile;
  profile.max_slope_deg = 20;
  const double tan_slope = std::tan(12.0 * std::numbers::pi / 180.0);
  const CostGrid grid = costsOf(
      ta::height_meshes::heightfield(
          0, 0, 6, 6, 0.05, [&](double x, double y) { return tan_slope * (0.6 * x + 0.8 * y); }),
      profile);
  const CellCost& c = cellAt(grid, 3.05, 3.05);
  REQUIRE(c.origin == CellOrigin::kMesh);
  CHECK(c.slope_deg == Approx(12.0).margin(0.01));
  CHECK(c.gradient_x == Approx(0.6 * tan_slope).margin(1e-4));
  CHECK(c.gradient_y == Approx(0.8 * tan_slope).margin(1e-4));
  CHECK(c.roughness_m < 1e-4);
  // wheel_m 0.3: the 3 x 3 cells around the centre (the diagonal ones lie
  // 0.141 m away); the plane rises 0.2 (0.6 + 0.8) tan across them.
  CHECK(c.step_m == Approx(0.2 * (0.6 + 0.8) * tan_slope).margin(1e-4));
  CHECK(std::isinf(c.clearance_m));
  CHECK_FALSE(c.lethal());
  CHECK(c.cost == Approx(12.0 / 20.0).margin(0.001));
  // The same plane for a rover that climbs less is lethal by its slope alone.
  profile.max_slope_deg = 10;
  const CostGrid steep = costsOf(
      ta::height_meshes::heightfield(
          0, 0, 6, 6, 0.05, [&](double x, double y) { return tan_slope * (0.6 * x + 0.8 * y); }),
      profile);
  CHECK(cellAt(steep, 3.05, 3.05).lethal_by == kLethalSlope);
  CHECK(cellAt(steep, 3.05, 3.05).cost == 1.0f);
}

TEST_CASE("a step taller than max_step_m is lethal in the cells beside its edge and free far off") {
  RoverProfile profile;
  profile.max_step_m = 0.2;
  profile.max_slope_deg = 30;
  profile.max_roughness_m = 0.2;
  // 0.3 m up between x = 4.99 and 5.01.
  const CostGrid grid =
      costsOf(ta::height_meshes::heightfield(0.01, 0, 10.01, 6, 0.02,
                                             [](double x, double) { return x > 5.0 ? 0.3 : 0.0; }),
              profile);
  for (const double x : {4.95, 5.05}) {
    INFO("x = " << x);
    CHECK((cellAt(grid, x, 3.05).lethal_by & kLethalStep) != 0);
    CHECK(cellAt(grid, x, 3.05).step_m == Approx(0.3).margin(1e-4));
  }
  for (const double x : {4.85, 5.15}) {
    INFO("x = " << x);
    CHECK((cellAt(grid, x, 3.05).lethal_by & kLethalStep) == 0);
  }
  for (const double x : {3.05, 7.05}) {
    INFO("x = " << x);
    CHECK(cellAt(grid, x, 3.05).lethal_by == 0);
    CHECK(cellAt(grid, x, 3.05).cost < 0.01f);
  }
}

TEST_CASE("a ceiling lower than height_m is lethal and a higher one is not") {
  Mesh tunnel = ta::height_meshes::heightfield(0, 0, 6, 6, 0.1, [](double, double) { return 0.0; });
  ta::height_meshes::append(
      tunnel, ta::height_meshes::heightfield(2, 0, 4, 6, 0.25, [](double, double) { return 1.2; }));
  RoverProfile low;
  low.height_m = 1.0;
  const CostGrid under = costsOf(tunnel, low);
  CHECK(cellAt(under, 3.05, 3.05).clearance_m == Approx(1.2).margin(1e-6));
  CHECK(cellAt(under, 3.05, 3.05).lethal_by == 0);
  RoverProfile tall = low;
  tall.height_m = 1.5;
  const CostGrid blocked = costsOf(tunnel, tall);
  CHECK(cellAt(blocked, 3.05, 3.05).lethal_by == kLethalCeiling);
  CHECK(cellAt(blocked, 1.05, 3.05).lethal_by == 0);
}

TEST_CASE("a cell whose footprint is mostly unseen is unknown") {
  const CostGrid grid =
      costsOf(ta::height_meshes::heightfield(0, 0, 3, 3, 0.05, [](double, double) { return 0.0; }),
              RoverProfile{});
  CHECK(cellAt(grid, 1.55, 1.55).known());
  // The corner cell sees about a quarter of its 0.5 m disc.
  CHECK_FALSE(cellAt(grid, 0.05, 0.05).known());
  CHECK(std::isnan(cellAt(grid, 0.05, 0.05).cost));
}

TEST_CASE(
    "merged submaps take each cell from the per-cell rule's winner and make no step at a seam") {
  RoverProfile profile;
  profile.max_step_m = 0.1;
  // Two flat submaps of the same ground, the second placed 0.3 m too high
  // (a pose error) and meshed coarser; where both are, the finer wins.
  auto fine = rasterizeHeights(
      ta::height_meshes::heightfield(0, 0, 6, 4, 0.05, [](double, double) { return 0.0; }),
      Pose::identity());
  auto coarse = rasterizeHeights(
      ta::height_meshes::heightfield(4, 0, 10, 4, 0.2, [](double, double) { return 0.3; }),
      Pose::identity());
  REQUIRE(fine.ok());
  REQUIRE(coarse.ok());
  const CostGrid a = computeCosts(*fine, profile, 11);
  const CostGrid b = computeCosts(*coarse, profile, 12);
  for (const bool a_first : {true, false}) {
    CostMapBuilder builder(GridWindow::covering(0, 0, 10, 4));
    if (a_first) {
      builder.add(a, 100, 11);
      builder.add(b, 200, 12);
    } else {
      builder.add(b, 200, 12);
      builder.add(a, 100, 11);
    }
    const CostGrid merged = std::move(builder).finish();
    CHECK(merged.lethalCount() == 0);
    const auto sourceAt = [&](double x, double y) {
      const auto cell = merged.window.cellOf(x, y);
      REQUIRE(cell);
      return merged.source[merged.window.index((*cell)[0], (*cell)[1])];
    };
    CHECK(sourceAt(2.05, 2.05) == 11);
    CHECK(sourceAt(5.05, 2.05) == 11);
    CHECK(sourceAt(8.05, 2.05) == 12);
  }
  // One mesh of both would see the 0.3 m seam as a lethal step.
  Mesh both = ta::height_meshes::heightfield(0, 0, 5, 4, 0.05, [](double, double) { return 0.0; });
  ta::height_meshes::append(
      both, ta::height_meshes::heightfield(5, 0, 10, 4, 0.2, [](double, double) { return 0.3; }));
  CHECK(costsOf(both, profile).lethalCount() > 0);
}

TEST_CASE(
    "a submap standing on what another saw overhang its floor does not speak for the cell, "
    "whatever the order") {
  RoverProfile profile;
  // Over [0, 6] x [0, 4], a roof 1.2 m up over [2, 4]: one submap saw the
  // ground under it and the roof above; another, meshed finer (the
  // per-cell rule's choice), saw the roof from above only and took it for
  // the floor, its edges lethal steps.
  Mesh under = ta::height_meshes::heightfield(0, 0, 6, 4, 0.2, [](double, double) { return 0.0; });
  ta::height_meshes::append(
      under, ta::height_meshes::heightfield(2, 0, 4, 4, 0.25, [](double, double) { return 1.2; }));
  const CostGrid ground = costsOf(under, profile, 11);
  const CostGrid roofed = costsOf(
      ta::height_meshes::heightfield(
          0, 0, 6, 4, 0.05, [](double x, double) { return x >= 2 && x <= 4 ? 1.25 : 0.02; }),
      profile, 12);
  REQUIRE(cellAt(roofed, 2.05, 2.05).lethal());
  REQUIRE_FALSE(cellAt(ground, 3.05, 2.05).lethal());
  const GridWindow window = GridWindow::covering(0, 0, 6, 4);
  for (const bool ground_first : {true, false}) {
    const std::vector<const CostGrid*> grids = ground_first
                                                   ? std::vector<const CostGrid*>{&ground, &roofed}
                                                   : std::vector<const CostGrid*>{&roofed, &ground};
    const std::vector<std::int64_t> ids =
        ground_first ? std::vector<std::int64_t>{11, 12} : std::vector<std::int64_t>{12, 11};
    const CostGrid merged = mergeCosts(window, profile, grids, ids, ids);
    const auto at = [&](double x) {
      const auto cell = merged.window.cellOf(x, 2.05);
      REQUIRE(cell);
      return merged.window.index((*cell)[0], (*cell)[1]);
    };
    // Under the roof, and beside it within the footprint: the view from
    // under it, free.
    for (const double x : {1.65, 1.95, 2.05, 3.05, 3.95, 4.35}) {
      INFO("x " << x << (ground_first ? ", ground first" : ", roofed first"));
      CHECK(merged.source[at(x)] == 11);
      CHECK_FALSE(merged.cells[at(x)].lethal());
    }
    // Farther off both saw the ground alike, and the finer still wins.
    CHECK(merged.source[at(1.05)] == 12);
    CHECK(merged.source[at(5.05)] == 12);
  }
  // Without the first pass it is the per-cell rule alone: the roof's lethal cells win.
  CostMapBuilder rule_only(window);
  rule_only.add(ground, 11, 11);
  rule_only.add(roofed, 12, 12);
  CHECK(cellAt(std::move(rule_only).finish(), 2.05, 2.05).lethal());
}

TEST_CASE("cells no submap measured take the coarse DEM's slope, flagged as such") {
  ta::DemGrid dem;
  dem.x0_m = -5;
  dem.y0_m = -5;
  dem.cell_m = 1.0;
  dem.ncols = 20;
  dem.nrows = 20;
  const double tan_slope = std::tan(8.0 * std::numbers::pi / 180.0);
  for (std::size_t r = 0; r < dem.nrows; ++r)
    for (std::size_t c = 0; c < dem.ncols; ++c)
      dem.heights_m.push_back(static_cast<float>(tan_slope * (dem.x0_m + (c + 0.5) * dem.cell_m)));
  RoverProfile profile;
  profile.max_slope_deg = 16;
  CostMapBuilder builder(GridWindow::covering(0, 0, 6, 3));
  builder.add(
      costsOf(ta::height_meshes::heightfield(0, 0, 3, 3, 0.05, [](double, double) { return 0.0; }),
              profile),
      0, 1);
  CostGrid merged = std::move(builder).finish();
  const std::size_t before = merged.knownCount();
  const std::size_t filled = fillFromDem(merged, dem, profile);
  CHECK(filled > 0);
  CHECK(merged.knownCount() == before + filled);
  const CellCost& far = cellAt(merged, 5.05, 1.55);
  CHECK(far.origin == CellOrigin::kDem);
  CHECK(far.slope_deg == Approx(8.0).margin(1e-3));
  CHECK(far.cost == Approx(0.5).margin(1e-3));
  CHECK(std::isnan(far.step_m));
  CHECK(cellAt(merged, 1.55, 1.55).origin == CellOrigin::kMesh);
}

TEST_CASE("a profile outside its ranges is refused naming the field") {
  RoverProfile p;
  CHECK(validateProfile(p).ok());
  p.radius_m = 0.1;
  const auto small = validateProfile(p);
  REQUIRE_FALSE(small.ok());
  CHECK(small.error().where == "profile.radius_m");
  p = RoverProfile{};
  p.max_slope_deg = std::nan("");
  CHECK(validateProfile(p).error().where == "profile.max_slope_deg");
  CHECK(validateProfileName("rover-1.small").ok());
  CHECK_FALSE(validateProfileName("").ok());
  CHECK_FALSE(validateProfileName("a/b").ok());
  CHECK_FALSE(validateProfileName(".hidden").ok());
}
