// Direction (b) on campaign scans, as a user would check it: each scan
// meshed both ways (MeshingParams::prove_surface) at the four targets, then
// sampled at 5 mm by the independent sampler (tests/support/surface_sampler.hpp,
// no code shared with the proof).

#include <catch2/catch.hpp>
#include <cstddef>
#include <vector>

#include "sim/site_fixture.hpp"
#include "support/sanitized.hpp"
#include "support/surface_sampler.hpp"
#include "ta/meshing/pipeline.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/sim/lidar.hpp"

TEST_CASE(
    "on campaign scans at targets 0.75 to 0.95 the sampler finds no point of the surface farther "
    "than the proven bound, and that within the bound") {
  // Twelve scans (three under the sanitizers) from the seed-1 campaign's
  // poses, a 20 x 20 deg raster of 4000 points cropped to 6 m, so the 5 mm
  // samples stay about a million a mesh.
  const std::size_t scans = ta::test::kSanitized ? 3 : 12;
  ta::sim::CampaignParams campaign;
  campaign.scan_count = scans;
  campaign.lidar.target_points = 4000;
  campaign.lidar.hfov_deg = 20;
  campaign.lidar.vfov_deg = 20;
  std::size_t checked = 0;
  for (std::size_t i = 0; i < scans; ++i) {
    auto sim = ta::sim::simulateCampaignScan(ta::test::defaultSite(), campaign, i);
    REQUIRE(sim.ok());
    for (const double target : {0.75, 0.80, 0.90, 0.95}) {
      ta::meshing::MeshingParams params;
      params.prove_surface = true;
      params.crop.max_range_m = 6;
      params.decimation.target_ratio = target;
      auto meshed = ta::meshing::meshScan(sim->sim.scan, params);
      REQUIRE(meshed.ok());
      const auto& d = meshed->report.decimation;
      const auto sampled =
          ta::testing::sampleSurfaceDistance(meshed->mesh, meshed->full_resolution, 0.005);
      INFO("scan " << i << " target " << target << ": ratio " << d.achieved_ratio << ", repairs "
                   << d.surface_repairs << ", proven " << d.surface_error_proven_m << ", attained "
                   << d.surface_error_attained_m << ", sampler " << sampled.max_m << " over "
                   << sampled.samples << " samples");
      CHECK(d.surface_triangles_unproven == 0);
      CHECK(d.surface_error_proven_m <= d.bound_m);
      CHECK(sampled.max_m <= d.surface_error_proven_m);
      CHECK(d.surface_error_attained_m <= d.surface_error_proven_m);
      CHECK(d.measured_max_error_m <= d.bound_m);
      CHECK(d.achieved_ratio > 0);  // how much is the benchmark's (surface_bench)
      ++checked;
    }
  }
  CHECK(checked == 4 * scans);
  // How many needed a repair is the benchmark's (surface_bench): the
  // collapse loop's check leaves few, none on some sets of three scans; the
  // repair path has its own test (surface_proof_test.cpp, grazing poses).
}
