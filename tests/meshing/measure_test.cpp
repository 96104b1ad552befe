// The exact measurement's parts (meshing/pipeline/src): the triangle tree's nearest
// search and measureMaxErrorFrom, each against a brute force over every
// triangle with the same CGAL distance, so the values must be equal, not
// close: the tree's shape and the order of the points only save work.
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <limits>
#include <random>
#include <vector>

#include "decimate_measure.hpp"
#include "ta/meshing/decimate.hpp"
#include "triangle_bvh.hpp"

namespace measure_test {

using ta::Mesh;
using ta::meshing::bvh::Item;
using ta::meshing::bvh::Kernel;
using ta::meshing::bvh::Point;

// A jittered height field of nx x ny cells of 0.1 m, two triangles a cell,
// plus the awkward cases for the tree: a cluster of triangles with the same
// centre (one Morton code), collinear and repeated-vertex triangles, and a
// large triangle far from the rest.
Mesh awkwardMesh(int nx, int ny, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> jitter(-0.03f, 0.03f);
  Mesh m;
  for (int j = 0; j <= ny; ++j) {
    for (int i = 0; i <= nx; ++i) {
      m.vertices_s.emplace_back(0.1f * i + jitter(rng), 0.1f * j + jitter(rng),
                                0.2f * std::sin(0.3f * i) + jitter(rng));
    }
  }
  const auto id = [nx](int i, int j) { return static_cast<std::uint32_t>(j * (nx + 1) + i); };
  for (int j = 0; j < ny; ++j) {
    for (int i = 0; i < nx; ++i) {
      m.triangles.push_back({id(i, j), id(i + 1, j), id(i + 1, j + 1)});
      m.triangles.push_back({id(i, j), id(i + 1, j + 1), id(i, j + 1)});
    }
  }
  const auto add = [&m](Eigen::Vector3f a, Eigen::Vector3f b, Eigen::Vector3f c) {
    const auto first = static_cast<std::uint32_t>(m.vertices_s.size());
    m.vertices_s.insert(m.vertices_s.end(), {a, b, c});
    m.triangles.push_back({first, first + 1, first + 2});
  };
  const Eigen::Vector3f centre(0.5f, 0.5f, 0.6f);
  for (int k = 1; k <= 40; ++k) {
    const Eigen::Vector3f d(0.002f * k, 0.001f * k, 0);
    add(centre - d, centre + d, centre + Eigen::Vector3f(0, 0, 0.001f * k));
  }
  add({0.2f, 0.2f, -0.3f}, {0.4f, 0.3f, -0.3f}, {0.6f, 0.4f, -0.3f});  // collinear
  add({0.7f, 0.1f, 0.4f}, {0.7f, 0.1f, 0.4f}, {0.9f, 0.3f, 0.4f});     // a segment
  add({0.3f, 0.8f, 0.5f}, {0.3f, 0.8f, 0.5f}, {0.3f, 0.8f, 0.5f});     // a point
  add({40, 40, 3}, {60, 41, 3}, {50, 60, 4});
  return m;
}

std::vector<Item> itemsOf(const Mesh& m) {
  std::vector<Item> items;
  for (const auto& t : m.triangles) {
    const auto p = [&](std::uint32_t v) {
      return Point(m.vertices_s[v].x(), m.vertices_s[v].y(), m.vertices_s[v].z());
    };
    items.push_back({Kernel::Triangle_3(p(t[0]), p(t[1]), p(t[2])),
                     CGAL::collinear(p(t[0]), p(t[1]), p(t[2]))});
  }
  return items;
}

double bruteSquared(const std::vector<Item>& items, const Point& p) {
  double best = std::numeric_limits<double>::infinity();
  for (const auto& it : items) best = std::min(best, it.squaredDistance(p));
  return best;
}

// Points around the mesh: its vertices, points off the surface by up to
// 0.3 m, a few far away.
std::vector<Eigen::Vector3f> pointsAround(const Mesh& m, std::size_t n, unsigned seed) {
  std::mt19937 rng(seed);
  std::uniform_real_distribution<float> off(-0.3f, 0.3f), far(-20.0f, 80.0f);
  std::uniform_int_distribution<std::size_t> vertex(0, m.vertices_s.size() - 1);
  std::vector<Eigen::Vector3f> points;
  for (std::size_t i = 0; i < n; ++i) {
    const Eigen::Vector3f& v = m.vertices_s[vertex(rng)];
    if (i % 5 == 0)
      points.push_back(v);
    else if (i % 97 == 0)
      points.emplace_back(far(rng), far(rng), far(rng));
    else
      points.push_back(v + Eigen::Vector3f(off(rng), off(rng), 0.3f * off(rng)));
  }
  return points;
}

TEST_CASE("the triangle tree finds the exact nearest triangle from any start") {
  const Mesh mesh = awkwardMesh(30, 20, 1);
  const std::vector<Item> items = itemsOf(mesh);
  const ta::meshing::bvh::TriangleBvh tree(items);
  std::mt19937 rng(2);
  std::uniform_int_distribution<std::uint32_t> any(0, static_cast<std::uint32_t>(items.size() - 1));
  for (const auto& pf : pointsAround(mesh, 600, 3)) {
    const Point p(pf.x(), pf.y(), pf.z());
    const double brute = bruteSquared(items, p);
    std::uint32_t hint = any(rng);
    const double found = tree.squaredDistance(p, items[hint].squaredDistance(p), hint, 0.0);
    CHECK(found == brute);
    CHECK(items[hint].squaredDistance(p) == found);
    // Asked only for a triangle within `enough`: one that close, or the nearest.
    const double enough = 0.01;
    std::uint32_t h2 = any(rng);
    const double early = tree.squaredDistance(p, items[h2].squaredDistance(p), h2, enough);
    CHECK((early <= enough || early == brute));
    CHECK(early >= brute);
  }
}

TEST_CASE("the triangle tree of one triangle, or of triangles all at one place, is exact") {
  for (const int copies : {1, 3, 50}) {
    Mesh m;
    for (int k = 0; k < copies; ++k) {
      const auto first = static_cast<std::uint32_t>(m.vertices_s.size());
      m.vertices_s.insert(m.vertices_s.end(),
                          {{0, 0, 0.01f * k}, {1, 0, 0.01f * k}, {0, 1, 0.01f * k}});
      m.triangles.push_back({first, first + 1, first + 2});
    }
    const std::vector<Item> items = itemsOf(m);
    const ta::meshing::bvh::TriangleBvh tree(items);
    for (const Point& p : {Point(0.2, 0.2, 5), Point(-3, 0.5, 0.2), Point(0.3, 0.3, 0.255)}) {
      std::uint32_t hint = 0;
      CHECK(tree.squaredDistance(p, items[0].squaredDistance(p), hint, 0.0) ==
            bruteSquared(items, p));
    }
  }
}

TEST_CASE("measureMaxErrorFrom is the brute-force maximum for any hints and thread count") {
  const Mesh mesh = awkwardMesh(16, 10, 4);
  const std::vector<Item> items = itemsOf(mesh);
  const auto n = static_cast<std::uint32_t>(items.size());
  // Over 2 * 4096 points, so 3 threads share the start distances, and far
  // over the 256 searched first; with the far points the maximum is one of
  // them, without it is a point near the surface.
  const std::vector<Eigen::Vector3f> around = pointsAround(mesh, 9000, 5);
  for (const bool with_far : {true, false}) {
    std::vector<Eigen::Vector3f> points;
    for (const auto& p : around) {
      if (with_far || p.cwiseAbs().maxCoeff() < 5) points.push_back(p);
    }
    points.emplace_back(std::numeric_limits<float>::quiet_NaN(), 0.f, 0.f);  // never counts
    std::mt19937 rng(6);
    std::uniform_int_distribution<std::uint32_t> any(0, n - 1);
    std::vector<std::uint32_t> nearest, random, none(points.size(), n), zero(points.size(), 0);
    double brute = 0;
    for (const auto& pf : points) {
      const Point p(pf.x(), pf.y(), pf.z());
      std::uint32_t best = 0;
      double best_sq = items[0].squaredDistance(p);
      for (std::uint32_t i = 1; i < n; ++i) {
        const double d = items[i].squaredDistance(p);
        if (d < best_sq) best_sq = d, best = i;
      }
      if (pf.allFinite()) brute = std::max(brute, best_sq);
      nearest.push_back(best);
      random.push_back(any(rng));
    }
    brute = std::sqrt(brute);
    INFO("with far points " << with_far << ", brute force " << brute);
    REQUIRE(brute > (with_far ? 1.0 : 0.05));
    CHECK(ta::meshing::measureMaxError(points, mesh) == brute);
    std::vector<std::uint32_t> mixed = random;
    for (std::size_t i = 0; i < mixed.size(); i += 3)
      mixed[i] = n + static_cast<std::uint32_t>(i);  // out of range
    for (const auto* hints : {&nearest, &random, &none, &zero, &mixed}) {
      for (const unsigned threads : {1u, 3u}) {
        CHECK(ta::meshing::measureMaxErrorFrom(points, mesh, *hints, threads) == brute);
      }
    }
  }
}

TEST_CASE("measureMaxErrorFrom over points on the mesh is their largest rounding") {
  const Mesh mesh = awkwardMesh(12, 8, 7);
  const std::vector<Item> items = itemsOf(mesh);
  std::vector<std::uint32_t> hints;
  std::vector<Eigen::Vector3f> vertices;
  for (std::uint32_t t = 0; t < mesh.triangles.size(); ++t) {
    for (const std::uint32_t v : mesh.triangles[t]) {
      vertices.push_back(mesh.vertices_s[v]);
      hints.push_back(t);
    }
  }
  double on_vertices = 0;
  for (const auto& v : vertices)
    on_vertices = std::max(on_vertices, bruteSquared(items, Point(v.x(), v.y(), v.z())));
  CHECK(on_vertices < 1e-24);
  CHECK(ta::meshing::measureMaxErrorFrom(vertices, mesh, hints) == std::sqrt(on_vertices));
  // Centroids: the exact distance is 0, CGAL's may round above it.
  std::vector<Eigen::Vector3f> centroids;
  double brute = 0;
  for (const auto& t : mesh.triangles) {
    const Eigen::Vector3f c =
        (mesh.vertices_s[t[0]] + mesh.vertices_s[t[1]] + mesh.vertices_s[t[2]]) / 3.0f;
    centroids.push_back(c);
    brute = std::max(brute, bruteSquared(items, Point(c.x(), c.y(), c.z())));
  }
  std::vector<std::uint32_t> own(centroids.size());
  for (std::uint32_t t = 0; t < own.size(); ++t) own[t] = t;
  CHECK(ta::meshing::measureMaxErrorFrom(centroids, mesh, own) == std::sqrt(brute));
  CHECK(ta::meshing::measureMaxError(centroids, mesh) == std::sqrt(brute));
}

}  // namespace measure_test
