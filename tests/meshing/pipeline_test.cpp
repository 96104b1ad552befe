#include "ta/meshing/pipeline.hpp"

#include <Eigen/Geometry>
#include <catch2/catch.hpp>
#include <cmath>
#include <limits>
#include <numbers>

#include "sim/site_fixture.hpp"
#include "support/scenes.hpp"
#include "ta/sim/lidar.hpp"
#include "ta/sim/site.hpp"

namespace {

using ta::test::simulatedScan;

// Flat zone, the hill's gentle side, the rock field.
struct Look {
  const char* name;
  double x, y, yaw_deg;
};
constexpr Look kLooks[] = {
    {"flat", 4.0, 8.0, 20.0}, {"hill", 24.0, 15.0, 0.0}, {"rocks", 42.0, 15.0, 0.0}};

}  // namespace

TEST_CASE(
    "the pipeline holds max_error_m on simulator scans at every target ratio, with and without "
    "noise") {
  for (const double noise : {0.0, 0.005}) {
    for (const auto& look : kLooks) {
      const ta::Scan scan = simulatedScan(look.x, look.y, look.yaw_deg, noise, 8000);
      for (const double target : {0.75, 0.8, 0.9, 0.95, 0.99}) {
        ta::meshing::MeshingParams params;
        params.decimation.target_ratio = target;
        auto meshed = ta::meshing::meshScan(scan, params);
        INFO(look.name << " noise " << noise << " target " << target);
        REQUIRE(meshed.ok());
        const auto& d = meshed->report.decimation;
        CHECK(d.measured_max_error_m <= 0.015);
        // Checked again here, from the outputs alone.
        CHECK(ta::meshing::measureMaxError(meshed->full_resolution.vertices_s, meshed->mesh) <=
              0.015);
        CHECK(d.vertices_before == meshed->full_resolution.vertexCount());
        CHECK(d.vertices_after == meshed->mesh.vertexCount());
        CHECK(d.achieved_ratio <= target + 1e-9);
        CHECK(d.achieved_ratio > 0.5);
        if (!d.stopped_by_bound) CHECK(d.achieved_ratio >= target - 1e-3);
      }
    }
  }
}

TEST_CASE("the pipeline reports each stage with its time") {
  const ta::Scan scan = simulatedScan(4.0, 8.0, 20.0, 0.005, 5000);
  auto meshed = ta::meshing::meshScan(scan, {});
  REQUIRE(meshed.ok());
  const auto& r = meshed->report;
  // The surface proof is on by default (MeshingParams::prove_surface).
  REQUIRE(r.stages.size() == 5);
  CHECK(r.stages[0].stage == "triangulate");
  CHECK(r.stages[1].stage == "shadow");
  CHECK(r.stages[2].stage == "decimate");
  CHECK(r.stages[3].stage == "surface_proof");
  CHECK(r.stages[4].stage == "statistics");
  double sum = 0;
  for (const auto& s : r.stages) {
    CHECK(s.seconds >= 0);
    sum += s.seconds;
  }
  CHECK(r.total_seconds == Approx(sum).margin(1e-9));
  CHECK(r.triangulation.input_points == scan.cloud.size());
  CHECK(r.shadow.triangles_before == r.triangulation.triangles);
  CHECK(r.decimation.triangles_before == r.shadow.triangles_after);
  CHECK(meshed->statistics.total_area_m2 > 0);
  CHECK(meshed->statistics.effective_range_m > 0);
}

TEST_CASE("the pipeline names the stage that refused the input") {
  ta::Scan scan;
  scan.cloud.points_s = {{1, 0, 0}, {2, 0, 0}};
  auto meshed = ta::meshing::meshScan(scan, {});
  REQUIRE_FALSE(meshed.ok());
  CHECK(meshed.error().where == "crop");

  scan.cloud.points_s = {{1, 0, 0}, {1, 0.1f, 0}, {1, 0.2f, 0}, {1, 0.3f, 0}};  // one elevation
  meshed = ta::meshing::meshScan(scan, {});
  REQUIRE_FALSE(meshed.ok());
  CHECK(meshed.error().where == "triangulate");

  const float nan = std::numeric_limits<float>::quiet_NaN();
  scan.cloud.points_s = {{nan, 0, 0}, {1, nan, 0}, {1, 0, nan}};
  meshed = ta::meshing::meshScan(scan, {});
  REQUIRE_FALSE(meshed.ok());
  CHECK(meshed.error().where == "crop");

  ta::meshing::MeshingParams bad;
  bad.decimation.max_error_m = 0;
  meshed = ta::meshing::meshScan(simulatedScan(4.0, 8.0, 20.0, 0.0, 2000), bad);
  REQUIRE_FALSE(meshed.ok());
  CHECK(meshed.error().where == "decimation.max_error_m");
}

TEST_CASE("the sensor's max range crops the scan when it is shorter than the crop parameter") {
  ta::Scan scan = simulatedScan(4.0, 8.0, 20.0, 0.0, 5000);
  scan.meta.sensor.max_range_m = 10.0;
  auto meshed = ta::meshing::meshScan(scan, {});
  REQUIRE(meshed.ok());
  CHECK(meshed->report.triangulation.dropped_beyond_range > 0);
  for (const auto& v : meshed->full_resolution.vertices_s) CHECK(v.norm() <= 10.0f + 1e-4f);
}

TEST_CASE(
    "a plane tilted 30 degrees meshes to slope 30, its analytic area, and a handful of vertices") {
  namespace tt = ta::scenes;
  const tt::Raster raster = tt::squareRaster(40, 40, 0.4);
  const tt::ScenePoints points = tt::scan(tt::tiltedPlane(30.0), raster);
  REQUIRE(points.size() == static_cast<std::size_t>(raster.rows * raster.columns));
  ta::meshing::MeshingParams params;
  params.decimation.target_ratio = 0.99;
  auto meshed = ta::meshing::meshScan(ta::scenes::sceneScan(points, 0.5), params);
  REQUIRE(meshed.ok());
  const auto& st = meshed->statistics;
  CHECK(st.mean_slope_deg == Approx(30.0).margin(0.5));
  CHECK(st.mean_slope_area_deg == Approx(30.0).margin(0.5));

  // The analytic area of the plane seen through the raster's angular
  // rectangle: the integral of r^2 cos(el) / |cos(incidence)| over it.
  const double t = 30.0 * tt::kDegToRad;
  const Eigen::Vector3d normal(-std::sin(t), 0, std::cos(t));
  const int n = 400;
  double area = 0;
  const double daz = (raster.az_left_rad - raster.az_right_rad) / n;
  const double del = (raster.el_top_rad - raster.el_bottom_rad) / n;
  for (int i = 0; i < n; ++i) {
    for (int j = 0; j < n; ++j) {
      const double az = raster.az_right_rad + (i + 0.5) * daz,
                   el = raster.el_bottom_rad + (j + 0.5) * del;
      const Eigen::Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                              std::sin(el));
      const double r = 0.5 * std::cos(t) / std::abs(normal.dot(d));  // plane through (0, 0, -0.5)
      area += r * r * std::cos(el) / std::abs(normal.dot(d)) * daz * del;
    }
  }
  CHECK(st.total_area_m2 == Approx(area).epsilon(0.01));
  // A plane needs few vertices, and the bound still holds.
  CHECK(meshed->report.decimation.vertices_after <=
        static_cast<std::size_t>(0.011 * points.size()));
  CHECK(meshed->report.decimation.measured_max_error_m <= 0.015);
}

TEST_CASE(
    "a box in front of a wall: the perimeter is the wall's outline, the shadow hole and the box's "
    "outline") {
  namespace tt = ta::scenes;
  const tt::Raster raster = tt::squareRaster(40, 40, 0.4);
  const tt::ScenePoints points = tt::scan(tt::boxInFrontOfWall(), raster);
  auto meshed = ta::meshing::meshScan(ta::scenes::sceneScan(points, 0.5), {});
  REQUIRE(meshed.ok());
  // The wall's outline: the polyline through the raster's border rays.
  double outline = 0;
  auto wallPoint = [&](int row, int col) {
    const double az = raster.azimuthOf(col), el = raster.elevationOf(row);
    const Eigen::Vector3d d(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az), std::sin(el));
    return Eigen::Vector3d(d * (8.0 / d.x()));
  };
  for (int c = 0; c + 1 < raster.columns; ++c) {
    outline += (wallPoint(0, c) - wallPoint(0, c + 1)).norm();
    outline += (wallPoint(raster.rows - 1, c) - wallPoint(raster.rows - 1, c + 1)).norm();
  }
  for (int r = 0; r + 1 < raster.rows; ++r) {
    outline += (wallPoint(r, 0) - wallPoint(r + 1, 0)).norm();
    outline += (wallPoint(r, raster.columns - 1) - wallPoint(r + 1, raster.columns - 1)).norm();
  }
  // The box's 1 m front face, and its shadow on the wall at twice the distance.
  const double expected = outline + 4.0 + 8.0;
  CHECK(meshed->statistics.perimeter_m == Approx(expected).epsilon(0.05));
  CHECK(meshed->report.decimation.measured_max_error_m <= 0.015);
}

TEST_CASE(
    "the pipeline makes the same mesh and statistics on 1 and 2 threads, within the bound at every "
    "target") {
  for (const auto& look : kLooks) {
    const ta::Scan scan = simulatedScan(look.x, look.y, look.yaw_deg, 0.005, 8000);
    for (const double target : {0.75, 0.8, 0.9, 0.95, 0.99}) {
      INFO(look.name << " target " << target);
      ta::meshing::MeshingParams params;
      params.decimation.target_ratio = target;
      auto one = ta::meshing::meshScan(scan, params);
      params.threads = 2;
      auto two = ta::meshing::meshScan(scan, params);
      REQUIRE(one.ok());
      REQUIRE(two.ok());
      for (const auto* meshed : {&*one, &*two}) {
        CHECK(meshed->report.decimation.measured_max_error_m <= 0.015);
        CHECK(ta::meshing::measureMaxError(meshed->full_resolution.vertices_s, meshed->mesh) <=
              0.015);
        if (!meshed->report.decimation.stopped_by_bound) {
          CHECK(meshed->report.decimation.achieved_ratio >= target - 1e-3);
        }
      }
      CHECK(one->mesh.vertices_s == two->mesh.vertices_s);
      CHECK(one->mesh.triangles == two->mesh.triangles);
    }
  }
}

TEST_CASE(
    "a scan of 150k points, cut into more strips, parts and chunks than the minimum, meshes the "
    "same on 1, 2 and 3 threads within the bound") {
  const ta::Scan scan = simulatedScan(30.0, 6.0, 60.0, 0.005, 150000);
  ta::meshing::MeshingParams params;
  auto one = ta::meshing::meshScan(scan, params);
  REQUIRE(one.ok());
  REQUIRE(one->full_resolution.vertexCount() >
          8 * 16384);  // so 3 strip passes of different layouts run
  // so the shadow filter and the full-resolution histogram split their work
  REQUIRE(one->report.triangulation.triangles > 3 * 16384);
  CHECK(one->report.decimation.measured_max_error_m <= 0.015);
  CHECK(ta::meshing::measureMaxError(one->full_resolution.vertices_s, one->mesh) <= 0.015);
  CHECK(one->report.decimation.achieved_ratio == Approx(0.9).margin(1e-3));
  for (const unsigned threads : {2u, 3u}) {
    INFO(threads << " threads");
    params.threads = threads;
    auto other = ta::meshing::meshScan(scan, params);
    REQUIRE(other.ok());
    CHECK(one->full_resolution.vertices_s == other->full_resolution.vertices_s);
    CHECK(one->full_resolution.triangles == other->full_resolution.triangles);
    CHECK(one->report.shadow.angular_spacing_rad == other->report.shadow.angular_spacing_rad);
    CHECK(one->report.shadow.removed_range_jump == other->report.shadow.removed_range_jump);
    CHECK(one->report.shadow.removed_incidence == other->report.shadow.removed_incidence);
    CHECK(one->report.shadow.removed_size == other->report.shadow.removed_size);
    CHECK(one->mesh.vertices_s == other->mesh.vertices_s);
    CHECK(one->mesh.triangles == other->mesh.triangles);
    // Bit for bit: every sum is taken in the same order on any count.
    const ta::meshing::ScanStatistics& a = one->statistics;
    const ta::meshing::ScanStatistics& b = other->statistics;
    CHECK(a.total_area_m2 == b.total_area_m2);
    CHECK(a.mean_slope_deg == b.mean_slope_deg);
    CHECK(a.perimeter_m == b.perimeter_m);
    CHECK(a.effective_range_m == b.effective_range_m);
    CHECK(a.slope_histogram.counts == b.slope_histogram.counts);
    CHECK(a.slope_histogram_full.counts == b.slope_histogram_full.counts);
    CHECK(a.slope_histogram_full.area_fraction == b.slope_histogram_full.area_fraction);
  }
}

TEST_CASE("the pipeline refuses a thread count out of [1, 256], naming the field") {
  const ta::Scan scan = simulatedScan(30.0, 6.0, 60.0, 0.005, 2000);
  for (const unsigned threads : {0u, 257u}) {
    ta::meshing::MeshingParams params;
    params.threads = threads;
    const auto meshed = ta::meshing::meshScan(scan, params);
    REQUIRE_FALSE(meshed.ok());
    CHECK(meshed.error().where == "threads");
  }
}
