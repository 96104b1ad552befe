#include "ta/meshing/pipeline.hpp"

// Adversarial and randomized input to meshScan. The server runs meshScan on
// clouds that clients send, so every case ends in one of two ways, both
// checked in full (robustness_support.hpp): a sound mesh or a clean Error
// whose `where` names a stage.

#include <catch2/catch.hpp>

#include "meshing/robustness_support.hpp"

using namespace ta::test::robustness;

// --- meshScan ----------------------------------------------------------------

TEST_CASE("points with huge coordinates are cropped as beyond range and never reach the mesh") {
  const std::vector<V3f> huge = {{1e30f, 0, 0},          {FLT_MAX, FLT_MAX, FLT_MAX},
                                 {-FLT_MAX, 0, 0},       {0, 0, -1e30f},
                                 {1e30f, 1e-30f, 1e30f}, {FLT_MAX, -FLT_MAX, 0},
                                 {0, FLT_MAX, 1.0f},     {-1e30f, -1e30f, -1e30f},
                                 {3e19f, 3e19f, 3e19f},  {1e5f, 0, 0}};
  ta::Scan scan = scanOf(bumpyRaster());
  const std::size_t surface = scan.cloud.size();
  for (std::size_t k = 0; k < huge.size(); ++k) {
    scan.cloud.points_s.insert(scan.cloud.points_s.begin() + static_cast<std::ptrdiff_t>(k * 97),
                               huge[k]);
  }
  const ta::meshing::MeshedScan meshed = meshOk(scan);
  CHECK(meshed.report.triangulation.dropped_beyond_range == huge.size());
  CHECK(meshed.report.triangulation.vertices == surface);

  // The crop parameter's own limit (1e6 m) does not let them through either:
  // the sensor's max range (at most 10 km) still applies.
  ta::meshing::MeshingParams far;
  far.crop.max_range_m = 1e6;
  scan.meta.sensor.max_range_m = 10000;
  const ta::meshing::MeshedScan wide = meshOk(scan, far);
  CHECK(wide.report.triangulation.dropped_beyond_range == huge.size());

  // Only huge points: nothing usable.
  requireError(scanOf(huge), {"crop"});
}

TEST_CASE("a scan of a surface 9 km away meshes within the bound") {
  ta::Scan scan =
      scanOf(raster(2 * kDeg, -2 * kDeg, 2 * kDeg, -2 * kDeg, 0.1 * kDeg, [](double az, double el) {
        return 9000.0 + 5.0 * std::sin(40 * az) * std::cos(30 * el);
      }));
  scan.meta.sensor.max_range_m = 10000;
  ta::meshing::MeshingParams params;
  params.crop.max_range_m = 10000;
  const ta::meshing::MeshedScan meshed = meshOk(scan, params);
  CHECK(meshed.report.triangulation.dropped_beyond_range == 0);
  CHECK(meshed.full_resolution.vertexCount() > 1000);
}

TEST_CASE(
    "denormal coordinates are dropped as zero range and do not disturb the points around them") {
  const float tiny = std::numeric_limits<float>::denorm_min();
  const std::vector<V3f> denormal = {{tiny, 0, 0},    {tiny, tiny, tiny},       {-tiny, 1e-39f, 0},
                                     {0, 0, -1e-40f}, {1e-38f, 1e-38f, 1e-38f}, {FLT_MIN, 0, 0}};
  ta::Scan scan = scanOf(bumpyRaster());
  // Denormal components in points that are otherwise fine: the centre row
  // and column of the raster (elevation 0, azimuth 0) get them in z and y.
  std::size_t touched = 0;
  for (auto& p : scan.cloud.points_s) {
    if (std::abs(p.z()) < 1e-4f) {
      p.z() = (touched++ % 2) ? tiny : -1e-40f;
    }
    if (std::abs(p.y()) < 1e-4f) p.y() = 1e-39f;
  }
  REQUIRE(touched > 10);
  scan.cloud.points_s.insert(scan.cloud.points_s.end(), denormal.begin(), denormal.end());
  const ta::meshing::MeshedScan meshed = meshOk(scan);
  CHECK(meshed.report.triangulation.dropped_zero_range == denormal.size());

  requireError(scanOf(denormal), {"crop"});
}

TEST_CASE("points exactly at max range are kept and points just beyond it are dropped") {
  // Every integer point at exactly 50 m in front of the sensor (65 of them):
  // the range the crop computes from them is exactly 50.
  std::vector<V3f> sphere;
  for (int x = 1; x <= 50; ++x) {
    for (int y = -50; y <= 50; ++y) {
      for (int z = -50; z <= 50; ++z) {
        if (x * x + y * y + z * z == 2500) {
          sphere.emplace_back(static_cast<float>(x), static_cast<float>(y), static_cast<float>(z));
        }
      }
    }
  }
  REQUIRE(sphere.size() == 65);
  ta::Scan scan = scanOf(sphere);
  // Just beyond 50 m, in directions of their own.
  const float beyond = std::nextafter(50.0f, 100.0f);
  scan.cloud.points_s.push_back({beyond * 0.6f, beyond * 0.8f, 0});
  scan.cloud.points_s.push_back(polar(0.3, 0.2, 50.0 * (1 + 1e-6)));
  scan.cloud.points_s.push_back({0, 0, -beyond});
  const ta::meshing::MeshedScan meshed = meshOk(scan);
  CHECK(meshed.report.triangulation.dropped_beyond_range == 3);
  CHECK(meshed.report.triangulation.merged_duplicates == 0);
  CHECK(meshed.report.triangulation.vertices == sphere.size());

  // The same boundary, with a cut just under the farthest point of a raster.
  ta::Scan ground = scanOf(groundRaster());
  double farthest = 0;
  for (const auto& p : ground.cloud.points_s)
    farthest = std::max(farthest, p.cast<double>().norm());
  std::size_t at_farthest = 0;
  for (const auto& p : ground.cloud.points_s) at_farthest += p.cast<double>().norm() == farthest;
  ta::meshing::MeshingParams at;
  at.crop.max_range_m = farthest;
  CHECK(meshOk(ground, at).report.triangulation.dropped_beyond_range == 0);
  ta::meshing::MeshingParams under;
  under.crop.max_range_m = std::nextafter(farthest, 0.0);
  CHECK(meshOk(ground, under).report.triangulation.dropped_beyond_range == at_farthest);
  // And through the sensor's max range rather than the crop parameter.
  ground.meta.sensor.max_range_m = std::nextafter(farthest, 0.0);
  CHECK(meshOk(ground).report.triangulation.dropped_beyond_range == at_farthest);
}

TEST_CASE("points in only two or three directions give a clean error or a single triangle") {
  const V3 dirs[] = {V3(1, 0.1, 0.1).normalized(), V3(1, -0.1, 0.1).normalized(),
                     V3(1, 0, -0.1).normalized()};
  std::vector<V3f> two, three;
  for (int k = 1; k <= 490; ++k) {
    const double range = 0.1 * k;  // 0.1 to 49 m, each direction's nearest first
    for (int d = 0; d < 2; ++d) two.push_back((range * dirs[d]).cast<float>());
    for (int d = 0; d < 3; ++d) three.push_back((range * dirs[d]).cast<float>());
  }
  requireError(scanOf(two), {"crop"});

  const ta::meshing::MeshedScan meshed = meshOk(scanOf(three));
  CHECK(meshed.report.triangulation.merged_duplicates == three.size() - 3);
  CHECK(meshed.mesh.triangleCount() == 1);
  CHECK(meshed.mesh.vertexCount() == 3);
  // The first point of each direction in input order is the one kept: the nearest.
  for (const auto& v : meshed.mesh.vertices_s) CHECK(v.norm() == Approx(0.1).epsilon(1e-6));

  // Three directions on one elevation are collinear in angular space.
  std::vector<V3f> flat;
  for (int k = 1; k <= 300; ++k) {
    for (const double az : {-0.2, 0.0, 0.2}) flat.push_back(polar(az, 0.0, 0.1 * k));
  }
  requireError(scanOf(flat), {"triangulate"});
}

TEST_CASE("many exact duplicates mixed with a few distinct points are merged away") {
  // 3000 copies of one point among five distinct ones.
  std::vector<V3f> points;
  const std::vector<V3f> distinct = {polar(0.1, 0.1, 5), polar(-0.1, 0.1, 5), polar(0.1, -0.1, 5),
                                     polar(-0.1, -0.1, 5), polar(0.0, 0.15, 5)};
  for (int k = 0; k < 3000; ++k) {
    points.push_back({5, 0, 0});
    if (k % 600 == 0) points.push_back(distinct[static_cast<std::size_t>(k / 600)]);
  }
  const ta::meshing::MeshedScan few = meshOk(scanOf(points));
  CHECK(few.report.triangulation.merged_duplicates == 2999);
  CHECK(few.full_resolution.vertexCount() == 6);

  // Copies of one point and one other: nothing to triangulate.
  std::vector<V3f> pair(2000, V3f(5, 0, 0));
  pair.push_back({5, 1, 1});
  requireError(scanOf(pair), {"crop"});
  requireError(scanOf(std::vector<V3f>(3000, V3f(1, 2, 3))), {"crop"});

  // Every raster point three times, shuffled: the same mesh as the raster.
  const std::vector<V3f> ground = groundRaster();
  std::vector<V3f> tripled;
  for (int copy = 0; copy < 3; ++copy) tripled.insert(tripled.end(), ground.begin(), ground.end());
  std::mt19937 rng(11);
  for (std::size_t i = tripled.size(); i > 1; --i) std::swap(tripled[i - 1], tripled[rng() % i]);
  const ta::meshing::MeshedScan once = meshOk(scanOf(ground));
  const ta::meshing::MeshedScan thrice = meshOk(scanOf(tripled));
  CHECK(thrice.report.triangulation.merged_duplicates == 2 * ground.size());
  CHECK(thrice.full_resolution.vertexCount() == once.full_resolution.vertexCount());
  CHECK(thrice.full_resolution.triangleCount() == once.full_resolution.triangleCount());
  CHECK(verticesNotIn(thrice.full_resolution, once.full_resolution.vertices_s) == 0);
}

TEST_CASE(
    "directions just outside the duplicate tolerance stay distinct and mesh within the bound") {
  // Pairs of points 1.5 and 0.5 tolerances apart at different ranges: one
  // of each close pair merges, the others are tiny slivers with range jumps.
  std::vector<V3f> points = bumpyRaster();
  const std::size_t n = points.size();
  for (std::size_t i = 0; i < n; i += 7) {
    const V3 p = points[i].cast<double>();
    const double az = std::atan2(p.y(), p.x()), el = std::atan2(p.z(), std::hypot(p.x(), p.y()));
    points.push_back(polar(az + 1.5e-6, el, p.norm() * 1.3));
    points.push_back(polar(az, el - 0.5e-6, p.norm() * 0.7));
  }
  const ta::meshing::MeshedScan meshed = meshOk(scanOf(points));
  CHECK(meshed.report.triangulation.merged_duplicates >= (n + 6) / 7);

  // The tolerance at its limit (0.01 rad, above the 0.5 deg raster spacing).
  ta::meshing::MeshingParams coarse;
  coarse.crop.duplicate_angle_rad = 0.01;
  meshChecked(scanOf(bumpyRaster()), coarse);
}

TEST_CASE("points all on one great circle through the sensor leave no surface") {
  // Tilted great circles, over 120 deg and over the full circle, at random ranges.
  std::mt19937 rng(5);
  for (const double tilt_deg : {0.0, 30.0, 60.0, 89.0, 90.0}) {
    for (const double span_deg : {120.0, 360.0}) {
      INFO("tilt " << tilt_deg << " span " << span_deg);
      const V3 e1(1, 0, 0), e2(0, std::cos(tilt_deg * kDeg), std::sin(tilt_deg * kDeg));
      std::vector<V3f> points;
      for (int k = 0; k < 720; ++k) {
        const double t = (-0.5 * span_deg + span_deg * k / 720.0) * kDeg;
        points.push_back(
            ((1 + 40 * uniform01(rng)) * (std::cos(t) * e1 + std::sin(t) * e2)).cast<float>());
      }
      requireError(scanOf(points), {"triangulate", "shadow"});
    }
  }
  // A meridian (one azimuth, every elevation) is a line in angular space.
  std::vector<V3f> meridian;
  for (int k = -89; k <= 89; ++k) meridian.push_back(polar(0.7, k * kDeg, 10));
  requireError(scanOf(meridian), {"triangulate"});
}

TEST_CASE("a scan looking backwards meshes like the same scan looking forwards") {
  // The forward scan turned by 180 deg about z: negation is exact, and the
  // raster's centre column has y = +0 and -0 on the seam at azimuth +-pi.
  const std::vector<V3f> forward = bumpyRaster();
  std::vector<V3f> backward;
  for (const auto& p : forward) backward.push_back({-p.x(), -p.y(), p.z()});
  std::size_t on_seam = 0;
  for (auto& p : backward) {
    if (p.y() == 0) p.y() = (on_seam++ % 2) ? 0.0f : -0.0f;
  }
  REQUIRE(on_seam > 10);
  const ta::meshing::MeshedScan f = meshOk(scanOf(forward));
  const ta::meshing::MeshedScan b = meshOk(scanOf(backward));
  CHECK_FALSE(b.report.triangulation.full_circle);
  CHECK(b.full_resolution.vertexCount() == f.full_resolution.vertexCount());
  CHECK(b.full_resolution.triangleCount() == f.full_resolution.triangleCount());
  CHECK(b.statistics.total_area_m2 == Approx(f.statistics.total_area_m2).epsilon(0.02));
}

TEST_CASE("points straight up and straight down mesh without folds") {
  // A raster from the nadir to the zenith: its top and bottom rows are one
  // direction each (the pole), with as many azimuths as the row has columns.
  std::vector<V3f> points =
      raster(30 * kDeg, -30 * kDeg, 90 * kDeg, -90 * kDeg, 2 * kDeg,
             [](double az, double el) { return 8.0 + std::sin(3 * az) + std::cos(2 * el); });
  points.push_back({0, 0, 6});
  points.push_back({0, 0, -6});
  points.push_back({0, 0, 40});
  meshChecked(scanOf(points));

  // The poles alone, with a ring around each.
  std::vector<V3f> poles = {{0, 0, 5}, {0, 0, -5}};
  for (int k = 0; k < 36; ++k) {
    poles.push_back(polar(k * 10 * kDeg, 80 * kDeg, 5));
    poles.push_back(polar(k * 10 * kDeg, -80 * kDeg, 5));
  }
  meshChecked(scanOf(poles));

  // Points behind the sensor and straight up or down, at once.
  std::vector<V3f> behind = raster(200 * kDeg, 160 * kDeg, 89.9 * kDeg, 60 * kDeg, 1 * kDeg,
                                   [](double, double el) { return 3.0 / std::sin(el); });
  behind.push_back({0, 0, 3});
  behind.push_back({-1e-7f, 0, 3});
  behind.push_back({-1e-7f, -0.0f, 3});
  meshChecked(scanOf(behind));
}

TEST_CASE("a 360 deg scan with a gap just under 30 deg is a full circle and one just over is not") {
  for (const double gap_deg : {29.9, 30.1}) {
    for (const double gap_center_deg : {180.0, 0.0, 97.0}) {
      INFO("gap " << gap_deg << " deg centred at " << gap_center_deg << " deg");
      // A vertical cylinder 5 m around the sensor, 2 deg raster, with the gap.
      const double first = (gap_center_deg + 0.5 * gap_deg) * kDeg;
      const double span = (360.0 - gap_deg) * kDeg;
      const int columns = 166;
      std::vector<V3f> points;
      for (int r = 0; r <= 20; ++r) {
        const double el = (20.0 - 2.0 * r) * kDeg;
        for (int c = 0; c < columns; ++c) {
          const double az = first + span * c / (columns - 1);
          points.push_back(polar(az, el, 5.0 / std::cos(el)));
        }
      }
      ta::Scan scan = scanOf(points);
      scan.meta.sensor.hfov_deg = 360;
      const ta::meshing::MeshedScan meshed = meshOk(scan);
      CHECK(meshed.report.triangulation.full_circle == (gap_deg < 30));
      // Nothing bridges the gap.
      double widest = 0;
      for (const auto& t : meshed.full_resolution.triangles) {
        for (int e = 0; e < 3; ++e) {
          const V3 a = meshed.full_resolution.vertices_s[t[e]].cast<double>();
          const V3 b = meshed.full_resolution.vertices_s[t[(e + 1) % 3]].cast<double>();
          widest = std::max(widest, std::atan2(a.cross(b).norm(), a.dot(b)));
        }
      }
      CHECK(widest < 15 * kDeg);
    }
  }
}

TEST_CASE("random clouds of uniform directions and ranges mesh within the bound or fail cleanly") {
  for (const unsigned seed : {1u, 2u, 3u}) {
    INFO("seed " << seed);
    std::mt19937 rng(seed);
    std::vector<V3f> points;
    for (int k = 0; k < 2000; ++k) {
      points.push_back((randomDirection(rng) * (0.5 + 49.5 * uniform01(rng))).cast<float>());
    }
    ta::Scan scan = scanOf(points);
    scan.meta.sensor.hfov_deg = 360;
    meshChecked(scan);
    // A rough surface: a 40 deg field at ranges uniform in [10, 11] m.
    std::vector<V3f> field;
    for (int k = 0; k < 2000; ++k) {
      const double az = (uniform01(rng) - 0.5) * 40 * kDeg, el = (uniform01(rng) - 0.5) * 40 * kDeg;
      field.push_back(polar(az, el, 10 + uniform01(rng)));
    }
    meshChecked(scanOf(field));
    // The same directions at a smooth range: that one must mesh.
    for (auto& p : field) p = (p.cast<double>().normalized() * 10.0).cast<float>();
    meshOk(scanOf(field));
  }
}

TEST_CASE(
    "a raster with random points and a block removed meshes within the bound and keeps the hole") {
  const std::vector<V3f> ground = groundRaster();
  std::mt19937 rng(17);
  std::vector<V3f> holes;
  for (const auto& p : ground) {
    if (uniform01(rng) >= 0.3) holes.push_back(p);
  }
  meshOk(scanOf(holes));

  // A block of 8 x 8 raster cells in the middle.
  std::vector<V3f> block;
  for (const auto& p : ground) {
    const V3 d = p.cast<double>();
    const double az = std::atan2(d.y(), d.x()), el = std::atan2(d.z(), std::hypot(d.x(), d.y()));
    if (std::abs(az) < 4.5 * kDeg && std::abs(el + 25 * kDeg) < 4.5 * kDeg) continue;
    block.push_back(p);
  }
  REQUIRE(block.size() + 40 < ground.size());
  const ta::meshing::MeshedScan whole = meshOk(scanOf(ground));
  const ta::meshing::MeshedScan holed = meshOk(scanOf(block));
  CHECK(holed.statistics.perimeter_m > whole.statistics.perimeter_m + 0.2);
  CHECK(holed.statistics.total_area_m2 < whole.statistics.total_area_m2);
}

TEST_CASE("a raster with spikes loses the spikes and keeps the bound") {
  std::vector<V3f> points = groundRaster();
  std::vector<V3f> spikes;
  std::size_t k = 0;
  for (auto& p : points) {
    // Isolated points, no two adjacent (37 apart in a raster of 41 columns).
    if (k++ % 37 != 18) continue;
    const double factor = (k % 2) ? 10.0 : 0.1;
    p = (p.cast<double>() * factor).cast<float>();
    spikes.push_back(p);
  }
  REQUIRE(spikes.size() > 30);
  // And spikes past the max range, which the crop drops.
  points.push_back(polar(0.01, -0.3, 1e4));
  points.push_back(polar(-0.01, -0.3, 60));
  const ta::meshing::MeshedScan meshed = meshOk(scanOf(points));
  CHECK(meshed.report.triangulation.dropped_beyond_range == 2);
  CHECK(meshed.report.shadow.removed_range_jump > 0);
  // A spike has only range-jump triangles, so it is no vertex at all.
  std::set<Key> kept;
  for (const auto& v : meshed.full_resolution.vertices_s) kept.insert(keyOf(v));
  std::size_t spikes_kept = 0;
  for (const auto& s : spikes) spikes_kept += kept.count(keyOf(s));
  CHECK(spikes_kept == 0);
}

TEST_CASE("very small clouds of 3, 4 and 5 points mesh or fail cleanly") {
  // A triangle, a square and a square with its centre, on the plane x = 5.
  const ta::meshing::MeshedScan three =
      meshOk(scanOf({{5, -0.5f, -0.5f}, {5, 0.5f, -0.5f}, {5, 0, 0.5f}}));
  CHECK(three.mesh.triangleCount() == 1);
  CHECK(three.mesh.vertexCount() == 3);
  CHECK(three.report.decimation.stopped_by_bound);

  const std::vector<V3f> square = {
      {5, -0.5f, -0.5f}, {5, 0.5f, -0.5f}, {5, 0.5f, 0.5f}, {5, -0.5f, 0.5f}};
  const ta::meshing::MeshedScan four = meshOk(scanOf(square));
  CHECK(four.mesh.triangleCount() == 2);
  CHECK(four.mesh.vertexCount() == 4);

  std::vector<V3f> centred = square;
  centred.push_back({5, 0, 0});
  const ta::meshing::MeshedScan five = meshOk(scanOf(centred));
  CHECK(five.full_resolution.triangleCount() == 4);
  // The centre lies on the plane of the square: it goes, the corners stay.
  CHECK(five.mesh.vertexCount() == 4);
  CHECK(five.mesh.triangleCount() == 2);
  CHECK(five.statistics.total_area_m2 == Approx(1.0).epsilon(1e-6));

  requireError(scanOf({{5, 0, 0}, {5, 1, 0}, {5, 2, 0}}), {"triangulate"});  // one elevation
  requireError(scanOf({{5, 0, 0}, {10, 0, 0}, {5, 1, 1}}), {"crop"});        // one direction twice
  requireError(scanOf({{5, 0, 0}, {kNaN, 1, 1}, {5, kInf, 1}, {5, 1, 1}}), {"crop"});
  requireError(scanOf({}), {"crop"});
  requireError(scanOf({{5, 0, 0}}), {"crop"});
  // Five points, four of them in one direction at different ranges.
  meshChecked(scanOf({{5, 0, 0}, {6, 0, 0}, {7, 0, 0}, {5, 1, 1}, {5, -1, 1}}));
}

TEST_CASE("identical ranges on a sphere around the sensor mesh as a closed ball within the bound") {
  // A Fibonacci sphere of 3000 directions at 10 m, plus the two poles.
  std::vector<V3f> points = {{0, 0, 10}, {0, 0, -10}};
  const int n = 3000;
  const double golden = kPi * (3 - std::sqrt(5.0));
  for (int k = 0; k < n; ++k) {
    const double z = 1 - (k + 0.5) * 2.0 / n;
    const double s = std::sqrt(1 - z * z);
    points.push_back(
        (10.0 * V3(s * std::cos(golden * k), s * std::sin(golden * k), z)).cast<float>());
  }
  ta::Scan scan = scanOf(points);
  scan.meta.sensor.hfov_deg = 360;
  scan.meta.sensor.vfov_deg = 180;
  const ta::meshing::MeshedScan ball = meshOk(scan);
  CHECK(ball.report.triangulation.full_circle);
  // Triangles inscribed in the sphere, none overlapping: less than its area,
  // and most of it.
  CHECK(ball.statistics.total_area_m2 <= 4 * kPi * 100);
  CHECK(ball.statistics.total_area_m2 > 0.5 * 4 * kPi * 100);
  CHECK(ball.statistics.effective_range_m == Approx(10).epsilon(1e-5));

  // With a target of 0.999 and the loosest bound, still within it.
  ta::meshing::MeshingParams loose;
  loose.decimation.target_ratio = 0.999;
  loose.decimation.max_error_m = 10;
  meshOk(scan, loose);
}

TEST_CASE("a pose far from the site origin and a tall mast keep the statistics finite") {
  ta::Scan scan = scanOf(groundRaster());
  scan.meta.sensor.mast_height_m = 10;
  scan.meta.T_WS.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(2.0, V3(1, 2, 3).normalized()));
  for (const double t : {1e7, -1e7}) {  // the site bound, ta/core/bounds.hpp
    INFO("translation " << t);
    scan.meta.T_WS.translation_m = V3(t, -t, t);
    meshOk(scan);
  }
  // Past it the pose is refused, naming it, before any stage runs.
  for (const double t : {1e300, -1.7e308, 1.7e308}) {
    INFO("translation " << t);
    scan.meta.T_WS.translation_m = V3(t, -t, t);
    const auto meshed = ta::meshing::meshScan(scan, {});
    REQUIRE_FALSE(meshed.ok());
    CHECK(meshed.error().code == ta::ErrorCode::kInvalid);
    CHECK(meshed.error().where == "pose.t");
  }
}

TEST_CASE("target_ratio and max_error_m at their limits keep the bound in the pipeline") {
  const std::vector<std::vector<V3f>> clouds = {groundRaster(), bumpyRaster()};
  for (const auto& cloud : clouds) {
    const ta::Scan scan = scanOf(cloud);
    for (const double target : {0.0, 0.999}) {
      for (const double max_error : {1e-6, 0.015, 10.0}) {
        INFO("target " << target << " max_error " << max_error);
        ta::meshing::MeshingParams params;
        params.decimation.target_ratio = target;
        params.decimation.max_error_m = max_error;
        const ta::meshing::MeshedScan meshed = meshOk(scan, params);
        if (target == 0) {
          CHECK(meshed.mesh.vertexCount() == meshed.full_resolution.vertexCount());
          CHECK(meshed.mesh.triangleCount() == meshed.full_resolution.triangleCount());
        }
        if (max_error == 10.0 && target > 0)
          CHECK(meshed.report.decimation.achieved_ratio > 0.5 * target);
      }
    }
  }
}

TEST_CASE("parameters just outside their ranges are refused with the field named") {
  const ta::Scan scan = scanOf(bumpyRaster());
  const auto refused = [&](ta::meshing::MeshingParams params, const char* field) {
    const auto meshed = ta::meshing::meshScan(scan, params);
    REQUIRE_FALSE(meshed.ok());
    CHECK(meshed.error().where == field);
  };
  ta::meshing::MeshingParams p;
  p.decimation.target_ratio = 1.0;
  refused(p, "decimation.target_ratio");
  p.decimation.target_ratio = -1e-300;
  refused(p, "decimation.target_ratio");
  p.decimation.target_ratio = std::numeric_limits<double>::quiet_NaN();
  refused(p, "decimation.target_ratio");
  p = {};
  p.decimation.max_error_m = std::nextafter(10.0, 11.0);
  refused(p, "decimation.max_error_m");
  p.decimation.max_error_m = -0.0;
  refused(p, "decimation.max_error_m");
  p = {};
  p.decimation.reserved_error_m = p.decimation.max_error_m;
  refused(p, "decimation.reserved_error_m");
  p = {};
  p.crop.max_range_m = std::numeric_limits<double>::infinity();
  refused(p, "crop.max_range_m");
}

TEST_CASE(
    "a 360 deg pan decimates into a closed band on 1 and 2 threads: no strip or wrap-around seam "
    "opens") {
  // A bumpy vertical cylinder 5 m around the sensor, 1 deg raster, elevation
  // +-10 deg: rows of 360 points, so each of the strips is a band of rows
  // all the way round, wrap-around included.
  std::vector<V3f> points;
  for (int r = 0; r <= 20; ++r) {
    const double el = (10.0 - r) * kDeg;
    for (int c = 0; c < 360; ++c) {
      const double az = (c - 180) * kDeg;
      const double range = (5.0 + 0.1 * std::sin(7 * az) * std::cos(11 * el)) / std::cos(el);
      points.push_back(polar(az, el, range));
    }
  }
  ta::Scan scan = scanOf(points);
  scan.meta.sensor.hfov_deg = 360;
  for (const double target : {0.9, 0.99}) {
    INFO("target " << target);
    ta::meshing::MeshingParams params;
    params.decimation.target_ratio = target;
    const ta::meshing::MeshedScan one = meshOk(scan, params);
    params.threads = 2;
    const ta::meshing::MeshedScan two = meshOk(scan, params);
    REQUIRE(one.report.triangulation.full_circle);
    CHECK(one.mesh.vertices_s == two.mesh.vertices_s);
    CHECK(one.mesh.triangles == two.mesh.triangles);
    CHECK(one.report.decimation.measured_max_error_m <= 0.015);
    CHECK(ta::meshing::measureMaxError(one.full_resolution.vertices_s, one.mesh) <= 0.015);
    CHECK(one.report.decimation.achieved_ratio > 0.5);
    // Every boundary edge of the final mesh runs along the top or the bottom
    // row: the band is closed all the way round.
    std::map<std::pair<std::uint32_t, std::uint32_t>, int> edges;
    for (const auto& t : one.mesh.triangles) {
      for (int k = 0; k < 3; ++k) ++edges[std::minmax(t[k], t[(k + 1) % 3])];
    }
    std::size_t boundary = 0, off_rim = 0;
    for (const auto& [e, count] : edges) {
      if (count != 1) continue;
      ++boundary;
      for (const auto v : {e.first, e.second}) {
        const V3f p = one.mesh.vertices_s[v];
        const double el_deg = std::atan2(p.z(), std::hypot(p.x(), p.y())) / kDeg;
        off_rim += std::abs(std::abs(el_deg) - 10.0) > 0.01;
      }
    }
    CHECK(boundary > 0);
    CHECK(off_rim == 0);
  }
}
