#include "ta/meshing/shadow.hpp"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <limits>
#include <numbers>
#include <unordered_set>
#include <vector>

#include "support/scenes.hpp"
#include "ta/meshing/triangulate.hpp"
#include "ta/sim/lidar.hpp"
#include "ta/sim/site.hpp"

namespace {

using ta::meshing::ShadowParams;
using ta::scenes::kDegToRad;
using ta::scenes::Part;

// The default simulated site, built once per test binary (about 0.5 s).
const ta::sim::Site& simSite() {
  static const ta::sim::Site site = ta::sim::Site::build(ta::sim::SiteParams{}).value();
  return site;
}

// A scan through the first two pipeline stages.
struct Filtered {
  ta::meshing::Triangulation tri;  // before the shadow filter
  ta::Mesh mesh;                   // after it
  ta::meshing::ShadowReport report;
  std::vector<std::uint32_t> kept;    // filtered vertex -> tri.mesh vertex
  std::vector<ta::Triangle> removed;  // in tri.mesh's numbering

  // Input point of a vertex of the filtered mesh.
  std::uint32_t source(std::uint32_t v) const { return tri.source_index[kept[v]]; }
};

std::uint64_t triangleKey(ta::Triangle t) {
  std::sort(t.begin(), t.end());
  return (static_cast<std::uint64_t>(t[0]) * 0x9E3779B97F4A7C15ULL) ^
         (static_cast<std::uint64_t>(t[1]) << 21) ^ (static_cast<std::uint64_t>(t[2]) << 42) ^ t[2];
}

Filtered filter(const ta::PointCloud& cloud, const ShadowParams& params = {}) {
  Filtered f;
  auto tri = ta::meshing::triangulateScan(cloud, ta::meshing::CropParams{});
  REQUIRE(tri.ok());
  f.tri = std::move(tri).value();
  f.mesh = f.tri.mesh;
  f.report = ta::meshing::removeShadowTriangles(f.mesh, params, &f.kept);
  std::unordered_set<std::uint64_t> survivors;
  for (const auto& t : f.mesh.triangles)
    survivors.insert(triangleKey({f.kept[t[0]], f.kept[t[1]], f.kept[t[2]]}));
  for (const auto& t : f.tri.mesh.triangles) {
    if (!survivors.count(triangleKey(t))) f.removed.push_back(t);
  }
  return f;
}

Eigen::Vector3d centroid(const ta::Mesh& mesh, const ta::Triangle& t) {
  return (mesh.vertices_s[t[0]].cast<double>() + mesh.vertices_s[t[1]].cast<double>() +
          mesh.vertices_s[t[2]].cast<double>()) /
         3.0;
}

// Raster row and column of each input point.
struct RasterIndex {
  std::vector<int> row, column;
};

// The simulator's raster (lidar.hpp): column c at azimuth hfov/2 - c * hfov /
// (n_az - 1), row r at elevation vfov/2 - r * vfov / (n_el - 1), in S.
RasterIndex simRasterIndex(const ta::sim::SimulatedScan& sim) {
  const double hfov = sim.scan.meta.sensor.hfov_deg * kDegToRad,
               vfov = sim.scan.meta.sensor.vfov_deg * kDegToRad;
  RasterIndex index;
  for (const auto& q : sim.scan.cloud.points_s) {
    const ta::AngularPoint a = ta::angularOf(q);
    index.column.push_back(static_cast<int>(
        std::lround((0.5 * hfov - a.azimuth_rad) / (hfov / (sim.azimuth_steps - 1)))));
    index.row.push_back(static_cast<int>(
        std::lround((0.5 * vfov - a.elevation_rad) / (vfov / (sim.elevation_steps - 1)))));
  }
  return index;
}

// A triangle of the unfiltered mesh that lies on its border: it touches the
// boundary, or it is one of the slivers the convex hull lays along a border
// row or column.
bool onBorder(const Filtered& f, const RasterIndex& raster, const std::vector<char>& boundary,
              const ta::Triangle& t) {
  if (boundary[t[0]] || boundary[t[1]] || boundary[t[2]]) return true;
  const auto row = [&](int k) { return raster.row[f.tri.source_index[t[k]]]; };
  const auto col = [&](int k) { return raster.column[f.tri.source_index[t[k]]]; };
  return (row(0) == row(1) && row(1) == row(2)) || (col(0) == col(1) && col(1) == col(2));
}

std::size_t boundaryEdges(const ta::Mesh& mesh) {
  std::size_t n = 0;
  for (const auto& [key, count] : ta::scenes::edgeUse(mesh)) n += count == 1 ? 1 : 0;
  return n;
}

// How many triangles join a vertex of one kind to a vertex of another.
template <typename Pred>
std::size_t countJoining(const ta::Mesh& mesh, const std::vector<ta::Triangle>& tris, Pred kindOf,
                         int a, int b) {
  (void)mesh;
  std::size_t n = 0;
  for (const auto& t : tris) {
    bool has_a = false, has_b = false;
    for (const auto v : t) {
      const int k = kindOf(v);
      has_a |= k == a;
      has_b |= k == b;
    }
    n += has_a && has_b ? 1 : 0;
  }
  return n;
}

// The boundary edges of a mesh grouped into connected loops.
std::size_t boundaryLoops(const ta::Mesh& mesh) {
  std::vector<std::uint32_t> parent(mesh.vertexCount());
  for (std::uint32_t i = 0; i < parent.size(); ++i) parent[i] = i;
  const auto find = [&](std::uint32_t x) {
    while (parent[x] != x) x = parent[x] = parent[parent[x]];
    return x;
  };
  std::vector<char> on(mesh.vertexCount(), 0);
  for (const auto& [key, count] : ta::scenes::edgeUse(mesh)) {
    if (count != 1) continue;
    const auto a = static_cast<std::uint32_t>(key >> 32),
               b = static_cast<std::uint32_t>(key & 0xFFFFFFFFu);
    on[a] = on[b] = 1;
    parent[find(a)] = find(b);
  }
  std::size_t loops = 0;
  for (std::uint32_t i = 0; i < parent.size(); ++i) loops += on[i] && find(i) == i ? 1 : 0;
  return loops;
}

ta::sim::SimulatedScan simScan(const ta::sim::RoverPose2d& pose) {
  ta::sim::ScanRequest request;
  request.rover = pose;
  auto scan = ta::sim::simulateScan(simSite(), request, ta::sim::LidarParams{});
  REQUIRE(scan.ok());
  return std::move(scan).value();
}

}  // namespace

TEST_CASE("shadow parameters outside their ranges are rejected, naming the field", "[shadow]") {
  ShadowParams p;
  REQUIRE(ta::meshing::validateShadowParams(p).ok());
  const double nan = std::numeric_limits<double>::quiet_NaN();
  SECTION("max_range_jump") {
    for (const double bad : {0.0, -3.0, nan, std::numeric_limits<double>::infinity()}) {
      p.max_range_jump = bad;
      const auto s = ta::meshing::validateShadowParams(p);
      REQUIRE_FALSE(s.ok());
      CHECK(s.error().where == "shadow.max_range_jump");
    }
  }
  SECTION("max_incidence_deg") {
    for (const double bad : {0.0, 90.5, -10.0, nan}) {
      p.max_incidence_deg = bad;
      const auto s = ta::meshing::validateShadowParams(p, "meshing.shadow");
      REQUIRE_FALSE(s.ok());
      CHECK(s.error().where == "meshing.shadow.max_incidence_deg");
    }
  }
  SECTION("max_edge_factor") {
    for (const double bad : {0.5, 0.0, nan}) {
      p.max_edge_factor = bad;
      const auto s = ta::meshing::validateShadowParams(p);
      REQUIRE_FALSE(s.ok());
      CHECK(s.error().where == "shadow.max_edge_factor");
    }
  }
}

TEST_CASE("flat open ground from a 0.5 m mast out to 50 m loses only border triangles",
          "[shadow]") {
  // The paper's setting: 40 x 40 deg raster pitched down 10 deg. At 50 m the
  // ground is seen 0.57 deg from grazing and its rows lie 12 m apart.
  ta::scenes::Raster raster = ta::scenes::squareRaster(40, 40, 0.195, -10);
  SECTION("noise-free, ~31k points") {}
  SECTION("5 mm range noise") {
    raster.noise_sigma_m = 0.005;
  }
  SECTION("finer raster, ~120k points") {
    raster = ta::scenes::squareRaster(40, 40, 0.1, -10);
  }
  const ta::scenes::ScenePoints scene = ta::scenes::scan(ta::scenes::flatGround(0.5), raster);
  const Filtered f = filter(scene.cloud);
  const double far =
      std::max_element(scene.cloud.points_s.begin(), scene.cloud.points_s.end(),
                       [](const auto& a, const auto& b) { return a.norm() < b.norm(); })
          ->norm();
  REQUIRE(far > 49.5);

  CHECK(f.report.triangles_after > 0.99 * f.report.triangles_before);
  CHECK(f.report.removed_range_jump == 0);
  const std::vector<char> boundary = ta::scenes::boundaryVertices(f.tri.mesh);
  std::size_t inside = 0;
  for (const auto& t : f.removed)
    inside += onBorder(f, {scene.row, scene.column}, boundary, t) ? 0 : 1;
  CHECK(inside == 0);
  // The far rows survive: the mesh still reaches 49 m.
  double kept_far = 0;
  for (const auto& v : f.mesh.vertices_s)
    kept_far = std::max(kept_far, static_cast<double>(v.norm()));
  CHECK(kept_far > 49);
}

TEST_CASE(
    "a box in front of a wall leaves a shadow hole in the wall, no triangle joins box and wall",
    "[shadow]") {
  // Box front face at 4 m, wall at 8 m: the box hides |y|, |z| < 1 m of it.
  const ta::scenes::ScenePoints scene =
      ta::scenes::scan(ta::scenes::boxInFrontOfWall(8.0), ta::scenes::squareRaster(40, 40, 0.25));
  const Filtered f = filter(scene.cloud);
  const auto partBefore = [&](std::uint32_t v) {
    return static_cast<int>(scene.part[f.tri.source_index[v]]);
  };
  const auto partAfter = [&](std::uint32_t v) { return static_cast<int>(scene.part[f.source(v)]); };
  const int box = static_cast<int>(Part::kBox), wall = static_cast<int>(Part::kWall);
  // The triangulation bridges them (else this test proves nothing) ...
  REQUIRE(countJoining(f.tri.mesh, f.tri.mesh.triangles, partBefore, box, wall) > 100);
  // ... and the filter cuts every bridge.
  CHECK(countJoining(f.mesh, f.mesh.triangles, partAfter, box, wall) == 0);
  CHECK(f.report.removed_range_jump > 100);
  // Nothing is left in front of the hidden part of the wall.
  std::size_t in_shadow = 0;
  for (const auto& t : f.mesh.triangles) {
    const Eigen::Vector3d c = centroid(f.mesh, t);
    in_shadow += c.x() > 6 && std::abs(c.y()) < 0.95 && std::abs(c.z()) < 0.95 ? 1 : 0;
  }
  CHECK(in_shadow == 0);
  // Three boundary loops: the wall's outline, the hole in it, the box's.
  CHECK(boundaryLoops(f.mesh) == 3);
}

TEST_CASE("a box standing on flat ground leaves a shadow hole behind it", "[shadow]") {
  // 0.4 m tall, 1 m wide and deep, its front at 5 m: from the 0.5 m mast its
  // top hides the ground from x = 6 m to 25-30 m.
  const ta::scenes::ScenePoints scene =
      ta::scenes::scan(ta::scenes::boxOnGround(5.0, 1.0, 1.0, 0.4, 0.5),
                       ta::scenes::squareRaster(40, 40, 0.195, -10));
  const Filtered f = filter(scene.cloud);
  // 0 ground in front of or beside the box, 1 ground behind it (beyond its
  // back face, inside the cone its front face hides), 2 box.
  const double p = -10 * kDegToRad;
  const auto toR = [p](const Eigen::Vector3d& q) {
    return Eigen::Vector3d(std::cos(p) * q.x() - std::sin(p) * q.z(), q.y(),
                           std::sin(p) * q.x() + std::cos(p) * q.z());
  };
  const auto kindOf = [&](const ta::Mesh& mesh, std::uint32_t v, std::uint32_t source) {
    if (scene.part[source] == Part::kBox) return 2;
    const Eigen::Vector3d q = toR(mesh.vertices_s[v].cast<double>());
    return q.x() > 6.0 && std::abs(q.y()) < 0.1 * q.x() ? 1 : 0;
  };
  const auto before = [&](std::uint32_t v) { return kindOf(f.tri.mesh, v, f.tri.source_index[v]); };
  const auto after = [&](std::uint32_t v) { return kindOf(f.mesh, v, f.source(v)); };
  REQUIRE(countJoining(f.tri.mesh, f.tri.mesh.triangles, before, 2, 1) > 50);
  CHECK(countJoining(f.mesh, f.mesh.triangles, after, 2, 1) == 0);
  // The box and the ground in front of it still meet along its foot.
  CHECK(countJoining(f.mesh, f.mesh.triangles, after, 2, 0) > 20);
  // No triangle hangs over the hidden ground (in R: x from 6.5 to 24 m
  // inside the box's silhouette).
  std::size_t over_shadow = 0;
  for (const auto& t : f.mesh.triangles) {
    const Eigen::Vector3d c_r = toR(centroid(f.mesh, t));
    over_shadow += c_r.x() > 6.5 && c_r.x() < 24 && std::abs(c_r.y()) < 0.4 * c_r.x() / 6.0 ? 1 : 0;
  }
  CHECK(over_shadow == 0);
  CHECK(f.report.triangles_after > 0.98 * f.report.triangles_before);
}

TEST_CASE(
    "the shadow report counts each removed triangle once and kept_index names the surviving "
    "vertices",
    "[shadow]") {
  const ta::scenes::ScenePoints scene =
      ta::scenes::scan(ta::scenes::boxOnGround(), ta::scenes::squareRaster(40, 40, 0.3, -10));
  const Filtered f = filter(scene.cloud);
  const ta::meshing::ShadowReport& r = f.report;
  CHECK(r.triangles_before == f.tri.mesh.triangleCount());
  CHECK(r.triangles_after == f.mesh.triangleCount());
  CHECK(r.triangles_before ==
        r.triangles_after + r.removed_range_jump + r.removed_incidence + r.removed_size);
  CHECK(f.removed.size() == r.triangles_before - r.triangles_after);
  CHECK(r.removed_range_jump > 0);
  CHECK(r.removed_size > 0);
  CHECK(f.mesh.vertexCount() + r.vertices_dropped == f.tri.mesh.vertexCount());
  REQUIRE(f.kept.size() == f.mesh.vertexCount());
  CHECK(std::is_sorted(f.kept.begin(), f.kept.end()));
  for (std::size_t i = 0; i < f.kept.size(); ++i) {
    REQUIRE(f.mesh.vertices_s[i] == f.tri.mesh.vertices_s[f.kept[i]]);
  }
  // Every vertex left is used.
  std::vector<char> used(f.mesh.vertexCount(), 0);
  for (const auto& t : f.mesh.triangles) used[t[0]] = used[t[1]] = used[t[2]] = 1;
  CHECK(std::count(used.begin(), used.end(), 0) == 0);

  SECTION("kept_index may be null") {
    ta::Mesh mesh = f.tri.mesh;
    const ta::meshing::ShadowReport again =
        ta::meshing::removeShadowTriangles(mesh, ShadowParams{});
    CHECK(again.triangles_after == r.triangles_after);
    CHECK(mesh.vertexCount() == f.mesh.vertexCount());
  }
  SECTION("an empty mesh stays empty") {
    ta::Mesh empty;
    std::vector<std::uint32_t> kept{7};
    const ta::meshing::ShadowReport none =
        ta::meshing::removeShadowTriangles(empty, ShadowParams{}, &kept);
    CHECK(none.triangles_before == 0);
    CHECK(none.angular_spacing_rad == 0);
    CHECK(kept.empty());
  }
}

TEST_CASE("the typical angular spacing is the median nearest-neighbour distance: the raster step",
          "[shadow]") {
  for (const double step_deg : {0.195, 0.5}) {
    const ta::scenes::ScenePoints scene = ta::scenes::scan(
        ta::scenes::flatGround(0.5), ta::scenes::squareRaster(40, 40, step_deg, -10));
    const Filtered f = filter(scene.cloud);
    // The azimuth neighbour is nearest: step * cos(elevation), elevation
    // within +-20 deg here, mostly near 0..10.
    CHECK(f.report.angular_spacing_rad > 0.94 * step_deg * kDegToRad);
    CHECK(f.report.angular_spacing_rad <= 1.0 * step_deg * kDegToRad);
  }
}

TEST_CASE("each shadow filter removes what it is for, and its threshold turns it off", "[shadow]") {
  SECTION("range jump: relaxed, the box stays joined to the wall") {
    const ta::scenes::ScenePoints scene =
        ta::scenes::scan(ta::scenes::boxInFrontOfWall(8.0), ta::scenes::squareRaster(40, 40, 0.25));
    ShadowParams p;
    p.max_range_jump = 1e6;
    p.max_incidence_deg = 90;
    const Filtered f = filter(scene.cloud, p);
    const auto part = [&](std::uint32_t v) { return static_cast<int>(scene.part[f.source(v)]); };
    CHECK(f.report.removed_range_jump == 0);
    CHECK(countJoining(f.mesh, f.mesh.triangles, part, static_cast<int>(Part::kBox),
                       static_cast<int>(Part::kWall)) > 100);
  }
  SECTION("incidence: ground seen 0.1 deg from grazing goes, unless the threshold is 90") {
    // A 5 cm mast over flat ground: at 25-50 m the ground is 0.06-0.11 deg
    // from grazing.
    ta::scenes::Raster raster = ta::scenes::squareRaster(4, 0.4, 0.01, -0.1);
    raster.max_range_m = 50;
    ta::scenes::ScenePoints scene = ta::scenes::scan(ta::scenes::flatGround(0.05), raster);
    ta::PointCloud far;
    for (const auto& q : scene.cloud.points_s) {
      if (q.norm() > 25) far.points_s.push_back(q);
    }
    ShadowParams p;
    p.max_range_jump = 1e6;
    const Filtered grazing = filter(far, p);
    CHECK(grazing.report.removed_incidence > 0.9 * grazing.report.triangles_before);
    p.max_incidence_deg = 90;
    const Filtered off = filter(far, p);
    CHECK(off.report.removed_incidence < 0.1 * off.report.triangles_before);
  }
  SECTION("size: a gap in the raster is not bridged") {
    const ta::scenes::Scene wall = [](const Eigen::Vector3d& d) -> std::optional<ta::scenes::Hit> {
      return ta::scenes::Hit{8.0 / d.x(), Part::kWall};
    };
    ta::scenes::ScenePoints scene = ta::scenes::scan(wall, ta::scenes::squareRaster(30, 30, 0.3));
    ta::PointCloud holed;
    for (std::size_t i = 0; i < scene.size(); ++i) {
      const double dr = scene.row[i] - 50, dc = scene.column[i] - 50;
      if (dr * dr + dc * dc > 10 * 10) holed.points_s.push_back(scene.cloud.points_s[i]);
    }
    const Filtered f = filter(holed);
    CHECK(f.report.removed_size > 20);
    // No kept triangle covers the hole's centre direction (row 50, col 50).
    const Eigen::Vector3d centre = scene.cloud.points_s[50 * 101 + 50].cast<double>().normalized();
    REQUIRE(scene.row[50 * 101 + 50] == 50);
    std::size_t covering = 0;
    for (const auto& t : f.mesh.triangles) {
      const Eigen::Vector3d a = f.mesh.vertices_s[t[0]].cast<double>();
      const Eigen::Vector3d b = f.mesh.vertices_s[t[1]].cast<double>();
      const Eigen::Vector3d c = f.mesh.vertices_s[t[2]].cast<double>();
      // The ray is inside the triangle's cone when it is on the inner side
      // of all three planes through the sensor and an edge.
      const bool inside =
          a.cross(b).dot(centre) <= 0 && b.cross(c).dot(centre) <= 0 && c.cross(a).dot(centre) <= 0;
      covering += inside ? 1 : 0;
    }
    CHECK(covering == 0);
    ShadowParams p;
    p.max_edge_factor = 100;
    CHECK(filter(holed, p).report.removed_size == 0);
  }
}

TEST_CASE("a 360 deg pan of flat ground keeps its seamless band through the shadow filter",
          "[shadow]") {
  ta::scenes::Raster raster;
  raster.full_circle = true;
  raster.columns = 1200;
  raster.rows = 40;
  raster.el_top_rad = -2 * kDegToRad;
  raster.el_bottom_rad = -40 * kDegToRad;
  raster.noise_sigma_m = 0.005;
  const ta::scenes::ScenePoints scene = ta::scenes::scan(ta::scenes::flatGround(0.5), raster);
  const Filtered f = filter(scene.cloud);
  REQUIRE(f.tri.report.full_circle);
  CHECK(f.report.triangles_after > 0.985 * f.report.triangles_before);
  const std::vector<char> boundary = ta::scenes::boundaryVertices(f.tri.mesh);
  std::size_t inside = 0;
  for (const auto& t : f.removed)
    inside += onBorder(f, {scene.row, scene.column}, boundary, t) ? 0 : 1;
  CHECK(inside == 0);
  std::size_t interior_boundary = 0;
  for (const auto& [key, count] : ta::scenes::edgeUse(f.mesh)) {
    REQUIRE(count <= 2);
    if (count != 1) continue;
    const int ra = scene.row[f.source(static_cast<std::uint32_t>(key >> 32))];
    const int rb = scene.row[f.source(static_cast<std::uint32_t>(key & 0xFFFFFFFFu))];
    const bool top = ra == 0 && rb == 0, bottom = ra == raster.rows - 1 && rb == raster.rows - 1;
    interior_boundary += top || bottom ? 0 : 1;
  }
  CHECK(interior_boundary == 0);
}

TEST_CASE("a simulator scan of the flat zone loses its border and little else", "[shadow]") {
  // Default sensor: 31k points, 40 x 40 deg pitched down 10 deg, 0.5 m
  // mast, 5 mm noise. Looking west over open ground to the site's edge.
  const ta::sim::SimulatedScan sim = simScan({10, 8, 180});
  REQUIRE(sim.scan.meta.truth->fraction[static_cast<int>(ta::TerrainClass::kFlat)] > 0.95);
  const Filtered f = filter(sim.scan.cloud);
  CHECK(f.report.triangles_after > 0.985 * f.report.triangles_before);
  const std::vector<char> boundary = ta::scenes::boundaryVertices(f.tri.mesh);
  std::size_t inside = 0;
  const RasterIndex raster = simRasterIndex(sim);
  for (const auto& t : f.removed) inside += onBorder(f, raster, boundary, t) ? 0 : 1;
  // What goes from inside is the few shadows of the zone's rocks.
  CHECK(inside < 0.002 * f.report.triangles_before);
}

TEST_CASE("a simulator scan of the rock field has shadow holes", "[shadow]") {
  const ta::sim::SimulatedScan field = simScan({50, 5, 90});
  REQUIRE(field.scan.meta.truth->terrain_class == ta::TerrainClass::kObstacles);
  const Filtered f = filter(field.scan.cloud);
  const Filtered flat = filter(simScan({10, 8, 180}).scan.cloud);
  // Rocks hide ground: many triangles bridge a range jump, many more than
  // on open ground, and each hole adds a boundary loop.
  CHECK(f.report.removed_range_jump > 0.005 * f.report.triangles_before);
  CHECK(f.report.removed_range_jump >
        10 * std::max<std::size_t>(flat.report.removed_range_jump, 1));
  // (Many holes reach the outer boundary and join its loop.)
  CHECK(boundaryLoops(f.mesh) >= 5);
  CHECK(boundaryLoops(f.mesh) > 3 * boundaryLoops(flat.mesh));
  CHECK(boundaryEdges(f.mesh) > 1.5 * boundaryEdges(flat.mesh));
}
