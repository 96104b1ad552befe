#include "ta/meshing/decimate.hpp"

// Adversarial input to decimate on hand-made meshes: non-manifold fans and
// edges, bad winding, duplicates, degenerate and non-finite triangles, soups,
// closed surfaces, extreme scales. Whatever it returns must hold the bound
// (checked against a brute-force distance) or be a clean Error.

#include <catch2/catch.hpp>

#include "meshing/robustness_support.hpp"

using namespace ta::test::robustness;

namespace {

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
