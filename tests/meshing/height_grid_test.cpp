#include "ta/traverse/height_grid.hpp"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <numbers>
#include <random>

#include "support/height_meshes.hpp"

namespace {

using ta::Mesh;
using ta::Pose;
using ta::traverse::HeightGrid;
using ta::traverse::rasterizeHeights;

bool sameBits(const std::vector<float>& a, const std::vector<float>& b) {
  return a.size() == b.size() && std::memcmp(a.data(), b.data(), a.size() * sizeof(float)) == 0;
}

}  // namespace

TEST_CASE("a height grid holds the floor of a plane at every cell centre the plane covers") {
  const double tan_slope = std::tan(10.0 * std::numbers::pi / 180.0);
  const Mesh plane = ta::height_meshes::heightfield(
      0, 0, 4, 3, 0.05, [&](double x, double) { return tan_slope * x; });
  const auto grid = rasterizeHeights(plane, Pose::identity());
  REQUIRE(grid.ok());
  // [0, 4] x [0, 3] reaches into the cells of x = 4 and y = 3 (or ends at them).
  CHECK((grid->window.cols == 40 || grid->window.cols == 41));
  CHECK((grid->window.rows == 30 || grid->window.rows == 31));
  std::size_t checked = 0;
  for (std::int64_t r = 0; r < grid->window.rows; ++r)
    for (std::int64_t c = 0; c < grid->window.cols; ++c) {
      const std::size_t i = grid->window.index(c, r);
      const double x = grid->window.centreXM(c), y = grid->window.centreYM(r);
      if (x > 4 || y > 3) {
        CHECK_FALSE(grid->seen(i));
        continue;
      }
      REQUIRE(grid->seen(i));
      CHECK(grid->floor_z_m[i] == Approx(tan_slope * x).margin(1e-5));
      CHECK(std::isinf(grid->ceiling_z_m[i]));
      // A 0.05 m lattice: two legs of 0.05 m and a diagonal, along the tilt.
      CHECK(grid->centre_edge_m[i] > 0.05f);
      CHECK(grid->centre_edge_m[i] < 0.065f);
      ++checked;
    }
  CHECK(checked == 40 * 30);
}

TEST_CASE("a height grid keeps the roof over a tunnel as the ceiling above its floor") {
  Mesh scene = ta::height_meshes::heightfield(0, 0, 6, 6, 0.1, [](double, double) { return 0.0; });
  ta::height_meshes::append(
      scene, ta::height_meshes::heightfield(2, 0, 4, 6, 0.25, [](double, double) { return 1.2; }));
  const auto grid = rasterizeHeights(scene, Pose::identity());
  REQUIRE(grid.ok());
  const auto at = [&](double x, double y) {
    const auto cell = grid->window.cellOf(x, y);
    REQUIRE(cell);
    return grid->window.index((*cell)[0], (*cell)[1]);
  };
  CHECK(grid->floor_z_m[at(3.05, 3.05)] == Approx(0).margin(1e-6));
  CHECK(grid->ceiling_z_m[at(3.05, 3.05)] == Approx(1.2).margin(1e-6));
  CHECK(std::isinf(grid->ceiling_z_m[at(1.05, 3.05)]));
  CHECK(std::isinf(grid->ceiling_z_m[at(5.05, 3.05)]));
}

TEST_CASE("a height grid is the same whatever the order of the mesh's triangles") {
  Mesh scene = ta::height_meshes::heightfield(
      0, 0, 5, 5, 0.07, [](double x, double y) { return 0.3 * std::sin(x) * std::cos(1.3 * y); });
  ta::height_meshes::append(
      scene, ta::height_meshes::heightfield(1, 1, 3, 4, 0.13,
                                            [](double x, double) { return 1.0 + 0.1 * x; }));
  Pose pose;
  pose.translation_m = {10.3, -4.2, 1.0};
  pose.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.4, Eigen::Vector3d::UnitZ()));
  const auto a = rasterizeHeights(scene, pose);
  std::mt19937 rng(7);
  std::shuffle(scene.triangles.begin(), scene.triangles.end(), rng);
  for (ta::Triangle& t : scene.triangles) std::rotate(t.begin(), t.begin() + 1, t.end());
  const auto b = rasterizeHeights(scene, pose);
  REQUIRE(a.ok());
  REQUIRE(b.ok());
  CHECK(a->window.col0 == b->window.col0);
  CHECK(a->window.cols == b->window.cols);
  CHECK(a->seenCount() > 1000);
  CHECK(sameBits(a->floor_z_m, b->floor_z_m));
  CHECK(sameBits(a->ceiling_z_m, b->ceiling_z_m));
  CHECK(sameBits(a->centre_edge_m, b->centre_edge_m));
}

TEST_CASE("a height grid refuses a bad cell size and a triangle past the vertices") {
  Mesh plane = ta::height_meshes::heightfield(0, 0, 1, 1, 0.1, [](double, double) { return 0.0; });
  const auto cell = rasterizeHeights(plane, Pose::identity(), 0.0);
  REQUIRE_FALSE(cell.ok());
  CHECK(cell.error().where == "cell_m");
  plane.triangles.push_back({0, 1, 9999});
  const auto bad = rasterizeHeights(plane, Pose::identity());
  REQUIRE_FALSE(bad.ok());
  CHECK(bad.error().where == "mesh");
}
