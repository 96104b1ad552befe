#include <algorithm>
#include <catch2/catch.hpp>
#include <cstdio>

#include "sim/site_fixture.hpp"
#include "support/surface_sampler.hpp"
#include "ta/meshing/decimate.hpp"
#include "ta/meshing/pipeline.hpp"

namespace {

using ta::test::simulatedScan;

ta::meshing::MeshingParams withLevels() {
  ta::meshing::MeshingParams params;
  params.levels.max_error_m = {0.05, 0.20, 1.00};
  return params;
}

}  // namespace

TEST_CASE("levels of detail hold their bounds both ways, each coarser than the one before") {
  for (const auto& [x, y, yaw] : {std::tuple{4.0, 8.0, 20.0}, std::tuple{42.0, 15.0, 0.0}}) {
    const ta::Scan scan = simulatedScan(x, y, yaw, 0.005, 8000);
    auto meshed = ta::meshing::meshScan(scan, withLevels());
    REQUIRE(meshed.ok());
    REQUIRE(meshed->levels.size() == 3);
    std::size_t finer = meshed->mesh.triangleCount();
    for (std::size_t i = 0; i < meshed->levels.size(); ++i) {
      const auto& level = meshed->levels[i];
      INFO("level " << level.max_error_m);
      CHECK(level.max_error_m == std::vector<double>{0.05, 0.20, 1.00}[i]);
      const auto& r = level.report;
      CHECK(r.bound_m < level.max_error_m);
      CHECK(r.surface_triangles_unproven == 0);
      CHECK(r.measured_max_error_m <= r.bound_m);
      CHECK(r.surface_error_proven_m <= level.max_error_m);
      CHECK(r.surface_error_attained_m <= r.surface_error_proven_m);
      CHECK(level.reference_error_m <= 0.5 * level.max_error_m);
      CHECK(r.vertices_after == level.mesh.vertexCount());
      CHECK(r.triangles_after == level.mesh.triangleCount());
      CHECK(level.mesh.triangleCount() < finer);
      finer = level.mesh.triangleCount();
      // Checked again from the outputs alone: direction (a) exactly, (b) by
      // the test's own sampler (no code shared with the proof).
      CHECK(ta::meshing::measureMaxError(meshed->full_resolution.vertices_s, level.mesh) <=
            level.max_error_m);
      // Coarse, to stay quick: the proof is the guarantee, this a check of it.
      const double spacing = std::max(0.05, level.max_error_m / 4);
      const auto sampled = ta::testing::sampleSurfaceDistance(level.mesh, meshed->full_resolution,
                                                              spacing, level.max_error_m);
      CHECK(sampled.over == 0);
      CHECK(sampled.max_m <= r.surface_error_proven_m);
    }
    // Reduced as far as the bound allows: far beyond the 1.5 cm mesh.
    CHECK(meshed->levels.back().report.achieved_ratio > 0.98);
  }
}

TEST_CASE(
    "a level too close to the mesh to go through it is proven against the full-resolution "
    "surface, and holds both ways") {
  // At 0.025 m the 1.5 cm mesh's own error is over half the level's bound:
  // no finer mesh serves, and the proof goes to the full-resolution surface.
  const ta::Scan scan = simulatedScan(4.0, 8.0, 20.0, 0.005, 5000);
  ta::meshing::MeshingParams params;
  params.levels.max_error_m = {0.025};
  auto meshed = ta::meshing::meshScan(scan, params);
  REQUIRE(meshed.ok());
  REQUIRE(meshed->levels.size() == 1);
  const auto& level = meshed->levels[0];
  const auto& r = level.report;
  REQUIRE(meshed->report.decimation.surface_error_proven_m > 0.5 * r.bound_m);
  CHECK(level.reference_error_m == 0);  // against the full-resolution surface alone
  CHECK(!level.finer_copy);
  CHECK(r.surface_triangles_unproven == 0);
  CHECK(r.surface_error_proven_m <= level.max_error_m);
  CHECK(level.mesh.triangleCount() < meshed->mesh.triangleCount());
  CHECK(ta::meshing::measureMaxError(meshed->full_resolution.vertices_s, level.mesh) <=
        level.max_error_m);
  // Coarse, as above: the proof is the guarantee, this a check of it.
  const auto sampled =
      ta::testing::sampleSurfaceDistance(level.mesh, meshed->full_resolution, 0.05, r.bound_m);
  CHECK(sampled.over == 0);
  CHECK(sampled.max_m <= r.surface_error_proven_m);
}

TEST_CASE("levels leave the mesh at max_error_m as it is without them") {
  const ta::Scan scan = simulatedScan(24.0, 15.0, 0.0, 0.005, 6000);
  auto plain = ta::meshing::meshScan(scan, {});
  auto with = ta::meshing::meshScan(scan, withLevels());
  REQUIRE(plain.ok());
  REQUIRE(with.ok());
  CHECK(plain->levels.empty());
  CHECK(with->mesh.triangles == plain->mesh.triangles);
  CHECK(with->mesh.vertices_s == plain->mesh.vertices_s);
}

TEST_CASE("levels are checkpoints of one decimation continued from the one before") {
  const ta::Scan scan = simulatedScan(4.0, 8.0, 20.0, 0.0, 5000);
  auto meshed = ta::meshing::meshScan(scan, {});
  REQUIRE(meshed.ok());
  ta::meshing::DecimationParams params;
  std::vector<ta::meshing::DecimationLevel> levels(2);
  levels[0].bound_m = 0.05;
  levels[1].bound_m = 0.2;
  ta::Mesh output;
  auto report = ta::meshing::decimate(meshed->full_resolution, output, params, {}, levels);
  REQUIRE(report.ok());
  CHECK(levels[0].report.vertices_before == report->vertices_before);
  CHECK(levels[0].mesh.vertexCount() < output.vertexCount());
  CHECK(levels[1].mesh.vertexCount() < levels[0].mesh.vertexCount());
  // Continued: the coarser level's vertices are a subset of the finer's.
  for (const auto& v : levels[1].mesh.vertices_s) {
    CHECK(std::find(levels[0].mesh.vertices_s.begin(), levels[0].mesh.vertices_s.end(), v) !=
          levels[0].mesh.vertices_s.end());
  }
}

TEST_CASE("level bounds that do not ascend above the decimation's are refused, naming the field") {
  const ta::Scan scan = simulatedScan(4.0, 8.0, 20.0, 0.0, 3000);
  for (const std::vector<double>& bad :
       {std::vector<double>{0.01}, std::vector<double>{0.2, 0.05}, std::vector<double>{0.05, 20.0},
        std::vector<double>{0.05, 0.05}}) {
    ta::meshing::MeshingParams params;
    params.levels.max_error_m = bad;
    auto meshed = ta::meshing::meshScan(scan, params);
    REQUIRE_FALSE(meshed.ok());
    CHECK(meshed.error().where == "levels.max_error_m");
  }
  ta::meshing::MeshingParams params = withLevels();
  params.levels.target_ratio = 1.0;
  CHECK(ta::meshing::meshScan(scan, params).error().where == "levels.target_ratio");
}

TEST_CASE(
    "a level triangle no proof through the finer meshes holds is split at their vertices, left "
    "out, or the level is the finer mesh, and the level holds both ways each way") {
  std::size_t split = 0, dropped = 0, copies = 0;
  // These scans' levels take all three ways (the only ones past the finer
  // meshes and the full-resolution surface's cheap step: its tight pass
  // costs a hundred times as much, and seconds where it fails).
  for (const auto& [x, y, yaw] :
       {std::tuple{4.0, 8.0, 20.0}, std::tuple{4.0, 8.0, 240.0}, std::tuple{20.0, 25.0, 240.0}}) {
    const ta::Scan scan = simulatedScan(x, y, yaw, 0.005, 8000);
    auto meshed = ta::meshing::meshScan(scan, withLevels());
    REQUIRE(meshed.ok());
    for (std::size_t i = 0; i < meshed->levels.size(); ++i) {
      const auto& level = meshed->levels[i];
      INFO("scan at " << x << ", " << y << ", yaw " << yaw << "; level " << level.max_error_m);
      const auto& r = level.report;
      split += level.restored_vertices > 0;
      dropped += level.dropped_triangles > 0;
      copies += level.finer_copy;
      CHECK(r.surface_repairs == 0);
      CHECK(r.surface_triangles_unproven == 0);
      CHECK(r.vertices_after == level.mesh.vertexCount());
      CHECK(r.triangles_after == level.mesh.triangleCount());
      if (level.finer_copy) {
        const ta::Mesh& below = i == 0 ? meshed->mesh : meshed->levels[i - 1].mesh;
        CHECK(level.mesh.triangles == below.triangles);
        CHECK(level.mesh.vertices_s == below.vertices_s);
      }
      // Direction (a) measured again on the mesh as it is, exactly.
      CHECK(r.measured_max_error_m ==
            ta::meshing::measureMaxError(meshed->full_resolution.vertices_s, level.mesh));
      CHECK(r.measured_max_error_m <= r.bound_m);
      // Raised to the proof's bound where triangles were left out: here all
      // of max_error_m (no share is kept for Draco outside storage).
      CHECK(r.bound_m <= level.max_error_m);
      CHECK(r.surface_error_proven_m <= level.max_error_m);
      const double spacing = std::max(0.05, level.max_error_m / 4);
      const auto sampled = ta::testing::sampleSurfaceDistance(level.mesh, meshed->full_resolution,
                                                              spacing, level.max_error_m);
      CHECK(sampled.over == 0);
      CHECK(sampled.max_m <= r.surface_error_proven_m);
      // Each vertex, put back or not, is one of the scan mesh's, and every
      // triangle still faces the sensor, the same way as the others.
      for (const auto& v : level.mesh.vertices_s) {
        CHECK(std::find(meshed->mesh.vertices_s.begin(), meshed->mesh.vertices_s.end(), v) !=
              meshed->mesh.vertices_s.end());
      }
      for (const auto& t : level.mesh.triangles) {
        const Eigen::Vector3d a = level.mesh.vertices_s[t[0]].cast<double>(),
                              b = level.mesh.vertices_s[t[1]].cast<double>(),
                              c = level.mesh.vertices_s[t[2]].cast<double>();
        CHECK(a.dot(b.cross(c)) < 0);
      }
    }
  }
  CHECK(split > 0);
  CHECK(dropped > 0);
  CHECK(copies > 0);
}

// Not in `make test` (hidden: about 2 minutes): the levels of 72 scans,
// each checked by the sampler, and how many were split, lost triangles or
// are their finer mesh. `build/tests/meshing_tests "[.levels-survey]"`.
TEST_CASE("every level of 72 scans across the site holds both ways, by the sampler",
          "[.levels-survey]") {
  std::size_t levels = 0, split = 0, dropped = 0, copies = 0, over = 0;
  for (const double x : {4.0, 12.0, 20.0, 28.0, 36.0, 42.0}) {
    for (const double y : {8.0, 15.0, 25.0}) {
      for (const double yaw : {0.0, 20.0, 120.0, 240.0}) {
        const ta::Scan scan = simulatedScan(x, y, yaw, 0.005, 8000);
        auto meshed = ta::meshing::meshScan(scan, withLevels());
        if (!meshed.ok()) continue;  // a pose that sees no terrain
        for (const auto& level : meshed->levels) {
          INFO("scan at " << x << ", " << y << ", yaw " << yaw << "; level " << level.max_error_m);
          ++levels;
          split += level.restored_vertices > 0;
          dropped += level.dropped_triangles > 0;
          copies += level.finer_copy;
          const auto sampled = ta::testing::sampleSurfaceDistance(
              level.mesh, meshed->full_resolution, std::max(0.05, level.max_error_m / 4),
              level.max_error_m);
          const double points =
              ta::meshing::measureMaxError(meshed->full_resolution.vertices_s, level.mesh);
          const bool holds =
              sampled.over == 0 && sampled.max_m <= level.report.surface_error_proven_m &&
              points == level.report.measured_max_error_m && points <= level.max_error_m;
          CHECK(holds);
          over += !holds;
        }
      }
    }
  }
  std::printf(
      "%zu levels: %zu split, %zu with triangles left out, %zu their finer mesh, %zu over\n",
      levels, split, dropped, copies, over);
  CHECK(levels == 216);
}
