#include "ta/meshing/triangulate.hpp"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdio>
#include <limits>
#include <numbers>
#include <set>

#include "support/scenes.hpp"
#include "ta/meshing/pipeline.hpp"

namespace {

using ta::PointCloud;
using ta::meshing::CropParams;
using ta::meshing::triangulateScan;
using ta::scenes::kDegToRad;
using ta::scenes::Part;

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();

// A point of the given range and direction in S.
Eigen::Vector3f pointAt(double range_m, double az_rad, double el_rad) {
  return Eigen::Vector3f(static_cast<float>(range_m * std::cos(el_rad) * std::cos(az_rad)),
                         static_cast<float>(range_m * std::cos(el_rad) * std::sin(az_rad)),
                         static_cast<float>(range_m * std::sin(el_rad)));
}

// A small raster of points at 10 m, 1 deg apart.
PointCloud smallRaster(int columns, int rows) {
  PointCloud cloud;
  for (int r = 0; r < rows; ++r) {
    for (int c = 0; c < columns; ++c)
      cloud.points_s.push_back(pointAt(10.0, c * kDegToRad, -r * kDegToRad));
  }
  return cloud;
}

double angleBetween(const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
  const Eigen::Vector3d u = a.cast<double>().normalized(), v = b.cast<double>().normalized();
  return std::atan2(u.cross(v).norm(), u.dot(v));
}

double longestAngularEdge(const ta::Mesh& mesh, const ta::Triangle& t) {
  return std::max({angleBetween(mesh.vertices_s[t[0]], mesh.vertices_s[t[1]]),
                   angleBetween(mesh.vertices_s[t[1]], mesh.vertices_s[t[2]]),
                   angleBetween(mesh.vertices_s[t[2]], mesh.vertices_s[t[0]])});
}

// Whether a triangle's vertices all lie in one raster row or one column: the
// slivers a convex hull lays along a border.
bool inOneRasterLine(const ta::scenes::ScenePoints& scene, const std::vector<std::uint32_t>& source,
                     const ta::Triangle& t) {
  const auto row = [&](int k) { return scene.row[source[t[k]]]; };
  const auto col = [&](int k) { return scene.column[source[t[k]]]; };
  return (row(0) == row(1) && row(1) == row(2)) || (col(0) == col(1) && col(1) == col(2));
}

// Every vertex is the input point source_index names.
void requireSourcesMatch(const ta::meshing::Triangulation& tri, const PointCloud& cloud) {
  REQUIRE(tri.source_index.size() == tri.mesh.vertices_s.size());
  for (std::size_t i = 0; i < tri.source_index.size(); ++i) {
    REQUIRE(tri.source_index[i] < cloud.size());
    REQUIRE(tri.mesh.vertices_s[i] == cloud.points_s[tri.source_index[i]]);
  }
}

}  // namespace

TEST_CASE("crop parameters outside their ranges are rejected, naming the field", "[triangulate]") {
  CropParams p;
  REQUIRE(ta::meshing::validateCropParams(p).ok());
  SECTION("max_range_m") {
    for (const double bad : {0.0, -1.0, std::numeric_limits<double>::quiet_NaN(), 1e9}) {
      p.max_range_m = bad;
      const auto s = ta::meshing::validateCropParams(p, "crop");
      REQUIRE_FALSE(s.ok());
      CHECK(s.error().where == "crop.max_range_m");
    }
  }
  SECTION("duplicate_angle_rad") {
    for (const double bad : {0.0, -1e-6, 1.0, std::numeric_limits<double>::infinity()}) {
      p.duplicate_angle_rad = bad;
      const auto s = ta::meshing::validateCropParams(p, "meshing.crop");
      REQUIRE_FALSE(s.ok());
      CHECK(s.error().where == "meshing.crop.duplicate_angle_rad");
    }
  }
  SECTION("triangulateScan refuses them too") {
    p.max_range_m = -5;
    const auto r = triangulateScan(smallRaster(5, 5), p);
    REQUIRE_FALSE(r.ok());
    CHECK(r.error().where == "crop.max_range_m");
  }
}

TEST_CASE("crop drops non-finite, zero-range and out-of-range points and counts each",
          "[triangulate]") {
  PointCloud cloud = smallRaster(6, 5);  // 30 good points
  cloud.points_s.insert(cloud.points_s.begin() + 3, Eigen::Vector3f(kNaN, 1, 1));
  cloud.points_s.push_back(Eigen::Vector3f(1, kInf, 1));
  cloud.points_s.push_back(Eigen::Vector3f(1, 1, -kInf));
  cloud.points_s.push_back(Eigen::Vector3f(0, 0, 0));
  cloud.points_s.push_back(Eigen::Vector3f(0.0004f, 0.0003f, 0.0f));  // 0.5 mm
  cloud.points_s.push_back(pointAt(50.5, 0.01, -0.01));
  cloud.points_s.push_back(pointAt(1e4, 0.02, -0.02));
  cloud.points_s.push_back(pointAt(49.9, 0.5 * kDegToRad, -0.5 * kDegToRad));  // kept: within range

  const auto r = triangulateScan(cloud, CropParams{});
  REQUIRE(r.ok());
  const auto& rep = r->report;
  CHECK(rep.input_points == 38);
  CHECK(rep.dropped_non_finite == 3);
  CHECK(rep.dropped_zero_range == 2);
  CHECK(rep.dropped_beyond_range == 2);
  CHECK(rep.merged_duplicates == 0);
  CHECK(rep.vertices == 31);
  CHECK(rep.triangles == r->mesh.triangles.size());
  CHECK_FALSE(rep.full_circle);
  requireSourcesMatch(*r, cloud);

  SECTION("max_range_m is the limit") {
    CropParams p;
    p.max_range_m = 20;
    const auto near = triangulateScan(cloud, p);
    REQUIRE(near.ok());
    CHECK(near->report.dropped_beyond_range == 3);
    CHECK(near->report.vertices == 30);
  }
}

TEST_CASE("points in the same direction are merged, the first one kept, not fatal",
          "[triangulate]") {
  PointCloud cloud = smallRaster(5, 5);
  // Point 7 again at another range, and point 12 exactly again, twice.
  const Eigen::Vector3f again7 = cloud.points_s[7] * 1.5f;
  cloud.points_s.push_back(again7);
  cloud.points_s.push_back(cloud.points_s[12]);
  cloud.points_s.push_back(cloud.points_s[12]);

  const auto r = triangulateScan(cloud, CropParams{});
  REQUIRE(r.ok());
  CHECK(r->report.merged_duplicates == 3);
  CHECK(r->report.vertices == 25);
  requireSourcesMatch(*r, cloud);
  // The first in input order is the one kept.
  std::vector<std::uint32_t> sorted = r->source_index;
  std::sort(sorted.begin(), sorted.end());
  CHECK(sorted.back() == 24);
  // A 5 x 5 grid: 2 per cell, plus at most one sliver per border point that
  // float rounding puts a hair inside the hull.
  CHECK(r->mesh.triangles.size() >= 32);
  CHECK(r->mesh.triangles.size() <= 32 + 12);
}

TEST_CASE("duplicates merge across azimuth +-pi and in bulk, leaving the mesh they would have made",
          "[triangulate]") {
  ta::scenes::Raster raster;
  raster.full_circle = true;
  raster.columns = 360;
  raster.rows = 20;
  raster.el_top_rad = -5 * kDegToRad;
  raster.el_bottom_rad = -40 * kDegToRad;
  const ta::scenes::ScenePoints scene = ta::scenes::scan(ta::scenes::flatGround(0.5), raster);
  const auto plain = triangulateScan(scene.cloud, CropParams{});
  REQUIRE(plain.ok());
  REQUIRE(plain->report.merged_duplicates == 0);

  SECTION("one direction written as azimuth pi and as -pi") {
    PointCloud cloud = scene.cloud;
    const double el =
        raster.elevationOf(10) + 0.5 * (raster.elevationOf(11) - raster.elevationOf(10));
    cloud.points_s.push_back(pointAt(2.0, std::numbers::pi - 2e-7, el));
    cloud.points_s.push_back(
        pointAt(2.0, -std::numbers::pi + 2e-7, el));  // 0.4 urad away, across the seam
    const auto r = triangulateScan(cloud, CropParams{});
    REQUIRE(r.ok());
    CHECK(r->report.merged_duplicates == 1);
    CHECK(r->report.vertices == scene.size() + 1);
    CHECK(std::count(r->source_index.begin(), r->source_index.end(), scene.size()) == 1);
    CHECK(std::count(r->source_index.begin(), r->source_index.end(), scene.size() + 1) == 0);
    // Still a closed band: one more vertex, two more triangles.
    CHECK(r->mesh.triangleCount() == plain->mesh.triangleCount() + 2);
  }
  SECTION("every point twice") {
    PointCloud cloud = scene.cloud;
    for (const auto& q : scene.cloud.points_s) cloud.points_s.push_back(q * 1.01f);
    const auto r = triangulateScan(cloud, CropParams{});
    REQUIRE(r.ok());
    CHECK(r->report.merged_duplicates == scene.size());
    CHECK(r->source_index == plain->source_index);
    CHECK(r->mesh.triangles == plain->mesh.triangles);
  }
}

TEST_CASE("points closer than duplicate_angle_rad merge, points farther apart do not",
          "[triangulate]") {
  PointCloud cloud = smallRaster(4, 4);
  const double az = 1.5 * kDegToRad, el = -1.5 * kDegToRad;  // the middle of a cell
  cloud.points_s.push_back(pointAt(10, az, el));
  cloud.points_s.push_back(pointAt(10, az + 1e-7, el));  // 0.1 urad: the same direction
  cloud.points_s.push_back(pointAt(10, az, el + 2e-5));  // 20 urad: another direction
  CropParams p;
  p.duplicate_angle_rad = 1e-5;
  const auto r = triangulateScan(cloud, p);
  REQUIRE(r.ok());
  CHECK(r->report.merged_duplicates == 1);
  CHECK(r->report.vertices == 18);
  const std::set<std::uint32_t> sources(r->source_index.begin(), r->source_index.end());
  CHECK(sources.count(16) == 1);
  CHECK(sources.count(17) == 0);
  CHECK(sources.count(18) == 1);

  SECTION("a larger tolerance merges the third one too") {
    p.duplicate_angle_rad = 1e-4;
    const auto wide = triangulateScan(cloud, p);
    REQUIRE(wide.ok());
    CHECK(wide->report.merged_duplicates == 2);
  }
}

TEST_CASE("fewer than three usable points is a crop error that says what was dropped",
          "[triangulate]") {
  PointCloud cloud;
  SECTION("empty") {}
  SECTION("two points") {
    cloud.points_s = {pointAt(5, 0, 0), pointAt(5, 0.1, 0.1)};
  }
  SECTION("all NaN") {
    cloud.points_s.assign(100, Eigen::Vector3f(kNaN, kNaN, kNaN));
  }
  SECTION("all beyond range but two") {
    cloud = smallRaster(10, 10);
    for (std::size_t i = 2; i < cloud.size(); ++i) cloud.points_s[i] *= 10.0f;
  }
  SECTION("all duplicates of one point") {
    cloud.points_s.assign(1000, pointAt(7, 0.2, -0.1));
  }
  SECTION("duplicates of two directions at many ranges") {
    for (int i = 0; i < 50; ++i) {
      cloud.points_s.push_back(pointAt(5 + 0.1 * i, 0.2, -0.1));
      cloud.points_s.push_back(pointAt(5 + 0.1 * i, 0.3, -0.1));
    }
  }
  const auto r = triangulateScan(cloud, CropParams{});
  REQUIRE_FALSE(r.ok());
  CHECK(r.error().code == ta::ErrorCode::kInvalid);
  CHECK(r.error().where == "crop");
  CHECK_THAT(r.error().detail, Catch::Contains("fewer than 3 usable points"));
  CHECK_THAT(r.error().detail, Catch::Contains(std::to_string(cloud.size()) + " input points"));
}

TEST_CASE(
    "checkTriangulable refuses fewer than 3 points after the crop and directions on one line, and "
    "takes a scan whose far points the crop drops",
    "[triangulate]") {
  const CropParams params;
  // Far, NaN and zero-range points are dropped, not refused: a raster remains.
  PointCloud mixed = smallRaster(5, 5);
  mixed.points_s.push_back(pointAt(80.0, 0.3, 0.1));
  mixed.points_s.push_back({kNaN, 0.0f, 1.0f});
  mixed.points_s.push_back({0.0f, 0.0f, 0.0f});
  CHECK(ta::meshing::checkTriangulable(mixed, params).ok());

  PointCloud far;
  for (int i = 0; i < 50; ++i) far.points_s.push_back(pointAt(60.0 + i, i * kDegToRad, 0.0));
  far.points_s.push_back(pointAt(10.0, 0.0, 0.0));
  far.points_s.push_back(pointAt(10.0, 0.1, 0.0));
  const auto few = ta::meshing::checkTriangulable(far, params);
  REQUIRE_FALSE(few.ok());
  CHECK(few.error().code == ta::ErrorCode::kUnprocessable);
  CHECK(few.error().where == "points");
  CHECK_THAT(few.error().detail, Catch::Contains("fewer than 3 usable points"));
  CHECK_THAT(few.error().detail, Catch::Contains("50 beyond 50 m"));

  // A column of directions (one azimuth), however many points: a line.
  PointCloud column;
  for (int i = 0; i < 40; ++i) column.points_s.push_back(pointAt(10.0, 0.2, -i * kDegToRad));
  const auto line = ta::meshing::checkTriangulable(column, params);
  REQUIRE_FALSE(line.ok());
  CHECK(line.error().code == ta::ErrorCode::kUnprocessable);
  CHECK_THAT(line.error().detail, Catch::Contains("collinear"));
  // Three copies of one direction merge to one point: too few.
  PointCloud same;
  for (double r : {5.0, 6.0, 7.0}) same.points_s.push_back(pointAt(r, 0.2, 0.1));
  const auto merged = ta::meshing::checkTriangulable(same, params);
  REQUIRE_FALSE(merged.ok());
  CHECK_THAT(merged.error().detail, Catch::Contains("fewer than 3"));
  // What checkTriangulable takes, the triangulation takes too.
  CHECK(triangulateScan(mixed, params).ok());
  CHECK_FALSE(triangulateScan(column, params).ok());

  // Three points in three directions off one line: a triangle, taken and meshed.
  PointCloud three;
  three.points_s = {pointAt(5.0, 0.1, -0.1), pointAt(6.0, 0.2, -0.1), pointAt(7.0, 0.15, -0.2)};
  CHECK(ta::meshing::checkTriangulable(three, params).ok());
  const auto meshed = triangulateScan(three, params);
  REQUIRE(meshed.ok());
  CHECK(meshed->mesh.triangles.size() == 1);
  // The same three directions, a fourth point far beyond the range and a
  // NaN: still taken (dropping them is the crop's job).
  PointCloud three_and_far = three;
  three_and_far.points_s.push_back(pointAt(90.0, 0.5, 0.0));
  three_and_far.points_s.push_back({kNaN, 1.0f, 0.0f});
  CHECK(ta::meshing::checkTriangulable(three_and_far, params).ok());
  // Two directions, each seen at several ranges: fewer than 3 after merging.
  PointCloud two;
  for (double r : {4.0, 5.0, 6.0}) {
    two.points_s.push_back(pointAt(r, 0.1, -0.1));
    two.points_s.push_back(pointAt(r, 0.3, -0.2));
  }
  const auto two_directions = ta::meshing::checkTriangulable(two, params);
  REQUIRE_FALSE(two_directions.ok());
  CHECK(two_directions.error().code == ta::ErrorCode::kUnprocessable);
  CHECK_THAT(two_directions.error().detail, Catch::Contains("fewer than 3"));
}

TEST_CASE(
    "checkTriangulable refuses directions all in one plane through the sensor, which no "
    "triangle faces and meshing would fail on",
    "[triangulate]") {
  const CropParams params;
  // A tilted plane through the sensor: a great circle, not a line in
  // (azimuth, elevation), so the line test alone lets it through.
  const Eigen::Vector3d u = Eigen::Vector3d(1, 0, 0);
  const Eigen::Vector3d v = Eigen::Vector3d(0, 1, 0.6).normalized();
  PointCloud circle;
  for (int i = 0; i < 60; ++i) {
    const double t = -0.6 + 0.02 * i;
    circle.points_s.push_back(
        ((std::cos(t) * u + std::sin(t) * v) * (4.0 + 0.05 * i)).cast<float>());
  }
  const auto refused = ta::meshing::checkTriangulable(circle, params);
  REQUIRE_FALSE(refused.ok());
  CHECK(refused.error().code == ta::ErrorCode::kUnprocessable);
  CHECK(refused.error().where == "points");
  CHECK_THAT(refused.error().detail, Catch::Contains("one plane through the sensor"));
  // Meshing it would fail after the acknowledgement: float rounding
  // leaves slivers the triangulation keeps, seen edge-on, then shadows.
  ta::Scan scan;
  scan.cloud = circle;
  const auto meshed = ta::meshing::meshScan(scan, ta::meshing::MeshingParams{});
  REQUIRE_FALSE(meshed.ok());
  CHECK_THAT(meshed.error().detail, Catch::Contains("no triangle is left"));
  // One point off that plane by a degree: a surface, taken and meshed.
  PointCloud off = circle;
  off.points_s.push_back(pointAt(5.0, 0.05, 0.03 + 1.0 * kDegToRad));
  CHECK(ta::meshing::checkTriangulable(off, params).ok());
  scan.cloud = off;
  CHECK(ta::meshing::meshScan(scan, ta::meshing::MeshingParams{}).ok());
}

TEST_CASE("usable points all collinear in angle space are a triangulate error", "[triangulate]") {
  PointCloud cloud;
  SECTION("a horizontal row on the horizon") {
    for (int i = 0; i < 200; ++i)
      cloud.points_s.push_back(pointAt(3 + 0.01 * i, (i - 100) * 0.1 * kDegToRad, 0));
  }
  SECTION("a vertical column, with NaNs and duplicates mixed in") {
    for (int i = 0; i < 200; ++i) {
      cloud.points_s.push_back(pointAt(8, 0.3, (i - 100) * 0.1 * kDegToRad));
      cloud.points_s.push_back(Eigen::Vector3f(kNaN, 0, 0));
      cloud.points_s.push_back(pointAt(9, 0.3, (i - 100) * 0.1 * kDegToRad));
    }
  }
  SECTION("a slanted line, three points") {
    cloud.points_s = {pointAt(4, 0.1, 0.1), pointAt(4, 0.2, 0.2), pointAt(4, 0.3, 0.3)};
  }
  SECTION("a tilted great circle: a curve in angle space, but no solid angle") {
    // Directions in the plane z = 0.5 y through the sensor.
    for (int i = 0; i < 100; ++i) {
      const double t = (i - 50) * 0.5 * kDegToRad;
      const Eigen::Vector3d d(std::cos(t), std::sin(t), 0.5 * std::sin(t));
      cloud.points_s.push_back((5.0 * d.normalized()).cast<float>());
    }
  }
  const auto r = triangulateScan(cloud, CropParams{});
  REQUIRE_FALSE(r.ok());
  CHECK(r.error().code == ta::ErrorCode::kInvalid);
  CHECK(r.error().where == "triangulate");
  CHECK_THAT(r.error().detail, Catch::Contains("collinear") || Catch::Contains("plane through"));
}

TEST_CASE(
    "a raster triangulates into two triangles per cell, wound counter-clockwise from the sensor",
    "[triangulate]") {
  // Flat ground from a 0.5 m mast, the paper's 40 x 40 deg raster pitched
  // down 10 deg, out to 50 m: ~31k points.
  const ta::scenes::Raster raster = ta::scenes::squareRaster(40, 40, 0.195, -10);
  const ta::scenes::ScenePoints scene = ta::scenes::scan(ta::scenes::flatGround(0.5), raster);
  REQUIRE(scene.size() > 25000);
  const auto r = triangulateScan(scene.cloud, CropParams{});
  REQUIRE(r.ok());
  const ta::Mesh& mesh = r->mesh;
  CHECK(r->report.vertices == scene.size());
  CHECK_FALSE(r->report.full_circle);
  requireSourcesMatch(*r, scene.cloud);

  // A grid of R rows (of varying length) holds about 2 triangles per vertex
  // less one per boundary vertex.
  const double per_vertex = static_cast<double>(mesh.triangleCount()) / mesh.vertexCount();
  CHECK(per_vertex > 1.95);
  CHECK(per_vertex < 2.0);

  // det[a, b, c] < 0 for every triangle: the winding depends only on the
  // directions, so it holds for any surface.
  std::size_t wrong = 0;
  for (const auto& t : mesh.triangles) wrong += ta::scenes::windingSign(mesh, t) < 0 ? 0 : 1;
  CHECK(wrong == 0);
  // The normals of ground triangles point up, toward the sensor's side.
  std::size_t down = 0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices_s[t[0]].cast<double>();
    const Eigen::Vector3d n =
        (mesh.vertices_s[t[1]].cast<double>() - a).cross(mesh.vertices_s[t[2]].cast<double>() - a);
    // Ground normal in S: +z of R pitched by -10 deg, i.e. (sin 10, 0, cos 10).
    down +=
        n.dot(Eigen::Vector3d(std::sin(10 * kDegToRad), 0, std::cos(10 * kDegToRad))) > 0 ? 0 : 1;
  }
  CHECK(down == 0);
  // Interior triangles join raster neighbours: a triangle with an edge
  // longer than a cell's diagonal is one of the slivers the convex hull lays
  // along a border row or column, or lies in the bay the 50 m cut leaves.
  std::size_t long_edges = 0, long_inside = 0;
  const double diagonal = std::sqrt(2.0) * 0.195 * kDegToRad * 1.01;
  for (const auto& t : mesh.triangles) {
    if (longestAngularEdge(mesh, t) <= diagonal) continue;
    ++long_edges;
    const double far = std::max(
        {mesh.vertices_s[t[0]].norm(), mesh.vertices_s[t[1]].norm(), mesh.vertices_s[t[2]].norm()});
    if (!inOneRasterLine(scene, r->source_index, t) && far < 35) ++long_inside;
  }
  CHECK(long_inside == 0);
  CHECK(long_edges < 0.02 * mesh.triangleCount());
}

TEST_CASE(
    "a plane tilted 30 deg comes out flat, every triangle facing the sensor along the plane normal",
    "[triangulate]") {
  const ta::scenes::ScenePoints scene = ta::scenes::scan(
      ta::scenes::tiltedPlane(30, 0.5), ta::scenes::squareRaster(30, 30, 0.5, -10));
  REQUIRE(scene.size() == 61u * 61u);
  const auto r = triangulateScan(scene.cloud, CropParams{});
  REQUIRE(r.ok());
  // The plane's normal in R is +z turned 30 deg toward the sensor (-x);
  // in S, pitched by -10 deg, it is that rotated back.
  const double t = 30 * kDegToRad, p = -10 * kDegToRad;
  const Eigen::Vector3d n_r(-std::sin(t), 0, std::cos(t));
  const Eigen::Vector3d n_s(std::cos(p) * n_r.x() + std::sin(p) * n_r.z(), n_r.y(),
                            -std::sin(p) * n_r.x() + std::cos(p) * n_r.z());
  std::size_t checked = 0, off = 0;
  for (const auto& tri : r->mesh.triangles) {
    if (inOneRasterLine(scene, r->source_index, tri)) continue;  // border slivers: no usable normal
    const Eigen::Vector3d a = r->mesh.vertices_s[tri[0]].cast<double>();
    const Eigen::Vector3d n = (r->mesh.vertices_s[tri[1]].cast<double>() - a)
                                  .cross(r->mesh.vertices_s[tri[2]].cast<double>() - a)
                                  .normalized();
    ++checked;
    off += n.dot(n_s) > 0.9999 ? 0 : 1;
  }
  CHECK(checked >= 2u * 60u * 60u);
  CHECK(off == 0);
}

TEST_CASE(
    "the tunnel comes out as a tube: floor and roof at the same x, y, no triangle from floor to "
    "roof",
    "[triangulate]") {
  constexpr double kRadius = 0.8, kAxisZ = 0.3;
  const ta::scenes::ScenePoints scene = ta::scenes::scan(ta::scenes::tube(kRadius, kAxisZ, 6.0),
                                                         ta::scenes::squareRaster(40, 40, 0.4));
  const auto r = triangulateScan(scene.cloud, CropParams{});
  REQUIRE(r.ok());
  const ta::Mesh& mesh = r->mesh;
  REQUIRE(mesh.vertexCount() == scene.size());

  // Count the triangles above (x, y) = (4, 0.02), on the floor and on the
  // roof; a 2.5D (x-y) Delaunay would give one curtain instead.
  const Eigen::Vector2d probe(4.0, 0.02);
  const double half_chord = std::sqrt(kRadius * kRadius - probe.y() * probe.y());
  int floor = 0, roof = 0, floor_to_roof = 0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices_s[t[0]].cast<double>();
    const Eigen::Vector3d b = mesh.vertices_s[t[1]].cast<double>();
    const Eigen::Vector3d c = mesh.vertices_s[t[2]].cast<double>();
    const double lo = std::min({a.z(), b.z(), c.z()}), hi = std::max({a.z(), b.z(), c.z()});
    if (lo < kAxisZ - 0.5 * kRadius && hi > kAxisZ + 0.5 * kRadius) ++floor_to_roof;
    // Barycentric coordinates of the probe in the triangle's x-y shadow.
    const Eigen::Vector2d ab = (b - a).head<2>(), ac = (c - a).head<2>(), ap = probe - a.head<2>();
    const double det = ab.x() * ac.y() - ab.y() * ac.x();
    if (std::abs(det) < 1e-12) continue;
    const double u = (ap.x() * ac.y() - ap.y() * ac.x()) / det;
    const double v = (ab.x() * ap.y() - ab.y() * ap.x()) / det;
    if (u < 0 || v < 0 || u + v > 1) continue;
    const double z = a.z() + u * (b.z() - a.z()) + v * (c.z() - a.z());
    if (std::abs(z - (kAxisZ - half_chord)) < 0.01) ++floor;
    if (std::abs(z - (kAxisZ + half_chord)) < 0.01) ++roof;
  }
  CHECK(floor >= 1);
  CHECK(roof >= 1);
  CHECK(floor_to_roof == 0);
  // The roof is seen from below: its normals point down, toward the sensor.
  std::size_t roof_up = 0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices_s[t[0]].cast<double>();
    if (a.z() < kAxisZ + 0.7 * kRadius) continue;
    if (scene.part[t[0]] != Part::kTube || scene.part[t[1]] != Part::kTube ||
        scene.part[t[2]] != Part::kTube)
      continue;
    const Eigen::Vector3d n =
        (mesh.vertices_s[t[1]].cast<double>() - a).cross(mesh.vertices_s[t[2]].cast<double>() - a);
    roof_up += n.z() < 0 ? 0 : 1;
  }
  CHECK(roof_up == 0);
}

TEST_CASE(
    "a 360 deg pan meshes with no seam: a closed band whose only boundary is its top and bottom "
    "rows",
    "[triangulate]") {
  ta::scenes::Raster raster;
  raster.full_circle = true;
  raster.el_top_rad = -5 * kDegToRad;
  raster.el_bottom_rad = -45 * kDegToRad;
  double noise = 0;
  SECTION("a symmetric raster, 1 deg") {
    raster.columns = 360;
    raster.rows = 41;
  }
  SECTION("an odd column count, finer") {
    raster.columns = 1001;
    raster.rows = 60;
  }
  SECTION("with range noise") {
    raster.columns = 720;
    raster.rows = 30;
    noise = 0.005;
  }
  bool mirror = false;
  SECTION("mirror-symmetric to the last bit, every seam cell an exact rectangle") {
    raster.columns = 500;
    raster.rows = 30;
    mirror = true;
  }
  raster.noise_sigma_m = noise;
  ta::scenes::ScenePoints scene = ta::scenes::scan(ta::scenes::flatGround(0.5), raster);
  if (mirror) {
    // Column columns-1-c is column c mirrored in y: atan2 is odd, so the
    // azimuths are exact negatives and cells straddling +-pi are exactly
    // cocircular, where Delaunay alone would not say which diagonal to take.
    for (std::size_t i = 0; i < scene.size(); ++i) {
      const int mirrored = raster.columns - 1 - scene.column[i];
      if (mirrored >= scene.column[i]) continue;
      const std::size_t j = static_cast<std::size_t>(scene.row[i]) * raster.columns + mirrored;
      REQUIRE(scene.column[j] == mirrored);
      const Eigen::Vector3f& q = scene.cloud.points_s[j];
      scene.cloud.points_s[i] = Eigen::Vector3f(q.x(), -q.y(), q.z());
    }
  }
  REQUIRE(scene.size() == static_cast<std::size_t>(raster.columns * raster.rows));
  const auto r = triangulateScan(scene.cloud, CropParams{});
  REQUIRE(r.ok());
  const ta::Mesh& mesh = r->mesh;
  CHECK(r->report.full_circle);
  REQUIRE(mesh.vertexCount() == scene.size());
  requireSourcesMatch(*r, scene.cloud);

  std::size_t boundary = 0, over_used = 0, interior_boundary = 0;
  for (const auto& [key, count] : ta::scenes::edgeUse(mesh)) {
    if (count > 2) ++over_used;
    if (count != 1) continue;
    ++boundary;
    const int ra = scene.row[r->source_index[key >> 32]],
              rb = scene.row[r->source_index[key & 0xFFFFFFFFu]];
    const bool top = ra == 0 && rb == 0, bottom = ra == raster.rows - 1 && rb == raster.rows - 1;
    if (!top && !bottom) ++interior_boundary;
  }
  CHECK(over_used == 0);
  CHECK(interior_boundary == 0);
  std::set<std::pair<std::uint32_t, std::uint32_t>> directed;
  std::size_t reused = 0;
  for (const auto& t : mesh.triangles) {
    for (int e = 0; e < 3; ++e) reused += directed.insert({t[e], t[(e + 1) % 3]}).second ? 0 : 1;
  }
  CHECK(reused == 0);
  // Euler for an annulus: V - E + F = 0 with 3F = 2E - B, so F = 2V - B.
  // A seam crack or a doubled triangle breaks it.
  CHECK(mesh.triangleCount() == 2 * mesh.vertexCount() - boundary);
  CHECK(mesh.triangleCount() > 1.9 * mesh.vertexCount());
  std::size_t wrong = 0;
  for (const auto& t : mesh.triangles) wrong += ta::scenes::windingSign(mesh, t) < 0 ? 0 : 1;
  CHECK(wrong == 0);
  // Triangles cross the seam like any other: some use columns on both sides.
  std::size_t crossing = 0;
  for (const auto& t : mesh.triangles) {
    std::set<int> cols;
    for (const auto v : t) cols.insert(scene.column[r->source_index[v]]);
    crossing += cols.count(0) && cols.count(raster.columns - 1) ? 1 : 0;
  }
  CHECK(crossing >= static_cast<std::size_t>(2 * (raster.rows - 1)));
}

TEST_CASE("360 deg scans of scattered directions mesh with no seam, every directed edge used once",
          "[triangulate]") {
  for (const std::uint64_t seed : {1u, 2u, 3u}) {
    // Directions drawn uniformly over azimuth and -40..-5 deg elevation;
    // flat ground gives their ranges.
    PointCloud cloud;
    std::uint64_t state = seed;
    const auto uniform = [&state]() {
      state = state * 6364136223846793005ULL + 1442695040888963407ULL;
      return static_cast<double>(state >> 11) * 0x1p-53;
    };
    constexpr double kTop = -5 * kDegToRad, kBottom = -40 * kDegToRad;
    for (int i = 0; i < 20000; ++i) {
      const double az = (2 * uniform() - 1) * std::numbers::pi;
      const double el = kBottom + (kTop - kBottom) * uniform();
      cloud.points_s.push_back(pointAt(0.5 / std::sin(-el), az, el));
    }
    const auto r = triangulateScan(cloud, CropParams{});
    REQUIRE(r.ok());
    const ta::Mesh& mesh = r->mesh;
    CHECK(r->report.full_circle);
    CHECK(mesh.vertexCount() == cloud.size());
    // Overlapping or doubled triangles at the seam would use a directed
    // edge twice; a crack would leave boundary edges away from the rims.
    std::set<std::pair<std::uint32_t, std::uint32_t>> directed;
    std::size_t reused = 0;
    for (const auto& t : mesh.triangles) {
      for (int e = 0; e < 3; ++e) reused += directed.insert({t[e], t[(e + 1) % 3]}).second ? 0 : 1;
    }
    CHECK(reused == 0);
    std::size_t boundary = 0, inner_boundary = 0;
    for (const auto& [key, count] : ta::scenes::edgeUse(mesh)) {
      if (count != 1) continue;
      ++boundary;
      for (const auto v :
           {static_cast<std::uint32_t>(key >> 32), static_cast<std::uint32_t>(key & 0xFFFFFFFFu)}) {
        const double el = ta::angularOf(mesh.vertices_s[v]).elevation_rad;
        if (el < kTop - 3 * kDegToRad && el > kBottom + 3 * kDegToRad) ++inner_boundary;
      }
    }
    CHECK(inner_boundary == 0);
    CHECK(mesh.triangleCount() == 2 * mesh.vertexCount() - boundary);
  }
}

TEST_CASE("a scan missing less than 30 deg of the circle is a full circle, one missing more is not",
          "[triangulate]") {
  ta::scenes::Raster raster;
  raster.full_circle = true;
  raster.columns = 360;
  raster.rows = 20;
  raster.el_top_rad = -5 * kDegToRad;
  raster.el_bottom_rad = -40 * kDegToRad;
  ta::scenes::ScenePoints scene = ta::scenes::scan(ta::scenes::flatGround(0.5), raster);
  const auto withGap = [&](double gap_deg, double center_deg) {
    PointCloud cloud;
    for (const auto& p : scene.cloud.points_s) {
      double az = std::atan2(p.y(), p.x()) / kDegToRad - center_deg;
      az = std::remainder(az, 360.0);
      if (std::abs(az) > 0.5 * gap_deg) cloud.points_s.push_back(p);
    }
    return triangulateScan(cloud, CropParams{});
  };
  const auto small = withGap(20, 90);
  REQUIRE(small.ok());
  CHECK(small->report.full_circle);
  const auto large = withGap(40, 90);
  REQUIRE(large.ok());
  CHECK_FALSE(large->report.full_circle);
  // Either way the mesh wraps around +-pi without a gap there.
  for (const auto* r : {&small.value(), &large.value()}) {
    std::size_t crossing = 0;
    for (const auto& t : r->mesh.triangles) {
      const float x = r->mesh.vertices_s[t[0]].x() + r->mesh.vertices_s[t[1]].x() +
                      r->mesh.vertices_s[t[2]].x();
      const bool y_pos = r->mesh.vertices_s[t[0]].y() > 0 || r->mesh.vertices_s[t[1]].y() > 0 ||
                         r->mesh.vertices_s[t[2]].y() > 0;
      const bool y_neg = r->mesh.vertices_s[t[0]].y() < 0 || r->mesh.vertices_s[t[1]].y() < 0 ||
                         r->mesh.vertices_s[t[2]].y() < 0;
      crossing += x < 0 && y_pos && y_neg ? 1 : 0;
    }
    CHECK(crossing >= 2 * (20 - 1));
  }
}

TEST_CASE("a raster looking backwards across azimuth +-pi is meshed in one piece",
          "[triangulate]") {
  ta::scenes::Raster raster = ta::scenes::squareRaster(40, 30, 0.5, 0);
  raster.az_left_rad += std::numbers::pi;  // 160 .. 200 deg: straddles the seam
  raster.az_right_rad += std::numbers::pi;
  raster.el_top_rad = -5 * kDegToRad;
  raster.el_bottom_rad = -35 * kDegToRad;
  const ta::scenes::ScenePoints scene = ta::scenes::scan(ta::scenes::flatGround(0.5), raster);
  const auto r = triangulateScan(scene.cloud, CropParams{});
  REQUIRE(r.ok());
  CHECK_FALSE(r->report.full_circle);
  const ta::Mesh& mesh = r->mesh;
  // (columns - 1) x (rows - 1) cells, two triangles each (and border
  // slivers), none across the 320 deg on the other side.
  const auto cells2 = static_cast<std::size_t>(2 * (raster.columns - 1) * (raster.rows - 1));
  CHECK(mesh.triangleCount() >= cells2);
  CHECK(mesh.triangleCount() <=
        cells2 + 2 * static_cast<std::size_t>(raster.columns + raster.rows));
  // Apart from the hull's slivers along the border, every triangle joins
  // raster neighbours, and the strip across azimuth 180 deg is complete.
  std::size_t long_edges = 0, crossing = 0;
  for (const auto& t : mesh.triangles) {
    std::set<int> rows, cols;
    for (const auto v : t) {
      rows.insert(scene.row[r->source_index[v]]);
      cols.insert(scene.column[r->source_index[v]]);
    }
    if (!inOneRasterLine(scene, r->source_index, t) &&
        longestAngularEdge(mesh, t) > 1.5 * 0.5 * kDegToRad) {
      ++long_edges;
    }
    crossing += cols.count(raster.columns / 2 - 1) && cols.count(raster.columns / 2) ? 1 : 0;
  }
  REQUIRE(std::abs(raster.azimuthOf(raster.columns / 2) - std::numbers::pi) < 0.5 * kDegToRad);
  CHECK(long_edges == 0);
  CHECK(crossing >= static_cast<std::size_t>(2 * (raster.rows - 1)));
  std::size_t wrong = 0;
  for (const auto& t : mesh.triangles) wrong += ta::scenes::windingSign(mesh, t) < 0 ? 0 : 1;
  CHECK(wrong == 0);
}
