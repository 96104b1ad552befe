#include "ta/meshing/decimate.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <array>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <map>
#include <random>
#include <set>

namespace {

using ta::Mesh;

// Ground seen from a sensor 1 m above it: a grid over x in [x0, x0 + nx h],
// y in [-ny h / 2, ny h / 2] with height z(x, y) - 1, wound counter-clockwise
// from above (so facing the sensor). `skip` drops the triangles of cells it
// returns true for, to make holes.
template <typename Height, typename Skip>
Mesh groundGrid(int nx, int ny, double h, double x0, Height z, Skip skip) {
  Mesh mesh;
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) {
      const double x = x0 + i * h, y = (j - ny / 2.0) * h;
      mesh.vertices_s.emplace_back(static_cast<float>(x), static_cast<float>(y),
                                   static_cast<float>(z(x, y) - 1.0));
    }
  }
  auto id = [nx](int i, int j) { return static_cast<std::uint32_t>(j * (nx + 1) + i); };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      if (skip(i, j)) continue;
      mesh.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      mesh.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  return mesh;
}

auto noSkip = [](int, int) { return false; };

// Rough terrain: two rocks and a swell, plus Gaussian noise of sigma_m.
Mesh roughGround(double sigma_m, unsigned seed) {
  std::mt19937 rng(seed);
  std::normal_distribution<double> noise(0.0, sigma_m);
  auto z = [&](double x, double y) {
    const double rock1 = 0.25 * std::exp(-((x - 3) * (x - 3) + (y - 0.3) * (y - 0.3)) / 0.02);
    const double rock2 = 0.15 * std::exp(-((x - 4.5) * (x - 4.5) + (y + 0.5) * (y + 0.5)) / 0.01);
    return 0.1 * std::sin(x) * std::cos(2 * y) + rock1 + rock2 + (sigma_m > 0 ? noise(rng) : 0.0);
  };
  return groundGrid(80, 60, 0.05, 1.5, z, noSkip);
}

double segmentDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                       const Eigen::Vector3d& b);

// Exact point-to-mesh distance by another route than the library's: the
// projection on each triangle's plane when it falls inside, else the edges.
double brutePointMeshDistance(const Eigen::Vector3f& pf, const Mesh& mesh) {
  const Eigen::Vector3d p = pf.cast<double>();
  double best = std::numeric_limits<double>::infinity();
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3d a = mesh.vertices_s[t[0]].cast<double>(),
                          b = mesh.vertices_s[t[1]].cast<double>(),
                          c = mesh.vertices_s[t[2]].cast<double>();
    const Eigen::Vector3d n = (b - a).cross(c - a);
    if (n.squaredNorm() > 0) {
      const Eigen::Vector3d q = p - n * (n.dot(p - a) / n.squaredNorm());
      if ((b - a).cross(q - a).dot(n) >= 0 && (c - b).cross(q - b).dot(n) >= 0 &&
          (a - c).cross(q - c).dot(n) >= 0) {
        best = std::min(best, (p - q).norm());
      }
    }
    best = std::min(
        {best, segmentDistance(p, a, b), segmentDistance(p, b, c), segmentDistance(p, c, a)});
  }
  return best;
}

// Undirected boundary edges (one incident triangle).
std::vector<std::pair<std::uint32_t, std::uint32_t>> boundaryEdgeList(const Mesh& mesh) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> count;
  for (const auto& t : mesh.triangles) {
    for (int k = 0; k < 3; ++k) {
      const auto a = t[k], b = t[(k + 1) % 3];
      ++count[{std::min(a, b), std::max(a, b)}];
    }
  }
  std::vector<std::pair<std::uint32_t, std::uint32_t>> out;
  for (const auto& [e, c] : count) {
    if (c == 1) out.push_back(e);
  }
  return out;
}

double segmentDistance(const Eigen::Vector3d& p, const Eigen::Vector3d& a,
                       const Eigen::Vector3d& b) {
  const Eigen::Vector3d d = b - a;
  const double t = std::clamp((p - a).dot(d) / d.squaredNorm(), 0.0, 1.0);
  return (p - (a + t * d)).norm();
}

}  // namespace

TEST_CASE("decimation keeps every retained point within max_error_m at every target ratio") {
  for (const double sigma : {0.0, 0.005}) {
    const Mesh input = roughGround(sigma, 7);
    for (const double target : {0.75, 0.8, 0.9, 0.95, 0.99}) {
      Mesh mesh = input;
      const auto report = ta::meshing::decimate(mesh, {target, 0.015, 0.0});
      REQUIRE(report.ok());
      INFO("sigma " << sigma << " target " << target << " achieved " << report->achieved_ratio);
      CHECK(report->measured_max_error_m <= 0.015);
      CHECK(report->vertices_before == input.vertices_s.size());
      CHECK(report->vertices_after == mesh.vertices_s.size());
      CHECK(report->triangles_after == mesh.triangles.size());
      CHECK(report->achieved_ratio <= target + 1e-9);
      // The independent measurement agrees with a brute-force one.
      CHECK(std::abs(ta::meshing::measureMaxError(input.vertices_s, mesh) -
                     report->measured_max_error_m) < 1e-9);
      if (!report->stopped_by_bound) CHECK(report->achieved_ratio >= target - 1e-3);
    }
  }
}

TEST_CASE("the AABB measurement matches a brute-force point-to-mesh distance") {
  Mesh mesh = roughGround(0.005, 3);
  const Mesh input = mesh;
  REQUIRE(ta::meshing::decimate(mesh, {0.95, 0.015, 0.0}).ok());
  double brute = 0;
  for (std::size_t i = 0; i < input.vertices_s.size(); i += 37) {
    brute = std::max(brute, brutePointMeshDistance(input.vertices_s[i], mesh));
  }
  std::vector<Eigen::Vector3f> sample;
  for (std::size_t i = 0; i < input.vertices_s.size(); i += 37)
    sample.push_back(input.vertices_s[i]);
  const double measured = ta::meshing::measureMaxError(sample, mesh);
  CHECK(measured == Approx(brute).margin(1e-9));
}

TEST_CASE("a noise-free plane decimates to a handful of vertices and keeps the bound") {
  Mesh mesh = groundGrid(
      60, 40, 0.05, 1.5, [](double x, double) { return 0.3 * x; }, noSkip);
  const std::size_t before = mesh.vertices_s.size();
  const auto report = ta::meshing::decimate(mesh, {0.99, 0.015, 0.0});
  REQUIRE(report.ok());
  CHECK_FALSE(report->stopped_by_bound);
  CHECK(mesh.vertices_s.size() <= static_cast<std::size_t>(std::ceil(before * 0.01)));
  CHECK(report->measured_max_error_m <= 1e-4);
}

TEST_CASE("a hole's boundary moves no more than max_error_m") {
  // A 10 x 10-cell square hole in noisy ground.
  std::mt19937 rng(5);
  std::normal_distribution<double> noise(0.0, 0.004);
  auto z = [&](double, double) { return noise(rng); };
  const Mesh input = groundGrid(
      60, 60, 0.05, 1.5, z, [](int i, int j) { return i >= 25 && i < 35 && j >= 25 && j < 35; });
  Mesh mesh = input;
  const auto report = ta::meshing::decimate(mesh, {0.95, 0.015, 0.0});
  REQUIRE(report.ok());
  CHECK(report->achieved_ratio > 0.5);
  const auto before = boundaryEdgeList(input);
  const auto after = boundaryEdgeList(mesh);
  REQUIRE(!after.empty());
  // Every input boundary vertex lies within the bound of the final boundary...
  for (const auto& e : before) {
    const Eigen::Vector3d p = input.vertices_s[e.first].cast<double>();
    double best = std::numeric_limits<double>::infinity();
    for (const auto& f : after) {
      best = std::min(best, segmentDistance(p, mesh.vertices_s[f.first].cast<double>(),
                                            mesh.vertices_s[f.second].cast<double>()));
    }
    CHECK(best <= 0.015);
  }
  // ...and no part of the hole is covered: no final triangle's centroid falls
  // inside the hole shrunk by the bound.
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f c =
        (mesh.vertices_s[t[0]] + mesh.vertices_s[t[1]] + mesh.vertices_s[t[2]]) / 3.0f;
    const bool inside = c.x() > 1.5 + 25 * 0.05 + 0.015 && c.x() < 1.5 + 35 * 0.05 - 0.015 &&
                        c.y() > (25 - 30) * 0.05 + 0.015 && c.y() < (35 - 30) * 0.05 - 0.015;
    CHECK_FALSE(inside);
  }
}

TEST_CASE("decimation refuses invalid parameters and names the field") {
  Mesh mesh = roughGround(0.0, 1);
  auto bad = ta::meshing::decimate(mesh, {1.0, 0.015, 0.0});
  REQUIRE_FALSE(bad.ok());
  CHECK(bad.error().where == "decimate.target_ratio");
  bad = ta::meshing::decimate(mesh, {0.9, -1.0, 0.0});
  REQUIRE_FALSE(bad.ok());
  CHECK(bad.error().where == "decimate.max_error_m");
  bad = ta::meshing::decimate(mesh, {0.9, 0.015, 0.02});
  REQUIRE_FALSE(bad.ok());
  CHECK(bad.error().where == "decimate.reserved_error_m");
  Mesh broken;
  broken.vertices_s.emplace_back(1, 0, 0);
  broken.triangles.push_back({0, 1, 2});
  CHECK_FALSE(ta::meshing::decimate(broken, {}).ok());
}

namespace {

bool sameMesh(const Mesh& a, const Mesh& b) {
  return a.vertices_s == b.vertices_s && a.triangles == b.triangles;
}

}  // namespace

TEST_CASE("decimating into another mesh gives the in-place result and leaves the input as it was") {
  const Mesh input = roughGround(0.005, 3);
  Mesh in_place = input;
  const auto expected = ta::meshing::decimate(in_place, {0.9, 0.015, 0.0});
  REQUIRE(expected.ok());
  Mesh output;
  output.vertices_s.emplace_back(7, 7, 7);  // replaced, not appended to
  const auto report = ta::meshing::decimate(input, output, {0.9, 0.015, 0.0});
  REQUIRE(report.ok());
  CHECK(sameMesh(output, in_place));
  CHECK(report->vertices_after == expected->vertices_after);
  CHECK(report->measured_max_error_m == expected->measured_max_error_m);
  CHECK(sameMesh(input, roughGround(0.005, 3)));
  CHECK(output.triangles.size() < input.triangles.size() / 5);

  // The same object as input and output is the in-place decimate.
  Mesh same = input;
  REQUIRE(ta::meshing::decimate(same, same, {0.9, 0.015, 0.0}).ok());
  CHECK(sameMesh(same, in_place));
}

TEST_CASE(
    "a refused decimation changes neither the mesh in place nor the input, and leaves no output") {
  const Mesh input = roughGround(0.0, 1);
  Mesh mesh = input;
  REQUIRE_FALSE(ta::meshing::decimate(mesh, {1.0, 0.015, 0.0}).ok());
  CHECK(sameMesh(mesh, input));
  Mesh broken = input;
  broken.triangles.push_back({0, 1, static_cast<std::uint32_t>(broken.vertices_s.size())});
  Mesh kept = broken;
  const auto refused = ta::meshing::decimate(kept, {});
  REQUIRE_FALSE(refused.ok());
  CHECK(refused.error().detail == "a triangle refers to a missing vertex");
  CHECK(sameMesh(kept, broken));
  Mesh output = input;
  REQUIRE_FALSE(ta::meshing::decimate(broken, output, {}).ok());
  CHECK(output.vertices_s.empty());
  CHECK(output.triangles.empty());
}

TEST_CASE("reserved error tightens the bound decimation works to") {
  Mesh mesh = roughGround(0.005, 11);
  const auto report = ta::meshing::decimate(mesh, {0.95, 0.015, 0.005});
  REQUIRE(report.ok());
  CHECK(report->bound_m == Approx(0.010));
  CHECK(report->measured_max_error_m <= 0.010);
}

TEST_CASE("an empty mesh decimates to an empty mesh") {
  Mesh mesh;
  const auto report = ta::meshing::decimate(mesh, {});
  REQUIRE(report.ok());
  CHECK(report->vertices_after == 0);
  CHECK(ta::meshing::measureMaxError({}, mesh) == 0.0);
}

namespace {

// decimate on `threads` threads, checked for the bound (reported and
// measured again here).
Mesh decimatedOn(const Mesh& input, double target, unsigned threads) {
  Mesh mesh = input;
  ta::meshing::DecimationParams params{target, 0.015, 0.0};
  params.threads = threads;
  const auto report = ta::meshing::decimate(mesh, params);
  REQUIRE(report.ok());
  CHECK(report->measured_max_error_m <= 0.015);
  // The input points: the vertices some triangle uses.
  std::vector<bool> used(input.vertices_s.size());
  for (const auto& t : input.triangles) {
    for (const auto v : t) used[v] = true;
  }
  std::vector<Eigen::Vector3f> points;
  for (std::size_t v = 0; v < used.size(); ++v) {
    if (used[v]) points.push_back(input.vertices_s[v]);
  }
  CHECK(ta::meshing::measureMaxError(points, mesh) <= 0.015);
  CHECK(report->achieved_ratio <= target + 1e-9);
  if (!report->stopped_by_bound) CHECK(report->achieved_ratio >= target - 1e-3);
  return mesh;
}

void checkSameMesh(const Mesh& a, const Mesh& b) {
  CHECK(a.vertices_s == b.vertices_s);
  CHECK(a.triangles == b.triangles);
}

}  // namespace

TEST_CASE("decimation gives the same mesh on 1, 2 and 5 threads, within the bound") {
  for (const double sigma : {0.0, 0.005}) {
    const Mesh input = roughGround(sigma, 13);
    for (const double target : {0.75, 0.8, 0.9, 0.95, 0.99}) {
      INFO("sigma " << sigma << " target " << target);
      const Mesh one = decimatedOn(input, target, 1);
      checkSameMesh(one, decimatedOn(input, target, 2));
      checkSameMesh(one, decimatedOn(input, target, 5));
    }
  }
}

TEST_CASE("meshes with fewer vertices than strips decimate within the bound on 2 threads") {
  // 1 triangle, 1 and 2 grid cells (3, 4 and 6 vertices), a bent 2 x 2 grid (9).
  Mesh lone;
  lone.vertices_s = {{1, 0, -1}, {1.1f, 0, -1}, {1.1f, 0.1f, -1}};
  lone.triangles = {{0, 1, 2}};
  const Mesh cases[] = {
      lone,
      groundGrid(
          1, 1, 0.05, 1.5, [](double, double) { return 0.0; }, noSkip),
      groundGrid(
          2, 1, 0.05, 1.5, [](double, double) { return 0.0; }, noSkip),
      groundGrid(
          2, 2, 0.05, 1.5, [](double x, double) { return x > 1.55 ? 0.1 : 0.0; }, noSkip),
  };
  for (const Mesh& input : cases) {
    INFO(input.vertices_s.size() << " vertices");
    for (const double target : {0.5, 0.9}) {
      checkSameMesh(decimatedOn(input, target, 1), decimatedOn(input, target, 2));
    }
  }
}

TEST_CASE(
    "strips with no triangle, or vertices in no raster order, still decimate to the target within "
    "the bound") {
  const Mesh ground = roughGround(0.005, 17);
  const auto n = static_cast<std::uint32_t>(ground.vertices_s.size());
  SECTION("a third of the vertices, in the middle, used by no triangle: whole strips are empty") {
    Mesh input;
    input.vertices_s.insert(input.vertices_s.end(), ground.vertices_s.begin(),
                            ground.vertices_s.begin() + n / 2);
    input.vertices_s.resize(n / 2 + n / 3 * 2, Eigen::Vector3f(1, 2, 3));  // unused, finite
    input.vertices_s.insert(input.vertices_s.end(), ground.vertices_s.begin() + n / 2,
                            ground.vertices_s.end());
    const std::uint32_t shift = static_cast<std::uint32_t>(input.vertices_s.size()) - n;
    for (auto t : ground.triangles) {
      for (auto& v : t) v += v >= n / 2 ? shift : 0;
      input.triangles.push_back(t);
    }
    for (const double target : {0.9, 0.95}) {
      Mesh mesh = input;
      const auto report = ta::meshing::decimate(mesh, {target, 0.015, 0.0});
      REQUIRE(report.ok());
      CHECK(report->vertices_before == n);
      CHECK(report->measured_max_error_m <= 0.015);
      if (!report->stopped_by_bound) CHECK(report->achieved_ratio >= target - 1e-3);
      checkSameMesh(mesh, decimatedOn(input, target, 2));
    }
  }
  SECTION("vertices shuffled: nearly every triangle is a seam triangle") {
    std::vector<std::uint32_t> to(n);
    for (std::uint32_t i = 0; i < n; ++i) to[i] = i;
    std::mt19937 rng(3);
    std::shuffle(to.begin(), to.end(), rng);
    Mesh input;
    input.vertices_s.resize(n);
    for (std::uint32_t i = 0; i < n; ++i) input.vertices_s[to[i]] = ground.vertices_s[i];
    for (auto t : ground.triangles) {
      for (auto& v : t) v = to[v];
      input.triangles.push_back(t);
    }
    for (const double target : {0.9, 0.95}) {
      const Mesh one = decimatedOn(input, target, 1);
      checkSameMesh(one, decimatedOn(input, target, 2));
    }
  }
}

namespace {

// `ground` with `count` unused (finite) vertices inserted before vertex `at`.
Mesh withUnusedVertices(const Mesh& ground, std::uint32_t at, std::uint32_t count) {
  Mesh input;
  input.vertices_s.insert(input.vertices_s.end(), ground.vertices_s.begin(),
                          ground.vertices_s.begin() + at);
  input.vertices_s.resize(at + count, Eigen::Vector3f(1, 2, 3));
  input.vertices_s.insert(input.vertices_s.end(), ground.vertices_s.begin() + at,
                          ground.vertices_s.end());
  for (auto t : ground.triangles) {
    for (auto& v : t) v += v >= at ? count : 0;
    input.triangles.push_back(t);
  }
  return input;
}

}  // namespace

// The second pass runs on bands of a quarter strip either side of the first
// pass's seams (8 strips below 64k vertices) and passes the rest through.
TEST_CASE(
    "the pass over bands around the seams: a band with no live vertex, live vertices only in the "
    "last strip") {
  const Mesh ground = roughGround(0.005, 23);
  const auto n = static_cast<std::uint32_t>(ground.vertices_s.size());
  SECTION(
      "n / 7 unused vertices centred on the middle seam: its band, n / 32 either side, has no live "
      "vertex") {
    const Mesh input = withUnusedVertices(ground, n / 2, n / 7);
    for (const double target : {0.9, 0.95}) {
      INFO("target " << target);
      const Mesh one = decimatedOn(input, target, 1);
      checkSameMesh(one, decimatedOn(input, target, 2));
    }
  }
  SECTION(
      "7 n unused vertices first: the only live strip is the last, and the last seam's band "
      "reaches into it") {
    const Mesh input = withUnusedVertices(ground, 0, 7 * n);
    for (const double target : {0.9, 0.95}) {
      INFO("target " << target);
      const Mesh one = decimatedOn(input, target, 1);
      checkSameMesh(one, decimatedOn(input, target, 2));
      // The same decimation as without the unused vertices would be too much
      // to ask (the strips differ), but the same quality: the target reached.
      Mesh plain = ground;
      const auto report = ta::meshing::decimate(plain, {target, 0.015, 0.0});
      REQUIRE(report.ok());
      CHECK(one.vertices_s.size() == plain.vertices_s.size());
    }
  }
  SECTION("grids of 16 to 96 vertices: bands of no vertex to three") {
    for (const int nx : {3, 7, 11, 15}) {
      const Mesh grid = groundGrid(
          nx, 5, 0.05, 1.5, [](double x, double y) { return 0.05 * std::sin(9 * x) * y; }, noSkip);
      INFO(grid.vertices_s.size() << " vertices");
      for (const double target : {0.5, 0.75}) {  // whole vertex counts to keep
        checkSameMesh(decimatedOn(grid, target, 1), decimatedOn(grid, target, 2));
      }
    }
  }
}

TEST_CASE("decimation refuses a thread count outside [1, 256]") {
  Mesh mesh = roughGround(0.0, 1);
  ta::meshing::DecimationParams params;
  params.threads = 0;
  auto bad = ta::meshing::decimate(mesh, params);
  REQUIRE_FALSE(bad.ok());
  CHECK(bad.error().where == "decimate.threads");
  params.threads = 257;
  CHECK_FALSE(ta::meshing::decimate(mesh, params).ok());
}

TEST_CASE(
    "decimation with kept vertices leaves every input triangle with all corners kept as it "
    "was, and refuses a keep list of the wrong size") {
  const Mesh input = roughGround(0.005, 11);
  // Keep a square patch of the grid and a scattering of single vertices.
  std::vector<std::uint8_t> keep(input.vertices_s.size(), 0);
  for (std::size_t v = 0; v < keep.size(); ++v) {
    const auto& p = input.vertices_s[v];
    keep[v] = (p.x() > 2.0f && p.x() < 2.4f && p.y() > 0.2f && p.y() < 0.6f) || v % 97 == 0;
  }
  Mesh output;
  const auto report = ta::meshing::decimate(input, output, {0.95, 0.015, 0.0}, keep);
  REQUIRE(report.ok());
  CHECK(report->measured_max_error_m <= 0.015);
  std::set<std::array<float, 9>> out_triangles;
  std::set<std::array<float, 3>> out_vertices;
  const auto corners = [](const Mesh& m, const ta::Triangle& t, int rotate) {
    std::array<float, 9> c{};
    for (int k = 0; k < 3; ++k) {
      const auto& p = m.vertices_s[t[(k + rotate) % 3]];
      c[3 * k] = p.x();
      c[3 * k + 1] = p.y();
      c[3 * k + 2] = p.z();
    }
    return c;
  };
  for (const auto& t : output.triangles) {
    for (int r = 0; r < 3; ++r) out_triangles.insert(corners(output, t, r));
  }
  for (const auto& p : output.vertices_s) out_vertices.insert({p.x(), p.y(), p.z()});
  std::size_t whole = 0;
  for (const auto& t : input.triangles) {
    if (!(keep[t[0]] && keep[t[1]] && keep[t[2]])) continue;
    ++whole;
    CHECK(out_triangles.count(corners(input, t, 0)) == 1);
  }
  CHECK(whole > 10);
  for (std::size_t v = 0; v < keep.size(); ++v) {
    if (!keep[v]) continue;
    const auto& p = input.vertices_s[v];
    CHECK(out_vertices.count({p.x(), p.y(), p.z()}) == 1);
  }
  // The rest still decimates.
  CHECK(report->achieved_ratio > 0.5);

  keep.pop_back();
  const auto refused = ta::meshing::decimate(input, output, {0.95, 0.015, 0.0}, keep);
  REQUIRE_FALSE(refused.ok());
  CHECK(refused.error().where == "decimate");
}
