#include "ta/meshing/statistics.hpp"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <functional>
#include <iostream>
#include <limits>
#include <nlohmann/json.hpp>
#include <numbers>
#include <numeric>
#include <random>

#include "scalar_vec3.hpp"
#include "ta/formats/report_json.hpp"
#include "ta/meshing/pipeline.hpp"
#include "ta/meshing/statistics_fields.hpp"

namespace {

using ta::Mesh;
using ta::Pose;
using ta::SensorInfo;
using ta::meshing::ScanStatistics;
using ta::meshing::StatisticsParams;

constexpr double kDeg = std::numbers::pi / 180.0;

// A grid of nx x ny cells, vertex (i, j) placed by `vertex`, two triangles per
// cell wound counter-clockwise when i runs along x and j along y (seen from
// +z). Cells `keep_cell` refuses are left out (a hole); unused vertices are
// then compacted away, as the pipeline's meshes are.
Mesh gridMesh(int nx, int ny, const std::function<Eigen::Vector3f(int, int)>& vertex,
              const std::function<bool(int, int)>& keep_cell = {}) {
  Mesh mesh;
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) mesh.vertices_s.push_back(vertex(i, j));
  }
  const auto id = [nx](int i, int j) { return static_cast<std::uint32_t>(j * (nx + 1) + i); };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      if (keep_cell && !keep_cell(i, j)) continue;
      mesh.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      mesh.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  (void)ta::compactVertices(mesh);
  return mesh;
}

// A flat square of side `side_m` in front of the sensor, at height z_m in S,
// cut into `cells` x `cells` squares.
Mesh flatSquare(double side_m, int cells, double x0_m, double z_m) {
  const double step = side_m / cells;
  return gridMesh(cells, cells, [=](int i, int j) {
    return Eigen::Vector3f(static_cast<float>(x0_m + i * step),
                           static_cast<float>(-side_m / 2 + j * step), static_cast<float>(z_m));
  });
}

// Rolling ground with slopes from 0 to ~50 deg, for tests that need variety.
Mesh bumpyGround(int cells) {
  return gridMesh(cells, cells, [](int i, int j) {
    const double x = 2.0 + 0.25 * i, y = -5.0 + 0.25 * j;
    return Eigen::Vector3f(static_cast<float>(x), static_cast<float>(y),
                           static_cast<float>(-0.5 + 0.6 * std::sin(1.3 * x) * std::cos(0.9 * y)));
  });
}

ScanStatistics stats(const Mesh& mesh, const Pose& pose = Pose::identity(),
                     const SensorInfo& sensor = {}, const StatisticsParams& params = {}) {
  return ta::meshing::computeStatistics(mesh, mesh, pose, sensor, params);
}

std::uint64_t sum(const std::vector<std::uint32_t>& v) {
  return std::accumulate(v.begin(), v.end(), std::uint64_t{0});
}
double sum(const std::vector<double>& v) {
  return std::accumulate(v.begin(), v.end(), 0.0);
}

Pose poseOf(const Eigen::Quaterniond& q, const Eigen::Vector3d& t) {
  Pose pose;
  pose.rotation = q;
  pose.translation_m = t;
  return pose;
}

}  // namespace

TEST_CASE("slope bins must divide 90 degrees into whole bins") {
  StatisticsParams params;
  for (const double ok : {5.0, 2.5, 7.5, 10.0, 90.0, 0.01, 1.0 / 3.0}) {
    params.slope_bin_deg = ok;
    CHECK(ta::meshing::validateStatisticsParams(params).ok());
  }
  for (const double bad : {7.0, 0.0, -5.0, 100.0, 0.001, std::numeric_limits<double>::quiet_NaN(),
                           std::numeric_limits<double>::infinity()}) {
    params.slope_bin_deg = bad;
    const ta::Status status = ta::meshing::validateStatisticsParams(params, "params.statistics");
    REQUIRE_FALSE(status.ok());
    CHECK(status.error().code == ta::ErrorCode::kInvalid);
    CHECK(status.error().where == "params.statistics.slope_bin_deg");
  }
}

TEST_CASE("a flat square seen from the mast has its exact area and perimeter and no slope") {
  // 10 m x 10 m at the rover's ground: 0.5 m below the sensor.
  const Mesh mesh = flatSquare(10.0, 20, 1.0, -0.5);
  const ScanStatistics s = stats(mesh);
  CHECK(s.total_area_m2 == Approx(100.0).epsilon(1e-6));
  CHECK(s.projected_area_m2 == Approx(100.0).epsilon(1e-6));
  CHECK(s.perimeter_m == Approx(40.0).epsilon(1e-6));
  CHECK(s.mean_slope_deg == Approx(0.0).margin(1e-9));
  CHECK(s.slope_std_deg == Approx(0.0).margin(1e-9));
  CHECK(s.mean_slope_area_deg == Approx(0.0).margin(1e-9));
  CHECK(s.slope_std_area_deg == Approx(0.0).margin(1e-9));
  CHECK(s.max_elevation_m == Approx(0.0).margin(1e-6));
  CHECK(s.relief_m == Approx(0.0).margin(1e-6));
  REQUIRE(s.slope_histogram.counts.size() == 18);
  CHECK(s.slope_histogram.bin_deg == 5.0);
  CHECK(s.slope_histogram.counts[0] == 800);
  CHECK(s.slope_histogram.area_fraction[0] == Approx(1.0));
}

TEST_CASE("a plane tilted 30 degrees has mean slope 30 and its exact area") {
  const double tan30 = std::tan(30 * kDeg);
  // 10 m x 10 m in plan, rising along x.
  const Mesh mesh = gridMesh(40, 40, [=](int i, int j) {
    const double x = 1.0 + 0.25 * i;
    return Eigen::Vector3f(static_cast<float>(x), static_cast<float>(-5.0 + 0.25 * j),
                           static_cast<float>(-0.5 + tan30 * (x - 1.0)));
  });
  const ScanStatistics s = stats(mesh);
  CHECK(s.mean_slope_deg == Approx(30.0).margin(0.01));
  CHECK(s.mean_slope_area_deg == Approx(30.0).margin(0.01));
  CHECK(s.slope_std_deg == Approx(0.0).margin(0.01));
  CHECK(s.slope_std_area_deg == Approx(0.0).margin(0.01));
  CHECK(s.projected_area_m2 == Approx(100.0).epsilon(1e-6));
  CHECK(s.total_area_m2 == Approx(100.0 / std::cos(30 * kDeg)).epsilon(1e-6));
  CHECK(s.relief_m == Approx(10.0 * tan30).epsilon(1e-6));
  // Float vertices put the slope within rounding of the 30 deg bin edge.
  CHECK(s.slope_histogram.counts[5] + s.slope_histogram.counts[6] == mesh.triangleCount());
}

TEST_CASE("a flat grid seen through a pose pitched 30 degrees has slope 30 in the site frame") {
  const Mesh mesh = flatSquare(10.0, 20, 1.0, -0.5);
  const Pose pitched =
      poseOf(Eigen::Quaterniond(Eigen::AngleAxisd(30 * kDeg, Eigen::Vector3d::UnitY())),
             Eigen::Vector3d::Zero());
  const ScanStatistics s = stats(mesh, pitched);
  CHECK(s.mean_slope_deg == Approx(30.0).margin(1e-6));
  CHECK(s.total_area_m2 == Approx(100.0).epsilon(1e-6));
  CHECK(s.projected_area_m2 == Approx(100.0 * std::cos(30 * kDeg)).epsilon(1e-6));
  CHECK(s.relief_m == Approx(10.0 * std::sin(30 * kDeg)).epsilon(1e-6));
}

TEST_CASE("a grid with a square hole has the outer boundary plus the hole as perimeter") {
  // 10 x 10 cells of 1 m; a 2 m x 2 m hole in the middle.
  const Mesh mesh = gridMesh(
      10, 10, [](int i, int j) { return Eigen::Vector3f(1.0f + i, -5.0f + j, -0.5f); },
      [](int i, int j) { return !(i >= 4 && i < 6 && j >= 4 && j < 6); });
  const ScanStatistics s = stats(mesh);
  CHECK(s.perimeter_m == Approx(40.0 + 8.0).epsilon(1e-9));
  CHECK(s.total_area_m2 == Approx(96.0).epsilon(1e-9));
}

TEST_CASE("edges shared by two triangles are not boundary, however the triangles are wound") {
  Mesh mesh;
  mesh.vertices_s = {{1, 0, 0}, {2, 0, 0}, {2, 1, 0}, {1, 1, 0}};
  // The second triangle is wound against the first: the shared edge 0-2 is
  // still interior.
  mesh.triangles = {{0, 1, 2}, {0, 3, 2}};
  CHECK(stats(mesh).perimeter_m == Approx(4.0));
  // A lone triangle is all boundary.
  mesh.triangles = {{0, 1, 2}};
  CHECK(stats(mesh).perimeter_m == Approx(2.0 + std::sqrt(2.0)));
}

TEST_CASE("a pose applies to the statistics as it would to the vertices") {
  const Mesh mesh = bumpyGround(32);
  const Eigen::Quaterniond q(Eigen::AngleAxisd(0.4, Eigen::Vector3d(1, 2, 3).normalized()));
  const Eigen::Vector3d t(10.0, -4.0, 2.0);
  // The same points moved into W by hand, seen from a pose that only
  // translates: the sensor stays at t, so ranges and ground match too.
  Mesh moved = mesh;
  for (auto& p : moved.vertices_s) p = (q * p.cast<double>()).cast<float>();
  SensorInfo sensor;
  sensor.hfov_deg = 120;
  const ScanStatistics a = stats(mesh, poseOf(q, t), sensor);
  const ScanStatistics b = stats(moved, poseOf(Eigen::Quaterniond::Identity(), t), sensor);
  CHECK(a.effective_range_m == Approx(b.effective_range_m).epsilon(1e-6));
  CHECK(a.total_area_m2 == Approx(b.total_area_m2).epsilon(1e-5));
  CHECK(a.projected_area_m2 == Approx(b.projected_area_m2).epsilon(1e-5));
  // The viewable sector turns with the sensor (b's faces +x), so coverage
  // holds under a turn of the whole scene about the vertical, sensor included.
  const Eigen::Quaterniond yaw(Eigen::AngleAxisd(1.1, Eigen::Vector3d::UnitZ()));
  const ScanStatistics c = stats(mesh, poseOf(yaw * q, yaw * t), sensor);
  CHECK(a.coverage_pct == Approx(c.coverage_pct).epsilon(1e-3));
  CHECK(a.coverage_max_range_pct == Approx(c.coverage_max_range_pct).epsilon(1e-3));
  CHECK(a.coverage_pct > 0);
  CHECK(a.perimeter_m == Approx(b.perimeter_m).epsilon(1e-6));
  CHECK(a.max_elevation_m == Approx(b.max_elevation_m).margin(1e-5));
  CHECK(a.relief_m == Approx(b.relief_m).margin(1e-5));
  CHECK(a.mean_slope_deg == Approx(b.mean_slope_deg).margin(1e-3));
  CHECK(a.slope_std_deg == Approx(b.slope_std_deg).margin(1e-3));
  CHECK(a.mean_slope_area_deg == Approx(b.mean_slope_area_deg).margin(1e-3));
  CHECK(a.slope_std_area_deg == Approx(b.slope_std_area_deg).margin(1e-3));
  CHECK(a.slope_histogram.counts == b.slope_histogram.counts);
  // The rotation really changed something: the same mesh unrotated differs.
  const ScanStatistics level = stats(mesh, poseOf(Eigen::Quaterniond::Identity(), t), sensor);
  CHECK(std::abs(level.mean_slope_deg - a.mean_slope_deg) > 1.0);
}

TEST_CASE("effective range sets aside exactly the 100 farthest retained points") {
  Mesh full;
  // Ranges 1..500 m in shuffled order and scattered directions.
  std::vector<int> ranges(500);
  std::iota(ranges.begin(), ranges.end(), 1);
  std::mt19937 rng(7);
  std::shuffle(ranges.begin(), ranges.end(), rng);
  std::uniform_real_distribution<double> angle(-1.0, 1.0);
  for (const int r : ranges) {
    const Eigen::Vector3d dir = Eigen::Vector3d(1.5, angle(rng), 0.3 * angle(rng)).normalized();
    full.vertices_s.push_back((r * dir).cast<float>());
  }
  const Mesh final_mesh;  // effective range looks only at the full-resolution mesh
  ScanStatistics s = ta::meshing::computeStatistics(final_mesh, full, Pose::identity(), {}, {});
  CHECK(s.effective_range_m == Approx(400.0).epsilon(1e-6));

  StatisticsParams params;
  params.effective_range_drop = 0;
  s = ta::meshing::computeStatistics(final_mesh, full, Pose::identity(), {}, params);
  CHECK(s.effective_range_m == Approx(500.0).epsilon(1e-6));
  params.effective_range_drop = 499;
  s = ta::meshing::computeStatistics(final_mesh, full, Pose::identity(), {}, params);
  CHECK(s.effective_range_m == Approx(1.0).epsilon(1e-6));
  params.effective_range_drop = 500;
  s = ta::meshing::computeStatistics(final_mesh, full, Pose::identity(), {}, params);
  CHECK(s.effective_range_m == 0.0);
}

TEST_CASE("effective range with ties among the farthest points keeps the tied range") {
  Mesh full;
  for (int i = 0; i < 150; ++i) full.vertices_s.emplace_back(30.0f, 0.0f, 0.0f);
  for (int i = 0; i < 50; ++i) full.vertices_s.emplace_back(10.0f, 0.0f, 0.0f);
  const ScanStatistics s = ta::meshing::computeStatistics(Mesh{}, full, Pose::identity(), {}, {});
  CHECK(s.effective_range_m == Approx(30.0));
}

TEST_CASE("coverage is the share of the field of view's sector the mesh covers, seen from above") {
  const Mesh mesh = flatSquare(10.0, 10, -5.0, -0.5);  // centred on the sensor
  SensorInfo sensor;
  sensor.hfov_deg = 360;
  sensor.max_range_m = 50;
  StatisticsParams params;
  params.effective_range_drop = 0;
  ScanStatistics s = stats(mesh, Pose::identity(), sensor, params);
  const double corner_m = std::sqrt(5.0 * 5.0 * 2 + 0.25);
  REQUIRE(s.effective_range_m == Approx(corner_m).epsilon(1e-6));
  // A full circle's sector is pi R^2; the areas are measured on lines R / 2048
  // apart, hence the tolerance.
  CHECK(s.coverage_pct ==
        Approx(100.0 / (std::numbers::pi * corner_m * corner_m) * 100.0).epsilon(2e-3));
  CHECK(s.coverage_max_range_pct ==
        Approx(100.0 / (std::numbers::pi * 2500.0) * 100.0).epsilon(2e-3));

  // 40 degrees ahead (+x): only the square's wedge ahead, 5 m x 2 (5 tan 20) / 2.
  sensor.hfov_deg = 40;
  s = stats(mesh, Pose::identity(), sensor, params);
  const double wedge_m2 = 25 * std::tan(20 * kDeg);
  CHECK(s.coverage_max_range_pct ==
        Approx(wedge_m2 / (40 * kDeg / 2 * 2500.0) * 100.0).epsilon(2e-3));
  // Turned to face -y, the sensor sees the wedge on that side: the same share.
  const ScanStatistics turned = stats(
      mesh,
      poseOf(Eigen::Quaterniond(Eigen::AngleAxisd(-std::numbers::pi / 2, Eigen::Vector3d::UnitZ())),
             Eigen::Vector3d::Zero()),
      sensor, params);
  CHECK(turned.coverage_max_range_pct == Approx(s.coverage_max_range_pct).epsilon(1e-3));
}

TEST_CASE("coverage counts ground seen twice once and is never above 100") {
  SensorInfo sensor;
  sensor.hfov_deg = 40;
  sensor.max_range_m = 50;
  StatisticsParams params;
  params.effective_range_drop = 0;
  // A 4 m square 3 m ahead, and the same square again 1 m above it (an
  // overhang over its floor): the summed projected area doubles, the
  // coverage does not.
  const Mesh one = flatSquare(4.0, 8, 3.0, -0.5);
  Mesh two = one;
  const auto n = static_cast<std::uint32_t>(one.vertices_s.size());
  for (const auto& v : one.vertices_s) two.vertices_s.push_back(v + Eigen::Vector3f(0, 0, 1));
  for (const auto& t : one.triangles) two.triangles.push_back({t[0] + n, t[1] + n, t[2] + n});
  const ScanStatistics a = stats(one, Pose::identity(), sensor, params);
  const ScanStatistics b = stats(two, Pose::identity(), sensor, params);
  CHECK(b.projected_area_m2 == Approx(2 * a.projected_area_m2));
  CHECK(b.coverage_max_range_pct == Approx(a.coverage_max_range_pct).epsilon(1e-12));
  CHECK(a.coverage_max_range_pct > 0);
  // Ground wider than the sector covers it whole: 100, not more.
  const Mesh wide = flatSquare(120.0, 60, -60.0, -0.5);
  const ScanStatistics w = stats(wide, Pose::identity(), sensor, params);
  CHECK(w.projected_area_m2 / (40 * kDeg / 2 * 2500.0) > 5);  // the old ratio: over 500 %
  CHECK(w.coverage_max_range_pct == 100.0);
  CHECK(w.coverage_pct <= 100.0);
}

TEST_CASE("a corner on a scan line counts once: a grid on the lines covers its exact area") {
  // A radius of 2048 m puts the 4096 lines on the half-metres, and every
  // corner of this 8 m x 8 m grid on one of them. A line through a corner
  // row counts the row above it only, so the top row adds no strip: 8 lines
  // of 8 m, where counting both ends gave 9 (72 m2, 12.5 % over).
  const Mesh grid = gridMesh(8, 8, [](int i, int j) {
    return Eigen::Vector3f(0.5f + static_cast<float>(i), -4.5f + static_cast<float>(j), -0.5f);
  });
  SensorInfo sensor;
  sensor.hfov_deg = 360;
  sensor.max_range_m = 2048;
  const ScanStatistics s = stats(grid, Pose::identity(), sensor);
  CHECK(s.coverage_max_range_pct ==
        Approx(64.0 / (std::numbers::pi * 2048.0 * 2048.0) * 100.0).epsilon(1e-4));
}

TEST_CASE("the statistics are the same bits on any number of threads") {
  // A checkerboard of rolling ground (cells meet at corners only, so every
  // cell's four sides count for coverage) with a copy lifted over part of
  // it, wound the other way: overlaps, folds and boundaries on many lines,
  // and two chunks of the histogram for the final mesh's statistics to run
  // before, beside or after.
  const auto rolling = [](int i, int j) {
    const double x = 2.0 + 0.1 * i, y = -5.0 + 0.1 * j;
    return Eigen::Vector3f(static_cast<float>(x), static_cast<float>(y),
                           static_cast<float>(-0.5 + 0.6 * std::sin(1.3 * x) * std::cos(0.9 * y)));
  };
  Mesh mesh = gridMesh(100, 100, rolling, [](int i, int j) { return (i + j) % 2 == 0; });
  const auto n = static_cast<std::uint32_t>(mesh.vertices_s.size());
  const std::size_t triangles = mesh.triangles.size();
  for (std::uint32_t v = 0; v < n; ++v)
    mesh.vertices_s.push_back(mesh.vertices_s[v] + Eigen::Vector3f(2.55f, 1.05f, 1.0f));
  for (std::size_t t = 0; t < triangles; ++t) {
    const auto& tri = mesh.triangles[t];
    mesh.triangles.push_back({tri[0] + n, tri[2] + n, tri[1] + n});
  }
  SensorInfo sensor;
  sensor.hfov_deg = 120;
  sensor.max_range_m = 12;
  const ScanStatistics one =
      ta::meshing::computeStatistics(mesh, mesh, Pose::identity(), sensor, {}, 1);
  REQUIRE(one.coverage_pct > 0);
  REQUIRE(one.coverage_max_range_pct > 0);
  for (const unsigned threads : {2u, 3u, 8u}) {
    const ScanStatistics many =
        ta::meshing::computeStatistics(mesh, mesh, Pose::identity(), sensor, {}, threads);
    CHECK(many.coverage_pct == one.coverage_pct);
    CHECK(many.coverage_max_range_pct == one.coverage_max_range_pct);
    CHECK(many == one);
  }
}

TEST_CASE("coverage is zero when no point is left for the effective range") {
  const Mesh mesh = flatSquare(1.0, 2, 1.0, -0.5);  // 9 vertices, fewer than the 100 dropped
  const ScanStatistics s = stats(mesh);
  CHECK(s.effective_range_m == 0.0);
  CHECK(s.coverage_pct == 0.0);
  CHECK(s.coverage_max_range_pct > 0.0);
}

TEST_CASE("slope histogram counts sum to the triangle count and area fractions to one") {
  const Mesh final_mesh = bumpyGround(16);
  const Mesh full = bumpyGround(48);
  for (const double bin : {5.0, 2.0, 30.0, 90.0}) {
    StatisticsParams params;
    params.slope_bin_deg = bin;
    const ScanStatistics s =
        ta::meshing::computeStatistics(final_mesh, full, Pose::identity(), {}, params);
    const auto bins = static_cast<std::size_t>(std::lround(90.0 / bin));
    for (const ta::meshing::SlopeHistogram* h : {&s.slope_histogram, &s.slope_histogram_full}) {
      CHECK(h->bin_deg == bin);
      REQUIRE(h->counts.size() == bins);
      REQUIRE(h->area_fraction.size() == bins);
      CHECK(sum(h->area_fraction) == Approx(1.0).epsilon(1e-12));
    }
    CHECK(sum(s.slope_histogram.counts) == final_mesh.triangleCount());
    CHECK(sum(s.slope_histogram_full.counts) == full.triangleCount());
  }
}

TEST_CASE("the slope histogram puts steeper triangles in higher bins") {
  // Two planes, 10 deg and 50 deg, side by side as separate patches.
  Mesh mesh = gridMesh(4, 4, [](int i, int j) {
    return Eigen::Vector3f(1.0f + i, static_cast<float>(j),
                           static_cast<float>(std::tan(10 * kDeg) * i));
  });
  const Mesh steep = gridMesh(4, 4, [](int i, int j) {
    return Eigen::Vector3f(1.0f + i, 10.0f + j, static_cast<float>(std::tan(50 * kDeg) * i));
  });
  const auto offset = static_cast<std::uint32_t>(mesh.vertexCount());
  mesh.vertices_s.insert(mesh.vertices_s.end(), steep.vertices_s.begin(), steep.vertices_s.end());
  for (auto t : steep.triangles)
    mesh.triangles.push_back({t[0] + offset, t[1] + offset, t[2] + offset});
  StatisticsParams params;
  params.slope_bin_deg = 15;
  const ScanStatistics s = stats(mesh, Pose::identity(), {}, params);
  CHECK(s.slope_histogram.counts == std::vector<std::uint32_t>{32, 0, 0, 32, 0, 0});
  const double flat_area = 16 / std::cos(10 * kDeg), steep_area = 16 / std::cos(50 * kDeg);
  CHECK(s.slope_histogram.area_fraction[0] == Approx(flat_area / (flat_area + steep_area)));
  CHECK(s.slope_histogram.area_fraction[3] == Approx(steep_area / (flat_area + steep_area)));
  CHECK(s.mean_slope_deg == Approx(30.0).margin(1e-4));
  CHECK(s.slope_std_deg == Approx(20.0).margin(1e-4));
  const double area_mean = (10 * flat_area + 50 * steep_area) / (flat_area + steep_area);
  CHECK(s.mean_slope_area_deg == Approx(area_mean).margin(1e-4));
}

TEST_CASE("a slope exactly on a bin edge lands in the bin above it") {
  Mesh mesh;
  // Normal (-1, 0, 1): 45 deg, and 5 deg bins start one at 45.
  mesh.vertices_s = {{1, 0, 0}, {2, 0, 1}, {1, 1, 0}};
  mesh.triangles = {{0, 1, 2}};
  const ScanStatistics s = stats(mesh);
  CHECK(s.mean_slope_deg == Approx(45.0).margin(1e-9));
  CHECK(s.slope_histogram.counts[9] == 1);
}

TEST_CASE("Vec3 arithmetic agrees with the Eigen expressions it stands for") {
  // scalar_vec3.hpp follows Eigen's order of operations, so with the
  // project's flags the two agree to the bit; the test asks only for
  // agreement within rounding (a build with fused multiply-adds may round
  // apart), which still catches a wrong sign, a swapped operand or a lost
  // term. Float vertices over a wide range of scales, and near-degenerate
  // triangles.
  std::mt19937 rng(23);
  std::uniform_real_distribution<float> coordinate(-50.f, 50.f);
  std::uniform_real_distribution<double> exponent(-10.0, 10.0);
  const Eigen::Matrix3d R = Eigen::Quaterniond(0.9, 0.1, -0.3, 0.2).normalized().toRotationMatrix();
  const auto close = [](double x, double y, double scale) {
    return std::abs(x - y) <= 1e-13 * scale;
  };
  int mismatches = 0;
  for (int k = 0; k < 200000; ++k) {
    const auto scale = static_cast<float>(std::exp2(exponent(rng)));
    const Eigen::Vector3f fa(coordinate(rng) * scale, coordinate(rng) * scale, coordinate(rng));
    const Eigen::Vector3f fb(coordinate(rng), coordinate(rng) * scale, coordinate(rng) * scale);
    const Eigen::Vector3f fc =
        k % 5 ? Eigen::Vector3f(coordinate(rng), coordinate(rng), coordinate(rng) * scale)
              : Eigen::Vector3f(fa + Eigen::Vector3f(1e-3f, 0, 0));
    const Eigen::Vector3d pa = fa.cast<double>(), pb = fb.cast<double>(), pc = fc.cast<double>();
    const ta::meshing::Vec3 a = ta::meshing::toVec3(fa), b = ta::meshing::toVec3(fb),
                            c = ta::meshing::toVec3(fc);
    const Eigen::Vector3d n = (pb - pa).cross(pc - pa), centroid = (pa + pb + pc) / 3.0;
    const ta::meshing::Vec3 m = ta::meshing::cross(b - a, c - a), m_centroid = (a + b + c) / 3.0;
    const double r = pa.norm();
    const Eigen::Vector3d dir = pa / r;
    const ta::meshing::Vec3 m_dir = a / ta::meshing::norm(a);
    const double row_dot = R(2, 0) * m.x + (R(2, 1) * m.y + R(2, 2) * m.z);
    const double cross_scale = (pb - pa).norm() * (pc - pa).norm();
    const double mixed_scale = cross_scale * centroid.norm();
    const bool same =
        close(n.x(), m.x, cross_scale) && close(n.y(), m.y, cross_scale) &&
        close(n.z(), m.z, cross_scale) && close(n.norm(), ta::meshing::norm(m), cross_scale) &&
        close(centroid.norm(), ta::meshing::norm(m_centroid), centroid.norm()) &&
        close(n.dot(centroid), ta::meshing::dot(m, m_centroid), mixed_scale) &&
        close((pb - pc).squaredNorm(), ta::meshing::squaredNorm(b - c), (pb - pc).squaredNorm()) &&
        close(R.row(2).dot(n), row_dot, cross_scale) && close(dir.x(), m_dir.x, 1) &&
        close(dir.y(), m_dir.y, 1) && close(dir.z(), m_dir.z, 1) &&
        close(r, ta::meshing::norm(a), r);
    mismatches += same ? 0 : 1;
  }
  CHECK(mismatches == 0);
}

TEST_CASE("every triangle lands in the bin of its own slope, for coarse and fine bins") {
  // Single triangles at slopes spread over [0, 90] deg, densest near flat
  // (where fine bins' edges crowd in cosine), each binned by its slope as
  // computed here from its float vertices; slopes within 1e-7 deg of an edge
  // are left out, where this acos and the binning's cosines may round apart.
  std::mt19937 rng(17);
  std::uniform_real_distribution<double> any(0.0, 90.0), flat(0.0, 3.0);
  Mesh mesh;
  std::vector<double> slope_deg;
  for (int k = 0; k < 4000; ++k) {
    const double s = (k % 2 ? any(rng) : flat(rng)) * kDeg;
    const Eigen::Vector3f a(2, 0, 0),
        b(static_cast<float>(2 + std::cos(s)), 0, static_cast<float>(std::sin(s)));
    const Eigen::Vector3f c(2, 1, 0);
    const Eigen::Vector3d n = (b - a).cast<double>().cross((c - a).cast<double>());
    const auto first = static_cast<std::uint32_t>(mesh.vertices_s.size());
    mesh.vertices_s.insert(mesh.vertices_s.end(), {a, b, c});
    mesh.triangles.push_back({first, first + 1, first + 2});
    slope_deg.push_back(std::acos(std::min(1.0, std::abs(n.z()) / n.norm())) / kDeg);
  }
  for (const double bin : {5.0, 1.0, 0.5, 0.1, 0.01}) {
    StatisticsParams params;
    params.slope_bin_deg = bin;
    const auto bins = static_cast<std::size_t>(std::lround(90.0 / bin));
    std::vector<std::uint32_t> expected(bins, 0);
    Mesh clear;
    clear.vertices_s = mesh.vertices_s;
    for (std::size_t t = 0; t < mesh.triangles.size(); ++t) {
      const double edges_below = std::floor(slope_deg[t] / bin);
      const double nearest_edge = std::round(slope_deg[t] / bin) * bin;
      if (std::abs(slope_deg[t] - nearest_edge) < 1e-7) continue;
      ++expected[std::min(bins - 1, static_cast<std::size_t>(edges_below))];
      clear.triangles.push_back(mesh.triangles[t]);
    }
    INFO("bin " << bin << " deg, " << clear.triangleCount() << " triangles");
    const ScanStatistics st =
        ta::meshing::computeStatistics(clear, clear, Pose::identity(), {}, params, 2);
    CHECK(st.slope_histogram.counts == expected);
    CHECK(st.slope_histogram_full.counts == expected);
  }
}

TEST_CASE("a vertical wall has slope 90 in the last bin") {
  // A wall 5 m ahead, facing the sensor, 4 m wide and 3 m tall.
  const Mesh wall = gridMesh(
      8, 6, [](int i, int j) { return Eigen::Vector3f(5.0f, -2.0f + 0.5f * i, -0.5f + 0.5f * j); });
  const ScanStatistics s = stats(wall);
  CHECK(s.mean_slope_deg == Approx(90.0).margin(1e-9));
  CHECK(s.mean_slope_area_deg == Approx(90.0).margin(1e-9));
  CHECK(s.slope_histogram.counts.back() == wall.triangleCount());
  CHECK(s.slope_histogram.area_fraction.back() == Approx(1.0));
  CHECK(s.total_area_m2 == Approx(12.0));
  CHECK(s.projected_area_m2 == Approx(0.0).margin(1e-9));
}

TEST_CASE("the roof of a tunnel counts as flat") {
  // Wound clockwise seen from above: the normal points down, as under a roof.
  Mesh roof;
  roof.vertices_s = {{1, 0, 2}, {2, 0, 2}, {2, 1, 2}};
  roof.triangles = {{0, 2, 1}};
  CHECK(stats(roof).mean_slope_deg == Approx(0.0).margin(1e-9));
}

TEST_CASE("max elevation is measured from the rover's ground under the sensor") {
  // The sensor is 2 m up in W on a 0.5 m mast: the ground is at 1.5 m. The
  // patch rises from the ground (z_s = -0.5) to 1.1 m above it.
  const Mesh mesh = gridMesh(
      10, 4, [](int i, int j) { return Eigen::Vector3f(1.0f + i, -2.0f + j, -0.5f + 0.11f * i); });
  const Pose pose = poseOf(Eigen::Quaterniond::Identity(), Eigen::Vector3d(3.0, 4.0, 2.0));
  ScanStatistics s = stats(mesh, pose);
  CHECK(s.max_elevation_m == Approx(1.1).epsilon(1e-6));
  CHECK(s.relief_m == Approx(1.1).epsilon(1e-6));
  SensorInfo tall;
  tall.mast_height_m = 1.5;
  s = stats(mesh, pose, tall);
  CHECK(s.max_elevation_m == Approx(2.1).epsilon(1e-6));
}

TEST_CASE("degenerate triangles count as triangles but carry no area weight") {
  Mesh mesh = flatSquare(4.0, 4, 1.0, -0.5);  // 32 flat triangles
  const auto n = static_cast<std::uint32_t>(mesh.vertexCount());
  // Three collinear points on a line rising at 45 degrees, and a triangle
  // that names one vertex twice.
  mesh.vertices_s.insert(mesh.vertices_s.end(), {{1, 0, 0}, {2, 0, 1}, {3, 0, 2}});
  mesh.triangles.push_back({n, n + 1, n + 2});
  mesh.triangles.push_back({0, 0, 1});
  const ScanStatistics s = stats(mesh);
  CHECK(sum(s.slope_histogram.counts) == 34);
  // The collinear one takes its line's inclination, the repeated-vertex one
  // its flat edge's.
  CHECK(s.slope_histogram.counts[9] == 1);
  CHECK(s.slope_histogram.counts[0] == 33);
  CHECK(s.mean_slope_deg == Approx(45.0 / 34).margin(1e-9));
  CHECK(s.mean_slope_area_deg == Approx(0.0).margin(1e-9));
  CHECK(s.slope_histogram.area_fraction[0] == Approx(1.0));
  CHECK(s.slope_histogram.area_fraction[9] == 0.0);
  CHECK(s.total_area_m2 == Approx(16.0).epsilon(1e-6));
  CHECK(std::isfinite(s.slope_std_deg));
}

TEST_CASE("an empty mesh has zero statistics and empty bins") {
  const ScanStatistics s = stats(Mesh{});
  CHECK(s.total_area_m2 == 0.0);
  CHECK(s.perimeter_m == 0.0);
  CHECK(s.mean_slope_deg == 0.0);
  CHECK(s.slope_std_area_deg == 0.0);
  CHECK(s.effective_range_m == 0.0);
  CHECK(s.coverage_pct == 0.0);
  CHECK(s.relief_m == 0.0);
  CHECK(s.slope_histogram.counts == std::vector<std::uint32_t>(18, 0));
  CHECK(s.slope_histogram.area_fraction == std::vector<double>(18, 0.0));
}

TEST_CASE("the meshing report JSON holds every statistic and count under its field name") {
  ta::meshing::MeshedScan meshed;
  meshed.full_resolution = bumpyGround(8);
  meshed.mesh = bumpyGround(4);
  meshed.statistics =
      ta::meshing::computeStatistics(meshed.mesh, meshed.full_resolution, Pose::identity(), {}, {});
  meshed.statistics.effective_range_m = 28.6;
  meshed.report.triangulation.input_points = 1000;
  meshed.report.triangulation.dropped_beyond_range = 7;
  meshed.report.triangulation.full_circle = true;
  meshed.report.shadow.removed_incidence = 12;
  meshed.report.shadow.angular_spacing_rad = 0.002;
  meshed.report.decimation.vertices_before = 81;
  meshed.report.decimation.vertices_after = 25;
  meshed.report.decimation.triangles_before = 128;
  meshed.report.decimation.triangles_after = 32;
  meshed.report.decimation.achieved_ratio = 1 - 25.0 / 81;
  meshed.report.decimation.bound_m = 0.015;
  meshed.report.decimation.measured_max_error_m = 0.0123;
  meshed.report.decimation.stopped_by_bound = true;
  meshed.report.decimation.surface_error_proven_m = 0.0111;
  meshed.report.decimation.surface_error_attained_m = 0.0109;
  meshed.report.decimation.surface_triangles_unproven = 2;
  meshed.report.stages = {
      {"triangulate", 0.01}, {"shadow", 0.002}, {"decimate", 0.03}, {"statistics", 0.001}};
  meshed.report.total_seconds = 0.043;

  const nlohmann::json j = nlohmann::json::parse(ta::formats::meshingReportJson(meshed));
  const auto& st = j.at("statistics");
  for (const ta::meshing::StatisticField& f : ta::meshing::kStatisticFields) {
    INFO(f.name);
    CHECK(st.at(std::string(f.name)).get<double>() == meshed.statistics.*f.member);
  }
  CHECK(st.at("effective_range_m").get<double>() == 28.6);
  CHECK(st.at("mean_slope_deg").get<double>() == meshed.statistics.mean_slope_deg);
  CHECK(st.at("perimeter_m").get<double>() == meshed.statistics.perimeter_m);
  for (const char* key : {"slope_histogram", "slope_histogram_full"}) {
    INFO(key);
    const auto& h = st.at(key);
    CHECK(h.at("bin_deg").get<double>() == 5.0);
    CHECK(h.at("counts").size() == 18);
    CHECK(h.at("area_fraction").size() == 18);
  }
  CHECK(st.at("slope_histogram").at("counts").get<std::vector<std::uint32_t>>() ==
        meshed.statistics.slope_histogram.counts);
  CHECK(st.at("slope_histogram_full").at("counts").get<std::vector<std::uint32_t>>() ==
        meshed.statistics.slope_histogram_full.counts);

  const auto& counts = j.at("counts");
  CHECK(counts.at("input_points").get<int>() == 1000);
  CHECK(counts.at("retained_points").get<std::size_t>() == meshed.full_resolution.vertexCount());
  CHECK(counts.at("vertices_before").get<int>() == 81);
  CHECK(counts.at("vertices_after").get<int>() == 25);
  CHECK(counts.at("triangles_before").get<int>() == 128);
  CHECK(counts.at("triangles_after").get<int>() == 32);
  CHECK(counts.at("achieved_ratio").get<double>() == meshed.report.decimation.achieved_ratio);
  CHECK(counts.at("measured_max_error_m").get<double>() == 0.0123);
  CHECK(counts.at("bound_m").get<double>() == 0.015);
  // The bound both ways, under the atlas's names.
  CHECK(counts.at("point_error_m").get<double>() == 0.0123);
  CHECK(counts.at("surface_error_m").get<double>() == 0.0111);

  CHECK(j.at("triangulation").at("dropped_beyond_range").get<int>() == 7);
  CHECK(j.at("triangulation").at("full_circle").get<bool>());
  for (const char* key : {"input_points", "dropped_non_finite", "dropped_zero_range",
                          "merged_duplicates", "vertices", "triangles"}) {
    INFO(key);
    CHECK(j.at("triangulation").contains(key));
  }
  CHECK(j.at("shadow").at("removed_incidence").get<int>() == 12);
  CHECK(j.at("shadow").at("angular_spacing_rad").get<double>() == 0.002);
  for (const char* key : {"triangles_before", "removed_range_jump", "removed_size",
                          "triangles_after", "vertices_dropped"}) {
    INFO(key);
    CHECK(j.at("shadow").contains(key));
  }
  CHECK(j.at("decimation").at("stopped_by_bound").get<bool>());
  CHECK(j.at("decimation").at("measured_max_error_m").get<double>() == 0.0123);
  CHECK(j.at("decimation").at("surface_error_proven_m").get<double>() == 0.0111);
  CHECK(j.at("decimation").at("surface_error_attained_m").get<double>() == 0.0109);
  CHECK(j.at("decimation").at("surface_triangles_unproven").get<int>() == 2);

  REQUIRE(j.at("stages").size() == 4);
  CHECK(j.at("stages")[2].at("stage") == "decimate");
  CHECK(j.at("stages")[2].at("seconds").get<double>() == 0.03);
  CHECK(j.at("total_seconds").get<double>() == 0.043);
}

TEST_CASE("numbers that are not finite are written to the report as null") {
  ta::meshing::MeshedScan meshed;
  meshed.statistics.mean_slope_deg = std::numeric_limits<double>::quiet_NaN();
  meshed.statistics.slope_histogram.area_fraction = {std::numeric_limits<double>::quiet_NaN()};
  meshed.report.decimation.measured_max_error_m = std::numeric_limits<double>::infinity();
  meshed.report.total_seconds = -std::numeric_limits<double>::infinity();
  const nlohmann::json j = nlohmann::json::parse(ta::formats::meshingReportJson(meshed));
  CHECK(j.at("statistics").at("mean_slope_deg").is_null());
  CHECK(j.at("statistics").at("slope_histogram").at("area_fraction")[0].is_null());
  CHECK(j.at("counts").at("measured_max_error_m").is_null());
  CHECK(j.at("decimation").at("measured_max_error_m").is_null());
  CHECK(j.at("total_seconds").is_null());
  CHECK(j.at("statistics").at("relief_m").get<double>() == 0.0);
}

TEST_CASE("without the surface proof the report says direction (b) is unknown with null") {
  ta::meshing::MeshedScan meshed;
  meshed.report.decimation.measured_max_error_m = 0.0123;
  const nlohmann::json j = nlohmann::json::parse(ta::formats::meshingReportJson(meshed));
  CHECK(j.at("counts").at("point_error_m").get<double>() == 0.0123);
  CHECK(j.at("counts").at("surface_error_m").is_null());
  for (const char* key : {"surface_error_proven_m", "surface_error_attained_m",
                          "surface_triangles_unproven", "surface_proof_seconds"}) {
    INFO(key);
    CHECK(j.at("decimation").at(key).is_null());
  }
}

TEST_CASE("the report JSON lists the statistics in the table's order, then the two histograms") {
  ta::meshing::MeshedScan meshed;
  meshed.full_resolution = bumpyGround(4);
  meshed.mesh = bumpyGround(4);
  meshed.statistics =
      ta::meshing::computeStatistics(meshed.mesh, meshed.full_resolution, Pose::identity(), {}, {});
  const auto j = nlohmann::ordered_json::parse(ta::formats::meshingReportJson(meshed));
  std::vector<std::string> keys;
  for (const auto& [key, value] : j.at("statistics").items()) keys.push_back(key);
  std::vector<std::string> expected;
  for (const ta::meshing::StatisticField& f : ta::meshing::kStatisticFields) {
    expected.emplace_back(f.name);
  }
  expected.insert(expected.end(), {"slope_histogram", "slope_histogram_full"});
  CHECK(keys == expected);
}
