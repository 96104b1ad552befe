// triangulateScan on several threads: the scan is triangulated in elevation
// parts, and the result must be the one-part triangulation, byte for byte,
// whatever the thread count.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <limits>
#include <numbers>
#include <vector>

#include "sim/site_fixture.hpp"
#include "support/scenes.hpp"
#include "ta/meshing/triangulate.hpp"
#include "ta/sim/lidar.hpp"
#include "ta/sim/site.hpp"
#include "triangulate_detail.hpp"

namespace {

using ta::PointCloud;
using ta::meshing::CropParams;
using ta::meshing::Triangulation;
using ta::scenes::kDegToRad;

PointCloud simulatedCloud(double x, double y, double yaw_deg, double noise_m, std::size_t points) {
  return ta::test::simulatedScan(x, y, yaw_deg, noise_m, points).cloud;
}

Eigen::Vector3f anglePoint(double range_m, double az_rad, double el_rad) {
  return Eigen::Vector3f(static_cast<float>(range_m * std::cos(el_rad) * std::cos(az_rad)),
                         static_cast<float>(range_m * std::cos(el_rad) * std::sin(az_rad)),
                         static_cast<float>(range_m * std::sin(el_rad)));
}

void requireSameTriangulation(const Triangulation& a, const Triangulation& b) {
  REQUIRE(a.mesh.vertices_s == b.mesh.vertices_s);
  REQUIRE(a.mesh.triangles == b.mesh.triangles);
  REQUIRE(a.source_index == b.source_index);
  const ta::meshing::TriangulationReport &r = a.report, &s = b.report;
  CHECK(r.input_points == s.input_points);
  CHECK(r.dropped_non_finite == s.dropped_non_finite);
  CHECK(r.dropped_zero_range == s.dropped_zero_range);
  CHECK(r.dropped_beyond_range == s.dropped_beyond_range);
  CHECK(r.merged_duplicates == s.merged_duplicates);
  CHECK(r.vertices == s.vertices);
  CHECK(r.triangles == s.triangles);
  CHECK(r.full_circle == s.full_circle);
}

Triangulation okTriangulation(ta::Result<Triangulation> r) {
  if (!r.ok()) FAIL(r.error().message());
  return std::move(r).value();
}

struct AllWays {
  Triangulation result;
  std::size_t parts = 0;  // what triangulateScan on 2 threads made it in
};

// The one-part triangulation (the code as it was), then triangulateScan on
// 1, 2, 3 and 5 threads and forced part counts 2 to 4 on 2 threads: each the
// same mesh and report.
AllWays checkAllWays(const PointCloud& cloud, const CropParams& params = {}) {
  std::size_t parts = 0;
  const Triangulation one =
      okTriangulation(ta::meshing::detail::triangulateScanInParts(cloud, params, 1, 1, &parts));
  CHECK(parts == 1);
  AllWays out;
  out.result = okTriangulation(ta::meshing::triangulateScan(cloud, params, 1));
  requireSameTriangulation(one, out.result);
  for (const unsigned threads : {2u, 3u, 5u}) {
    INFO("threads " << threads);
    const Triangulation t = okTriangulation(
        ta::meshing::detail::triangulateScanInParts(cloud, params, threads, 0, &parts));
    requireSameTriangulation(one, t);
    requireSameTriangulation(one,
                             okTriangulation(ta::meshing::triangulateScan(cloud, params, threads)));
    if (threads == 2) out.parts = parts;
  }
  for (const std::size_t forced : {2u, 3u, 4u}) {
    INFO("parts " << forced);
    const Triangulation t = okTriangulation(
        ta::meshing::detail::triangulateScanInParts(cloud, params, 2, forced, &parts));
    requireSameTriangulation(one, t);
    // Large scans really are made in parts, not by the one-part fallback.
    if (cloud.size() > 30000) CHECK(parts == forced);
  }
  return out;
}

}  // namespace

TEST_CASE("triangulateScan refuses thread counts outside [1, 256], naming the field",
          "[triangulate]") {
  PointCloud cloud;
  for (int r = 0; r < 5; ++r) {
    for (int c = 0; c < 5; ++c)
      cloud.points_s.push_back(anglePoint(10.0, c * kDegToRad, -r * kDegToRad));
  }
  for (const unsigned bad : {0u, 257u}) {
    const auto r = ta::meshing::triangulateScan(cloud, CropParams{}, bad);
    REQUIRE_FALSE(r.ok());
    CHECK(r.error().where == "threads");
  }
  CHECK(ta::meshing::triangulateScan(cloud, CropParams{}, 256).ok());
}

TEST_CASE(
    "simulator scans triangulate the same on 1, 2, 3 and 5 threads and in any number of parts",
    "[triangulate]") {
  SECTION("8k points: one part unless forced") {
    const AllWays t = checkAllWays(simulatedCloud(4.0, 8.0, 20.0, 0.005, 8000));
    CHECK(t.parts == 1);
  }
  SECTION("40k points, the hill, in parts") {
    const AllWays t = checkAllWays(simulatedCloud(24.0, 15.0, 0.0, 0.005, 40000));
    CHECK(t.parts > 1);
    CHECK(t.result.report.triangles > 70000);
  }
  SECTION("150k points, the rock field, in parts") {
    const AllWays t = checkAllWays(simulatedCloud(42.0, 15.0, 0.0, 0.005, 150000));
    CHECK(t.parts > 1);
    CHECK(t.result.report.triangles > 250000);
  }
  SECTION("40k points without noise, looking across the site") {
    const AllWays t = checkAllWays(simulatedCloud(30.0, 6.0, 60.0, 0.0, 40000));
    CHECK(t.parts > 1);
  }
}

TEST_CASE("a 360 deg pan triangulates the same in parts: its seam copies are sites like any other",
          "[triangulate]") {
  // A bumpy vertical cylinder 5 m around the sensor, elevation +-10 deg.
  const auto cylinder = [](double step_deg) {
    PointCloud cloud;
    const int rows = static_cast<int>(std::lround(20 / step_deg)),
              columns = static_cast<int>(std::lround(360 / step_deg));
    for (int r = 0; r <= rows; ++r) {
      const double el = (10.0 - r * step_deg) * kDegToRad;
      for (int c = 0; c < columns; ++c) {
        const double az = (c * step_deg - 180) * kDegToRad;
        cloud.points_s.push_back(
            anglePoint((5.0 + 0.1 * std::sin(7 * az) * std::cos(11 * el)) / std::cos(el), az, el));
      }
    }
    return cloud;
  };
  SECTION("1 deg raster (7.6k points)") {
    const AllWays t = checkAllWays(cylinder(1.0));
    CHECK(t.result.report.full_circle);
  }
  SECTION("0.25 deg raster (117k points)") {
    const AllWays t = checkAllWays(cylinder(0.25));
    CHECK(t.result.report.full_circle);
    CHECK(t.parts > 1);
  }
}

TEST_CASE("the tunnel triangulates the same in parts", "[triangulate]") {
  const auto scene =
      ta::scenes::scan(ta::scenes::tube(0.8, 0.3, 6.0), ta::scenes::squareRaster(40, 40, 0.2));
  REQUIRE(scene.size() > 30000);
  const AllWays t = checkAllWays(scene.cloud);
  CHECK(t.parts > 1);
}

TEST_CASE("duplicates and non-finite points triangulate the same in parts", "[triangulate]") {
  // Over 64k points: the crop runs in chunks on the threads too.
  PointCloud cloud = simulatedCloud(24.0, 15.0, 0.0, 0.005, 80000);
  const std::size_t n = cloud.size();
  constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
  for (std::size_t i = 0; i < n; i += 97)
    cloud.points_s.push_back(cloud.points_s[i]);  // exact copies
  for (std::size_t i = 50; i < n; i += 89)
    cloud.points_s.push_back(cloud.points_s[i] * 1.01f);  // same direction
  for (std::size_t i = 0; i < n; i += 1000)
    cloud.points_s.insert(cloud.points_s.begin() + static_cast<std::ptrdiff_t>(i), {kNaN, 0, 0});
  const AllWays t = checkAllWays(cloud);
  CHECK(t.result.report.merged_duplicates >= (n + 96) / 97);
  CHECK(t.result.report.dropped_non_finite == (n + 999) / 1000);
  CHECK(t.parts > 1);
}

TEST_CASE("a raster with exactly cocircular cells triangulates the same in parts",
          "[triangulate]") {
  // Columns at the integer points (x, y) of the circle of radius R = 5^2 * 13
  // * 17 * 29 * 37 (1620 of them, exact in float), rows at integer z: every
  // column has the same azimuth all the way down and every row the same
  // elevation (x^2 + y^2 is R^2 exactly), so each cell is an exact
  // rectangle in angular space, four cocircular sites. Scaled by 2^-22 (exact)
  // to ranges of about 1.4 m.
  constexpr std::int64_t kR = 25LL * 13 * 17 * 29 * 37;
  std::vector<std::pair<std::int64_t, std::int64_t>> columns;
  const auto limit = static_cast<std::int64_t>(kR * std::sin(50 * kDegToRad));
  for (std::int64_t y = -limit; y <= limit; ++y) {
    const std::int64_t x2 = kR * kR - y * y;
    auto x = static_cast<std::int64_t>(std::sqrt(static_cast<double>(x2)));
    while (x * x > x2) --x;
    while ((x + 1) * (x + 1) <= x2) ++x;
    if (x * x == x2) columns.emplace_back(x, y);
  }
  REQUIRE(columns.size() > 300);
  PointCloud cloud;
  const float scale = std::ldexp(1.0f, -22);
  for (int r = -60; r <= 60; ++r) {
    const std::int64_t z = r * (kR / 200);
    for (const auto& [x, y] : columns) {
      cloud.points_s.emplace_back(static_cast<float>(x) * scale, static_cast<float>(y) * scale,
                                  static_cast<float>(z) * scale);
    }
  }
  REQUIRE(cloud.size() > 30000);
  const AllWays t = checkAllWays(cloud);
  CHECK(t.parts > 1);
  CHECK(t.result.report.merged_duplicates == 0);
  // Two triangles a cell, less the hull's and the flat ones.
  CHECK(t.result.report.triangles > 2 * (columns.size() - 1) * 120 * 9 / 10);
}
