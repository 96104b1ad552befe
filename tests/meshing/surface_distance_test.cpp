#include "ta/meshing/surface_distance.hpp"

#include <catch2/catch.hpp>

#include "ta/meshing/decimate.hpp"

using ta::Mesh;

namespace {

// A flat 2 m x 1 m rectangle at height z, two triangles.
Mesh flat(float z) {
  Mesh m;
  m.vertices_s = {{0, 0, z}, {2, 0, z}, {2, 1, z}, {0, 1, z}};
  m.triangles = {{0, 1, 2}, {0, 2, 3}};
  return m;
}

// The same rectangle folded into a valley along y: the middle line x = 1
// is 0.1 m lower than the edges x = 0 and x = 2.
Mesh valley() {
  Mesh m;
  m.vertices_s = {{0, 0, 0}, {1, 0, -0.1f}, {2, 0, 0}, {0, 1, 0}, {1, 1, -0.1f}, {2, 1, 0}};
  m.triangles = {{0, 1, 4}, {0, 4, 3}, {1, 2, 5}, {1, 5, 4}};
  return m;
}

}  // namespace

TEST_CASE("the surface distance bound of two parallel planes is their separation") {
  const auto b = ta::meshing::boundSurfaceDistance(flat(0), flat(0.01f), 1e-4, 1.0);
  CHECK(b.lower_m == Approx(0.01).margin(1e-6));
  CHECK(b.bound_m >= b.lower_m);
  CHECK(b.bound_m <= 0.01 + 1e-4 + 1e-6);
}

TEST_CASE("the surface distance bound sees a triangle interior that is farther than its vertices") {
  // Every vertex of the flat rectangle lies on the valley, yet its middle
  // line is 0.1 / sqrt(1.01) m above the valley's faces: a check of the
  // vertices alone would say 0.
  const Mesh from = flat(0), to = valley();
  CHECK(ta::meshing::measureMaxError(from.vertices_s, to) == Approx(0).margin(1e-7));
  const double truth = 0.1 / std::sqrt(1.01);
  const auto b = ta::meshing::boundSurfaceDistance(from, to, 1e-4, 1.0);
  CHECK(b.bound_m >= truth - 1e-6);
  CHECK(b.bound_m <= truth + 1e-4 + 1e-6);
  CHECK(b.lower_m <= b.bound_m);
  // The other way round the valley's bottom is 0.1 m below the flat.
  const auto back = ta::meshing::boundSurfaceDistance(to, from, 1e-4, 1.0);
  CHECK(back.bound_m == Approx(0.1).margin(2e-4));
}

TEST_CASE("the surface distance bound stops early past give_up_above_m and handles empty meshes") {
  const auto b = ta::meshing::boundSurfaceDistance(flat(0), flat(0.5f), 1e-4, 0.1);
  CHECK(b.bound_m > 0.1);
  CHECK(ta::meshing::boundSurfaceDistance(Mesh{}, flat(0), 1e-4, 1.0).bound_m == 0);
  CHECK(std::isinf(ta::meshing::boundSurfaceDistance(flat(0), Mesh{}, 1e-4, 1.0).bound_m));
}
