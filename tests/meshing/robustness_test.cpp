#include "ta/meshing/pipeline.hpp"

// Adversarial and randomized input to meshScan and decimate. The server runs
// meshScan on clouds that clients send, so every case ends in one of two
// ways, both checked in full: a sound mesh (indices in range, vertices taken
// from the input, finite statistics, max_error_m held by the report and by
// an independent measurement), or a clean Error whose `where` names a stage.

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

namespace {

using ta::Mesh;
using ta::Triangle;
using V3f = Eigen::Vector3f;
using V3 = Eigen::Vector3d;

constexpr double kPi = std::numbers::pi;
constexpr double kDeg = kPi / 180.0;
constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// A point of the given direction (mesh.hpp's azimuth and elevation) and range in S.
V3f polar(double az_rad, double el_rad, double range_m) {
  const V3 d(std::cos(el_rad) * std::cos(az_rad), std::cos(el_rad) * std::sin(az_rad),
             std::sin(el_rad));
  return (range_m * d).cast<float>();
}

// A uniform double in [0, 1) from mt19937's raw 32-bit output, so the draws
// do not depend on the standard library's distributions.
double uniform01(std::mt19937& rng) {
  return static_cast<double>(rng()) / 4294967296.0;
}

// A uniformly distributed unit direction.
V3 randomDirection(std::mt19937& rng) {
  const double z = 2 * uniform01(rng) - 1;
  const double phi = 2 * kPi * uniform01(rng);
  const double s = std::sqrt(std::max(0.0, 1 - z * z));
  return {s * std::cos(phi), s * std::sin(phi), z};
}

// A raster over [az_left, az_right] x [el_top, el_bottom] in steps of
// step_rad, rows from the top, columns from the left; range_m(az, el) <= 0
// gives no point.
template <typename Range>
std::vector<V3f> raster(double az_left, double az_right, double el_top, double el_bottom,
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
std::vector<V3f> groundRaster() {
  return raster(20 * kDeg, -20 * kDeg, -10 * kDeg, -40 * kDeg, 1 * kDeg,
                [](double, double el) { return 0.5 / std::sin(-el); });
}

// A gently bumpy surface 5 m away, facing the sensor: 41 x 41 points at 0.5 deg.
std::vector<V3f> bumpyRaster() {
  return raster(10 * kDeg, -10 * kDeg, 10 * kDeg, -10 * kDeg, 0.5 * kDeg, [](double az, double el) {
    return 5.0 + 0.05 * std::sin(37 * az) * std::cos(23 * el);
  });
}

ta::Scan scanOf(std::vector<V3f> points) {
  ta::Scan scan;
  scan.cloud.points_s = std::move(points);
  return scan;
}

bool isStage(const std::string& where) {
  return where == "crop" || where == "triangulate" || where == "shadow" || where == "decimate";
}

// A point's bit pattern: compares NaN and -0 exactly, as a copy keeps them.
using Key = std::tuple<std::uint32_t, std::uint32_t, std::uint32_t>;
Key keyOf(const V3f& p) {
  return {std::bit_cast<std::uint32_t>(p.x()), std::bit_cast<std::uint32_t>(p.y()),
          std::bit_cast<std::uint32_t>(p.z())};
}

std::size_t indicesOutOfRange(const Mesh& mesh) {
  std::size_t bad = 0;
  for (const auto& t : mesh.triangles) {
    for (const auto v : t) bad += v >= mesh.vertices_s.size();
  }
  return bad;
}

// How many vertices of `mesh` are not (bit for bit) among `points`.
std::size_t verticesNotIn(const Mesh& mesh, const std::vector<V3f>& points) {
  std::set<Key> have;
  for (const auto& p : points) have.insert(keyOf(p));
  std::size_t missing = 0;
  for (const auto& v : mesh.vertices_s) missing += have.count(keyOf(v)) == 0;
  return missing;
}

void checkHistogram(const ta::meshing::SlopeHistogram& h, std::size_t triangles) {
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

void checkStatistics(const ta::meshing::ScanStatistics& s, const ta::meshing::MeshedScan& m) {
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
void checkMeshed(const ta::meshing::MeshedScan& m, const ta::Scan& scan,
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
void checkOutcome(const ta::Result<ta::meshing::MeshedScan>& meshed, const ta::Scan& scan,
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

void meshChecked(const ta::Scan& scan, const ta::meshing::MeshingParams& params = {}) {
  checkOutcome(ta::meshing::meshScan(scan, params), scan, params);
}

// Requires a sound mesh, checked in full.
ta::meshing::MeshedScan meshOk(const ta::Scan& scan,
                               const ta::meshing::MeshingParams& params = {}) {
  auto meshed = ta::meshing::meshScan(scan, params);
  if (!meshed.ok()) FAIL_CHECK(meshed.error().message());
  REQUIRE(meshed.ok());
  checkMeshed(*meshed, scan, params);
  return std::move(meshed).value();
}

// Requires an error from a stage in `stages`.
void requireError(const ta::Scan& scan, std::initializer_list<const char*> stages,
                  const ta::meshing::MeshingParams& params = {}) {
  const auto meshed = ta::meshing::meshScan(scan, params);
  REQUIRE_FALSE(meshed.ok());
  INFO(meshed.error().message());
  CHECK(std::any_of(stages.begin(), stages.end(),
                    [&](const char* s) { return meshed.error().where == s; }));
  CHECK(meshed.error().code != ta::ErrorCode::kInternal);
  CHECK_FALSE(meshed.error().detail.empty());
}

// --- decimate on hand-made meshes -------------------------------------------

// Plain double arithmetic for the brute force below: it runs in sanitized
// debug builds too, where Eigen expressions are slow.
struct P3 {
  double x, y, z;
};
P3 operator-(const P3& a, const P3& b) {
  return {a.x - b.x, a.y - b.y, a.z - b.z};
}
P3 operator+(const P3& a, const P3& b) {
  return {a.x + b.x, a.y + b.y, a.z + b.z};
}
P3 operator*(const P3& a, double s) {
  return {a.x * s, a.y * s, a.z * s};
}
double dot(const P3& a, const P3& b) {
  return a.x * b.x + a.y * b.y + a.z * b.z;
}
P3 cross(const P3& a, const P3& b) {
  return {a.y * b.z - a.z * b.y, a.z * b.x - a.x * b.z, a.x * b.y - a.y * b.x};
}
P3 p3(const V3f& v) {
  return {v.x(), v.y(), v.z()};
}

double segmentDistance(const P3& p, const P3& a, const P3& b) {
  const P3 d = b - a;
  const double len2 = dot(d, d);
  const double t = len2 > 0 ? std::clamp(dot(p - a, d) / len2, 0.0, 1.0) : 0.0;
  const P3 e = p - (a + d * t);
  return std::sqrt(dot(e, e));
}

// Point-to-mesh distance by brute force, by another route than the
// library's: the projection on each triangle's plane when it falls inside,
// else the nearest edge.
double bruteDistance(const V3f& pf, const std::vector<std::array<P3, 3>>& triangles) {
  const P3 p = p3(pf);
  double best = std::numeric_limits<double>::infinity();
  for (const auto& [a, b, c] : triangles) {
    const P3 n = cross(b - a, c - a);
    const double n2 = dot(n, n);
    if (n2 > 0) {
      const P3 q = p - n * (dot(n, p - a) / n2);
      if (dot(cross(b - a, q - a), n) >= 0 && dot(cross(c - b, q - b), n) >= 0 &&
          dot(cross(a - c, q - c), n) >= 0) {
        const P3 e = p - q;
        best = std::min(best, std::sqrt(dot(e, e)));
      }
    }
    best = std::min(
        {best, segmentDistance(p, a, b), segmentDistance(p, b, c), segmentDistance(p, c, a)});
  }
  return best;
}

// The points decimation promises the bound for: the vertices some triangle uses.
std::vector<V3f> usedVertices(const Mesh& mesh) {
  std::vector<char> used(mesh.vertices_s.size(), 0);
  for (const auto& t : mesh.triangles) {
    for (const auto v : t) used[v] = 1;
  }
  std::vector<V3f> out;
  for (std::size_t i = 0; i < used.size(); ++i) {
    if (used[i]) out.push_back(mesh.vertices_s[i]);
  }
  return out;
}

bool allFinite(const V3f& p) {
  return std::isfinite(p.x()) && std::isfinite(p.y()) && std::isfinite(p.z());
}

// Decimates a copy of `input` and checks the outcome: the bound held (by the
// report, measureMaxError and, for small meshes, brute force), indices in
// range, vertices from the input; or an error naming "decimate".
void checkDecimate(const Mesh& input, const ta::meshing::DecimationParams& params,
                   bool brute = true) {
  INFO("target_ratio " << params.target_ratio << " max_error_m " << params.max_error_m);
  Mesh mesh = input;
  const auto report = ta::meshing::decimate(mesh, params);
  if (!report.ok()) {
    INFO(report.error().message());
    CHECK(report.error().where == "decimate");
    CHECK_FALSE(report.error().detail.empty());
    return;
  }
  const std::vector<V3f> points = usedVertices(input);
  CHECK(indicesOutOfRange(mesh) == 0);
  CHECK(report->vertices_before == points.size());
  CHECK(report->vertices_after == mesh.vertexCount());
  CHECK(report->triangles_after == mesh.triangleCount());
  CHECK(report->vertices_after <= report->vertices_before);
  CHECK(report->achieved_ratio >= 0);
  CHECK(report->achieved_ratio <= params.target_ratio + 1e-9);
  CHECK(report->measured_max_error_m <= params.max_error_m);
  CHECK(verticesNotIn(mesh, input.vertices_s) == 0);
  if (params.target_ratio == 0) {
    CHECK(mesh.vertexCount() == points.size());
    CHECK(mesh.triangleCount() == input.triangleCount());
  }
  if (points.empty()) return;
  std::vector<V3f> finite;
  for (const auto& p : points) {
    if (allFinite(p)) finite.push_back(p);
  }
  CHECK(ta::meshing::measureMaxError(finite, mesh) <= params.max_error_m);
  if (brute) {
    std::vector<std::array<P3, 3>> triangles;
    for (const auto& t : mesh.triangles) {
      triangles.push_back(
          {p3(mesh.vertices_s[t[0]]), p3(mesh.vertices_s[t[1]]), p3(mesh.vertices_s[t[2]])});
    }
    double worst = 0;
    for (const auto& p : finite) worst = std::max(worst, bruteDistance(p, triangles));
    // The brute force is another computation of the same distance; it may
    // differ from the library's by rounding only.
    CHECK(worst <= params.max_error_m * (1 + 1e-9) + 1e-12);
  }
}

// Every combination of the parameters at and near their limits; the brute
// force where decimation has room to work.
void checkDecimateEverywhere(const Mesh& input, bool brute = true) {
  for (const double target : {0.0, 0.5, 0.9, 0.999}) {
    for (const double max_error : {1e-6, 0.015, 10.0}) {
      checkDecimate(input, {target, max_error, 0.0}, brute && target >= 0.9 && max_error >= 0.015);
    }
  }
}

// A wall 5 m in front of the sensor, (nx + 1) x (ny + 1) vertices h apart in
// y and z, x pushed by bump(y, z); wound counter-clockwise as seen from the
// sensor (normals toward -x).
template <typename Bump>
Mesh wallGrid(int nx, int ny, double h, Bump bump) {
  Mesh mesh;
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) {
      const double y = (i - nx / 2.0) * h, z = (j - ny / 2.0) * h;
      mesh.vertices_s.emplace_back(static_cast<float>(5.0 + bump(y, z)), static_cast<float>(y),
                                   static_cast<float>(z));
    }
  }
  const auto id = [nx](int i, int j) { return static_cast<std::uint32_t>(j * (nx + 1) + i); };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      mesh.triangles.push_back({id(i, j), id(i, j + 1), id(i + 1, j + 1)});
      mesh.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i + 1, j)});
    }
  }
  return mesh;
}

double bump(double y, double z) {
  return 0.02 * std::sin(3 * y) * std::cos(4 * z);
}

Mesh bumpyWall(int n = 12) {
  return wallGrid(n, n, 0.1, bump);
}

std::uint32_t gridId(int n, int i, int j) {
  return static_cast<std::uint32_t>(j * (n + 1) + i);
}

}  // namespace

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

// --- decimate on hand-made meshes --------------------------------------------

TEST_CASE("decimate keeps the bound on a plain bumpy wall at every parameter limit") {
  checkDecimateEverywhere(bumpyWall());
}

TEST_CASE("decimate keeps the bound where two fans share a vertex") {
  // Two quadrants of a grid meeting at one vertex only (a bow tie).
  const int n = 14;
  Mesh grid = wallGrid(n, n, 0.1, bump);
  Mesh bowtie;
  bowtie.vertices_s = grid.vertices_s;
  for (std::size_t t = 0; t < grid.triangles.size(); ++t) {
    const int i = static_cast<int>(t / 2) % n, j = static_cast<int>(t / 2) / n;
    if ((i < n / 2 && j < n / 2) || (i >= n / 2 && j >= n / 2))
      bowtie.triangles.push_back(grid.triangles[t]);
  }
  ta::compactVertices(bowtie);
  checkDecimateEverywhere(bowtie);

  // Many fans around one vertex: a star of separate wedges.
  Mesh star;
  star.vertices_s.push_back({5, 0, 0});
  for (int w = 0; w < 8; ++w) {
    const auto base = static_cast<std::uint32_t>(star.vertices_s.size());
    for (int k = 0; k <= 4; ++k) {
      const double a = (w * 45 + k * 6) * kDeg;
      star.vertices_s.push_back({static_cast<float>(5 + 0.01 * k), static_cast<float>(std::cos(a)),
                                 static_cast<float>(std::sin(a))});
    }
    // Wedge w: fan from the centre, wound to face the sensor (normal -x).
    for (std::uint32_t k = 0; k < 4; ++k) star.triangles.push_back({0, base + k + 1, base + k});
  }
  checkDecimateEverywhere(star);
}

TEST_CASE("decimate keeps the bound where an edge is shared by three triangles") {
  const int n = 12;
  Mesh mesh = bumpyWall(n);
  // Fins on interior edges: a third triangle on each, reaching toward the sensor.
  for (const int i : {3, 6, 8}) {
    const std::uint32_t a = gridId(n, i, 5), b = gridId(n, i + 1, 5);
    const V3f mid = 0.5f * (mesh.vertices_s[a] + mesh.vertices_s[b]);
    const auto f = static_cast<std::uint32_t>(mesh.vertices_s.size());
    mesh.vertices_s.push_back(mid + V3f(-0.3f, 0, 0.05f));
    mesh.triangles.push_back({a, b, f});
  }
  // And four triangles on one edge.
  const std::uint32_t a = gridId(n, 2, 9), b = gridId(n, 3, 9);
  for (const float dz : {0.04f, -0.04f}) {
    const auto f = static_cast<std::uint32_t>(mesh.vertices_s.size());
    mesh.vertices_s.push_back(mesh.vertices_s[a] + V3f(-0.2f, 0.05f, dz));
    mesh.triangles.push_back({b, a, f});
  }
  checkDecimateEverywhere(mesh);
}

TEST_CASE("decimate keeps the bound with inconsistent winding") {
  Mesh mesh = bumpyWall();
  for (std::size_t t = 0; t < mesh.triangles.size(); t += 7)
    std::swap(mesh.triangles[t][1], mesh.triangles[t][2]);
  checkDecimateEverywhere(mesh);
  // Every triangle the wrong way round.
  Mesh flipped = bumpyWall();
  for (auto& t : flipped.triangles) std::swap(t[1], t[2]);
  checkDecimateEverywhere(flipped);
  // Half and half.
  Mesh halves = bumpyWall();
  for (std::size_t t = 0; t < halves.triangles.size() / 2; ++t)
    std::swap(halves.triangles[t][1], halves.triangles[t][2]);
  checkDecimateEverywhere(halves);
}

TEST_CASE("decimate keeps the bound with duplicated triangles") {
  Mesh mesh = bumpyWall();
  const std::size_t n = mesh.triangles.size();
  for (std::size_t t = 0; t < n; t += 5) mesh.triangles.push_back(mesh.triangles[t]);
  for (std::size_t t = 2; t < n; t += 11) {
    Triangle reversed = mesh.triangles[t];
    std::swap(reversed[0], reversed[1]);
    mesh.triangles.push_back(reversed);
  }
  // The same triangle rotated (1 2 0), which is the same face.
  mesh.triangles.push_back({mesh.triangles[40][1], mesh.triangles[40][2], mesh.triangles[40][0]});
  checkDecimateEverywhere(mesh);

  // Every triangle twice.
  Mesh twice = bumpyWall();
  const std::vector<Triangle> copy = twice.triangles;
  twice.triangles.insert(twice.triangles.end(), copy.begin(), copy.end());
  checkDecimateEverywhere(twice);
}

TEST_CASE("decimate keeps the bound with degenerate zero-area triangles") {
  const int n = 12;
  Mesh mesh = bumpyWall(n);
  const std::uint32_t a = gridId(n, 4, 4), b = gridId(n, 5, 4), c = gridId(n, 6, 4);
  mesh.triangles.push_back({a, a, b});
  mesh.triangles.push_back({b, c, c});
  mesh.triangles.push_back({c, c, c});
  mesh.triangles.push_back({a, b, c});  // nearly collinear: one grid row
  mesh.triangles.push_back({gridId(n, 8, 2), gridId(n, 8, 3), gridId(n, 8, 4)});
  // Three distinct vertices at one position.
  const auto d = static_cast<std::uint32_t>(mesh.vertices_s.size());
  const V3f at = mesh.vertices_s[gridId(n, 9, 9)];
  mesh.vertices_s.insert(mesh.vertices_s.end(), {at, at, at});
  mesh.triangles.push_back({d, d + 1, d + 2});
  mesh.triangles.push_back({gridId(n, 9, 9), d, d + 1});
  checkDecimateEverywhere(mesh);

  // Only degenerate triangles.
  Mesh only;
  only.vertices_s = {{5, 0, 0}, {5, 1, 0}, {5, 2, 0}, {5, 0, 0}};
  only.triangles = {{0, 1, 2}, {0, 0, 1}, {0, 3, 1}, {3, 3, 3}};
  checkDecimateEverywhere(only);
}

TEST_CASE("decimate keeps the bound on random triangle soups over grid vertices") {
  std::mt19937 rng(23);
  for (int round = 0; round < 4; ++round) {
    Mesh mesh = bumpyWall(10);
    const auto nv = static_cast<std::uint32_t>(mesh.vertices_s.size());
    // Random extra triangles, neighbours and far apart alike, and a few of
    // the grid's own removed or reversed.
    for (int k = 0; k < 40; ++k) {
      const auto v = static_cast<std::uint32_t>(rng() % nv);
      const std::uint32_t w =
          (k % 2) ? static_cast<std::uint32_t>(rng() % nv)
                  : std::min(nv - 1, v + 1 + static_cast<std::uint32_t>(rng() % 12));
      mesh.triangles.push_back({v, w, static_cast<std::uint32_t>(rng() % nv)});
    }
    for (int k = 0; k < 10; ++k) {
      auto& t = mesh.triangles[rng() % mesh.triangles.size()];
      if (k % 2)
        std::swap(t[0], t[2]);
      else
        t = mesh.triangles.front();
    }
    INFO("round " << round);
    checkDecimateEverywhere(mesh);
  }
}

TEST_CASE("decimate keeps the bound on all the non-manifold features at once") {
  const int n = 14;
  Mesh mesh = bumpyWall(n);
  const std::size_t base = mesh.triangles.size();
  for (std::size_t t = 0; t < base; t += 9) std::swap(mesh.triangles[t][1], mesh.triangles[t][2]);
  for (std::size_t t = 3; t < base; t += 13) mesh.triangles.push_back(mesh.triangles[t]);
  mesh.triangles.push_back({gridId(n, 2, 2), gridId(n, 2, 2), gridId(n, 3, 2)});
  mesh.triangles.push_back({gridId(n, 5, 7), gridId(n, 6, 7), gridId(n, 7, 7)});
  const auto f = static_cast<std::uint32_t>(mesh.vertices_s.size());
  mesh.vertices_s.push_back({4.6f, 0.05f, 0.1f});
  mesh.triangles.push_back({gridId(n, 7, 8), gridId(n, 8, 8), f});
  // A second wall touching the first at one corner vertex only.
  Mesh other = wallGrid(6, 6, 0.1, [](double y, double z) { return 0.2 + 0.01 * y * z; });
  const auto offset = static_cast<std::uint32_t>(mesh.vertices_s.size());
  for (auto& v : other.vertices_s) mesh.vertices_s.push_back(v + V3f(0, 1.3f, 1.3f));
  for (auto t : other.triangles) {
    for (auto& v : t) v = v == 0 ? gridId(n, n, n) : v + offset;
    mesh.triangles.push_back(t);
  }
  ta::compactVertices(mesh);
  checkDecimateEverywhere(mesh);
}

TEST_CASE("decimate keeps the bound on closed surfaces around and in front of the sensor") {
  // A cube with a grid on each face, its vertices shared along the edges
  // (a closed surface), wound outward, bumped by a function of position:
  // around the sensor (every face seen from inside) and 5 m in front of it
  // (back faces too).
  const auto cube = [](const V3& centre, double half, int n) {
    Mesh mesh;
    std::map<Key, std::uint32_t> index;
    const auto vertex = [&](V3 p) {
      p += 0.003 * std::sin(7 * p.x() + 3 * p.y() + 5 * p.z()) * V3::Ones();
      const V3f q = (centre + p).cast<float>();
      const auto [it, added] =
          index.emplace(keyOf(q), static_cast<std::uint32_t>(mesh.vertices_s.size()));
      if (added) mesh.vertices_s.push_back(q);
      return it->second;
    };
    for (int axis = 0; axis < 3; ++axis) {
      for (const double side : {-1.0, 1.0}) {
        std::vector<std::uint32_t> id((n + 1) * (n + 1));
        for (int j = 0; j <= n; ++j) {
          for (int i = 0; i <= n; ++i) {
            V3 p;
            p[axis] = side * half;
            p[(axis + 1) % 3] = (2.0 * i / n - 1) * half;
            p[(axis + 2) % 3] = (2.0 * j / n - 1) * half;
            id[static_cast<std::size_t>(j * (n + 1) + i)] = vertex(p);
          }
        }
        const auto at = [&](int i, int j) { return id[static_cast<std::size_t>(j * (n + 1) + i)]; };
        for (int j = 0; j < n; ++j) {
          for (int i = 0; i < n; ++i) {
            if (side > 0) {
              mesh.triangles.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
              mesh.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
            } else {
              mesh.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i + 1, j)});
              mesh.triangles.push_back({at(i, j), at(i, j + 1), at(i + 1, j + 1)});
            }
          }
        }
      }
    }
    return mesh;
  };
  checkDecimateEverywhere(cube(V3::Zero(), 2.0, 6));
  checkDecimateEverywhere(cube(V3(5, 0.3, -0.2), 1.0, 6));
}

TEST_CASE(
    "decimate keeps the bound on meshes far away, tiny, at the origin or with non-finite "
    "vertices") {
  // Scaled by 1e30 and to near FLT_MAX: rounding dwarfs any bound; nothing
  // may crash, and what is returned must hold the bound.
  for (const float scale : {1e30f, 3e37f, 1e-30f, 1e-38f}) {
    INFO("scale " << scale);
    Mesh mesh = bumpyWall(8);
    for (auto& v : mesh.vertices_s) v *= scale;
    checkDecimateEverywhere(mesh);
  }
  // Every vertex at the sensor origin, and one vertex there.
  Mesh origin = bumpyWall(6);
  for (auto& v : origin.vertices_s) v = V3f::Zero();
  checkDecimateEverywhere(origin);
  Mesh one = bumpyWall(6);
  one.vertices_s[gridId(6, 3, 3)] = V3f::Zero();
  checkDecimateEverywhere(one);
  // Denormal offsets on a plain wall.
  Mesh denormal = bumpyWall(8);
  for (std::size_t i = 0; i < denormal.vertices_s.size(); i += 3) {
    denormal.vertices_s[i].y() += std::numeric_limits<float>::denorm_min();
  }
  checkDecimateEverywhere(denormal);
  // NaN and infinite coordinates in a few vertices.
  Mesh nonfinite = bumpyWall(8);
  nonfinite.vertices_s[gridId(8, 2, 2)].x() = kNaN;
  nonfinite.vertices_s[gridId(8, 5, 5)] = V3f(kInf, 0, 0);
  nonfinite.vertices_s[gridId(8, 8, 0)].z() = -kInf;
  nonfinite.vertices_s[gridId(8, 6, 2)] = V3f(kNaN, kNaN, kNaN);
  checkDecimateEverywhere(nonfinite);
  // No triangles, and a triangle naming a missing vertex.
  Mesh empty = bumpyWall(4);
  empty.triangles.clear();
  Mesh cleared = empty;
  REQUIRE(ta::meshing::decimate(cleared, {}).ok());
  CHECK(cleared.vertices_s.empty());
  Mesh dangling = bumpyWall(4);
  dangling.triangles.push_back({0, 1, static_cast<std::uint32_t>(dangling.vertices_s.size())});
  const auto refused = ta::meshing::decimate(dangling, {});
  REQUIRE_FALSE(refused.ok());
  CHECK(refused.error().where == "decimate");
}

TEST_CASE(
    "decimate on the pipeline's own mesh of a random cloud keeps the bound at every parameter "
    "limit") {
  // Rough full-resolution meshes from the pipeline, decimated directly.
  std::mt19937 rng(31);
  std::vector<V3f> field;
  for (int k = 0; k < 2000; ++k) {
    const double az = (uniform01(rng) - 0.5) * 30 * kDeg, el = (uniform01(rng) - 0.5) * 30 * kDeg;
    field.push_back(polar(az, el, 10 + 0.05 * uniform01(rng)));
  }
  ta::meshing::MeshingParams keep_all;
  keep_all.decimation.target_ratio = 0;
  const ta::meshing::MeshedScan meshed = meshOk(scanOf(field), keep_all);
  checkDecimateEverywhere(meshed.full_resolution, false);
}

TEST_CASE(
    "a bound below a micrometre is refused, naming the field, not failed as an internal error") {
  ta::Scan scan;
  scan.cloud.points_s = {{5.03f, -0.67f, -0.42f}, {5.2f, 0.42f, -0.65f}, {5.01f, 0.03f, 0.66f}};
  for (const double bound : {1e-17, 1e-300, 9e-7}) {
    ta::meshing::MeshingParams params;
    params.decimation.max_error_m = bound;
    params.decimation.target_ratio = 0;
    const auto meshed = ta::meshing::meshScan(scan, params);
    REQUIRE_FALSE(meshed.ok());
    CHECK(meshed.error().code == ta::ErrorCode::kInvalid);
    CHECK(meshed.error().where == "decimation.max_error_m");
  }
  ta::meshing::MeshingParams params;
  params.decimation.max_error_m = 1e-6;
  CHECK(ta::meshing::meshScan(scan, params).ok());
}

TEST_CASE(
    "a field of view too narrow for a scanner is refused before it can blow up the coverage") {
  ta::Scan scan;
  scan.cloud.points_s = {{2, -1, -0.5f}, {2, 1, -0.5f}, {4, 0, -0.5f}, {3, 0.2f, -0.5f}};
  for (const double fov : {1e-310, 5e-324, 0.001}) {
    scan.meta.sensor.hfov_deg = fov;
    const auto meshed = ta::meshing::meshScan(scan, {});
    REQUIRE_FALSE(meshed.ok());
    CHECK(meshed.error().where == "sensor.hfov_deg");
  }
  scan.meta.sensor.hfov_deg = 40;
  scan.meta.sensor.vfov_deg = 1e-9;
  const auto meshed = ta::meshing::meshScan(scan, {});
  REQUIRE_FALSE(meshed.ok());
  CHECK(meshed.error().where == "sensor.vfov_deg");
}

TEST_CASE("decimate refuses a mesh with a non-finite vertex and leaves it unchanged") {
  Mesh mesh;
  mesh.vertices_s = {
      {5, 0, 0}, {5, 1, 0}, {5, 0, 1}, {5, 1, std::numeric_limits<float>::quiet_NaN()}};
  mesh.triangles = {{0, 1, 2}, {1, 3, 2}};
  const Mesh before = mesh;
  const auto report = ta::meshing::decimate(mesh, {0.9, 0.015, 0.0});
  REQUIRE_FALSE(report.ok());
  CHECK(report.error().code == ta::ErrorCode::kInvalid);
  CHECK(report.error().where == "decimate");
  CHECK(mesh.triangles == before.triangles);
  CHECK(mesh.vertices_s.size() == before.vertices_s.size());
}

TEST_CASE(
    "a lone triangle hanging off a vertex inside a closed fan is kept, not dropped unmeasured") {
  // A flat wall whose interior vertices v each carry a fin: one triangle
  // (v, u, w) of its own, u 5 mm in front of v, w 0.3 m out. Collapsing v onto
  // u kills the fin and leaves w with no triangle: w would leave the mesh
  // without ever being measured. v is two fans meeting (its closed disk and
  // the fin), so it must be left as it is; the decimation then succeeds and
  // every fin tip stays on the mesh.
  const int n = 12;
  Mesh mesh = wallGrid(n, n, 0.1, [](double, double) { return 0.0; });
  std::vector<V3f> tips;
  for (int j = 2; j < n - 1; j += 3) {
    for (int i = 2; i < n - 1; i += 3) {
      const std::uint32_t v = gridId(n, i, j);
      const auto u = static_cast<std::uint32_t>(mesh.vertices_s.size());
      const V3f at = mesh.vertices_s[v];
      mesh.vertices_s.push_back(at + V3f(-0.005f, 0.002f, 0.001f));
      mesh.vertices_s.push_back(at + V3f(-0.3f, 0.04f, 0.03f));
      tips.push_back(mesh.vertices_s.back());
      mesh.triangles.push_back({v, u, u + 1});
    }
  }
  for (const double target : {0.5, 0.9, 0.999}) {
    for (const double max_error : {0.015, 0.1}) {
      INFO("target_ratio " << target << " max_error_m " << max_error);
      Mesh decimated = mesh;
      const auto report = ta::meshing::decimate(decimated, {target, max_error, 0.0});
      if (!report.ok()) FAIL(report.error().message());
      CHECK(report->measured_max_error_m <= max_error);
      CHECK(ta::meshing::measureMaxError(tips, decimated) <= max_error);
      CHECK(ta::meshing::measureMaxError(usedVertices(mesh), decimated) <= max_error);
    }
  }
  checkDecimateEverywhere(mesh);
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
