#pragma once
// What the robustness tests share (robustness_mesh_scan_test.cpp,
// robustness_decimate_test.cpp): point clouds and scans made by hand, and the
// checks every meshScan outcome goes through — a sound mesh (indices in range,
// vertices taken from the input, finite statistics, max_error_m held by the
// report and by an independent measurement) or a clean Error whose `where`
// names a stage.

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <bit>
#include <catch2/catch.hpp>
#include <cfloat>
#include <cmath>
#include <cstdint>
#include <initializer_list>
#include <limits>
#include <map>
#include <numbers>
#include <random>
#include <set>
#include <string>
#include <tuple>
#include <utility>
#include <vector>

#include "ta/meshing/pipeline.hpp"

namespace ta::test::robustness {

using ta::Mesh;
using ta::Triangle;
using V3f = Eigen::Vector3f;
using V3 = Eigen::Vector3d;

inline constexpr double kPi = std::numbers::pi;
inline constexpr double kDeg = kPi / 180.0;
inline constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
inline constexpr float kInf = std::numeric_limits<float>::infinity();

// A point of the given direction (mesh.hpp's azimuth and elevation) and range in S.
inline V3f polar(double az_rad, double el_rad, double range_m) {
  const V3 d(std::cos(el_rad) * std::cos(az_rad), std::cos(el_rad) * std::sin(az_rad),
             std::sin(el_rad));
  return (range_m * d).cast<float>();
}

// A uniform double in [0, 1) from mt19937's raw 32-bit output, so the draws
// do not depend on the standard library's distributions.
inline double uniform01(std::mt19937& rng) {
  return static_cast<double>(rng()) / 4294967296.0;
}

// A uniformly distributed unit direction.
inline V3 randomDirection(std::mt19937& rng) {
  const double z = 2 * uniform01(rng) - 1;
  const double phi = 2 * kPi * uniform01(rng);
  const double s = std::sqrt(std::max(0.0, 1 - z * z));
  return {s * std::cos(phi), s * std::sin(phi), z};
}

// A raster over [az_left, az_right] x [el_top, el_bottom] in steps of
// step_rad, rows from the top, columns from the left; range_m(az, el) <= 0
// gives no point.
template <typename Range>
inline std::vector<V3f> raster(double az_left, double az_right, double el_top, double el_bottom,
                               double step_rad, Range range_m) {
  const int columns = static_cast<int>(std::lround((az_left - az_right) / step_rad)) + 1;
  const int rows = static_cast<int>(std::lround((el_top - el_bottom) / step_rad)) + 1;
  std::vector<V3f> out;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < columns; ++c) {
      const double az = az_left - (az_left - az_right) * c / (columns - 1);
      const double el = el_top - (el_top - el_bottom) * r / (rows - 1);
      const double range = range_m(az, el);
      if (range > 0) out.push_back(polar(az, el, range));
    }
  }
  return out;
}

// Flat ground 0.5 m below the sensor, seen 10 to 40 deg down over 40 deg of
// azimuth at 1 deg: 1271 points from 0.78 m to 2.9 m.
inline std::vector<V3f> groundRaster() {
  return raster(20 * kDeg, -20 * kDeg, -10 * kDeg, -40 * kDeg, 1 * kDeg,
                [](double, double el) { return 0.5 / std::sin(-el); });
}

// A gently bumpy surface 5 m away, facing the sensor: 41 x 41 points at 0.5 deg.
inline std::vector<V3f> bumpyRaster() {
  return raster(10 * kDeg, -10 * kDeg, 10 * kDeg, -10 * kDeg, 0.5 * kDeg, [](double az, double el) {
    return 5.0 + 0.05 * std::sin(37 * az) * std::cos(23 * el);
  });
}

inline ta::Scan scanOf(std::vector<V3f> points) {
  ta::Scan scan;
  scan.cloud.points_s = std::move(points);
  return scan;
}

inline bool isStage(const std::string& where) {
  return where == "crop" || where == "triangulate" || where == "shadow" || where == "decimate";
}

// A point's bit pattern: compares NaN and -0 exactly, as a copy keeps them.
using Key = std::tuple<std::uint32_t, std::uint32_t, std::uint32_t>;
inline Key keyOf(const V3f& p) {
  return {std::bit_cast<std::uint32_t>(p.x()), std::bit_cast<std::uint32_t>(p.y()),
          std::bit_cast<std::uint32_t>(p.z())};
}

inline std::size_t indicesOutOfRange(const Mesh& mesh) {
  std::size_t bad = 0;
  for (const auto& t : mesh.triangles) {
    for (const auto v : t) bad += v >= mesh.vertices_s.size();
  }
  return bad;
}

// How many vertices of `mesh` are not (bit for bit) among `points`.
inline std::size_t verticesNotIn(const Mesh& mesh, const std::vector<V3f>& points) {
  std::set<Key> have;
  for (const auto& p : points) have.insert(keyOf(p));
  std::size_t missing = 0;
  for (const auto& v : mesh.vertices_s) missing += have.count(keyOf(v)) == 0;
  return missing;
}

inline void checkHistogram(const ta::meshing::SlopeHistogram& h, std::size_t triangles) {
  std::size_t counted = 0;
  for (const auto c : h.counts) counted += c;
  CHECK(counted == triangles);
  double fractions = 0;
  for (const double f : h.area_fraction) {
    CHECK(std::isfinite(f));
    CHECK(f >= 0);
    CHECK(f <= 1 + 1e-9);
    fractions += f;
  }
  CHECK((fractions == 0 || std::abs(fractions - 1) < 1e-6));
}

inline void checkStatistics(const ta::meshing::ScanStatistics& s,
                            const ta::meshing::MeshedScan& m) {
  const double all[] = {
      s.effective_range_m,      s.total_area_m2, s.projected_area_m2,   s.coverage_pct,
      s.coverage_max_range_pct, s.perimeter_m,   s.max_elevation_m,     s.relief_m,
      s.mean_slope_deg,         s.slope_std_deg, s.mean_slope_area_deg, s.slope_std_area_deg};
  for (const double x : all) CHECK(std::isfinite(x));
  CHECK(s.effective_range_m >= 0);
  CHECK(s.total_area_m2 >= 0);
  CHECK(s.projected_area_m2 >= 0);
  CHECK(s.projected_area_m2 <= s.total_area_m2 * (1 + 1e-9) + 1e-12);
  CHECK(s.coverage_pct >= 0);
  CHECK(s.coverage_max_range_pct >= 0);
  CHECK(s.perimeter_m >= 0);
  CHECK(s.relief_m >= 0);
  for (const double slope : {s.mean_slope_deg, s.mean_slope_area_deg}) {
    CHECK(slope >= 0);
    CHECK(slope <= 90 + 1e-9);
  }
  CHECK(s.slope_std_deg >= 0);
  CHECK(s.slope_std_area_deg >= 0);
  checkHistogram(s.slope_histogram, m.mesh.triangleCount());
  checkHistogram(s.slope_histogram_full, m.full_resolution.triangleCount());
}

// Everything a successful meshScan promises.
inline void checkMeshed(const ta::meshing::MeshedScan& m, const ta::Scan& scan,
                        const ta::meshing::MeshingParams& params) {
  const double max_error_m = params.decimation.max_error_m;
  const double max_range_m = std::min(params.crop.max_range_m, scan.meta.sensor.max_range_m);
  const auto& d = m.report.decimation;
  CHECK(indicesOutOfRange(m.mesh) == 0);
  CHECK(indicesOutOfRange(m.full_resolution) == 0);
  CHECK(m.mesh.triangleCount() > 0);
  CHECK(d.measured_max_error_m <= max_error_m);
  CHECK(ta::meshing::measureMaxError(m.full_resolution.vertices_s, m.mesh) <= max_error_m);
  CHECK(d.vertices_before == m.full_resolution.vertexCount());
  CHECK(d.vertices_after == m.mesh.vertexCount());
  CHECK(d.triangles_after == m.mesh.triangleCount());
  CHECK(d.achieved_ratio >= 0);
  CHECK(d.achieved_ratio <= params.decimation.target_ratio + 1e-9);
  // No vertex is made up: the final mesh is a subset of the input points.
  CHECK(verticesNotIn(m.full_resolution, scan.cloud.points_s) == 0);
  CHECK(verticesNotIn(m.mesh, m.full_resolution.vertices_s) == 0);
  std::size_t out_of_range = 0;
  for (const auto& v : m.full_resolution.vertices_s) {
    const double r = v.cast<double>().norm();
    out_of_range += !(r >= 1e-3 && r <= max_range_m);
  }
  CHECK(out_of_range == 0);
  checkStatistics(m.statistics, m);
}

// A sound mesh or a clean error that names a stage; a broken guarantee
// (kInternal) is neither.
inline void checkOutcome(const ta::Result<ta::meshing::MeshedScan>& meshed, const ta::Scan& scan,
                         const ta::meshing::MeshingParams& params) {
  if (meshed.ok()) {
    checkMeshed(*meshed, scan, params);
    return;
  }
  INFO(meshed.error().message());
  CHECK(isStage(meshed.error().where));
  CHECK(meshed.error().code != ta::ErrorCode::kInternal);
  CHECK_FALSE(meshed.error().detail.empty());
}

inline void meshChecked(const ta::Scan& scan, const ta::meshing::MeshingParams& params = {}) {
  checkOutcome(ta::meshing::meshScan(scan, params), scan, params);
}

// Requires a sound mesh, checked in full.
inline ta::meshing::MeshedScan meshOk(const ta::Scan& scan,
                                      const ta::meshing::MeshingParams& params = {}) {
  auto meshed = ta::meshing::meshScan(scan, params);
  if (!meshed.ok()) FAIL_CHECK(meshed.error().message());
  REQUIRE(meshed.ok());
  checkMeshed(*meshed, scan, params);
  return std::move(meshed).value();
}

// Requires an error from a stage in `stages`.
inline void requireError(const ta::Scan& scan, std::initializer_list<const char*> stages,
                         const ta::meshing::MeshingParams& params = {}) {
  const auto meshed = ta::meshing::meshScan(scan, params);
  REQUIRE_FALSE(meshed.ok());
  INFO(meshed.error().message());
  CHECK(std::any_of(stages.begin(), stages.end(),
                    [&](const char* s) { return meshed.error().where == s; }));
  CHECK(meshed.error().code != ta::ErrorCode::kInternal);
  CHECK_FALSE(meshed.error().detail.empty());
}

}  // namespace ta::test::robustness
