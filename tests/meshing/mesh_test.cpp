#include "ta/core/mesh.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <numbers>
#include <string>

#include "ta/formats/ply.hpp"

namespace {

using ta::Mesh;

// Little-endian reads at a byte offset, so the test checks the file's byte
// order and not the machine's.
std::uint32_t u32At(const std::string& bytes, std::size_t at) {
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i)
    v = (v << 8) | static_cast<unsigned char>(bytes[at + static_cast<std::size_t>(i)]);
  return v;
}

float f32At(const std::string& bytes, std::size_t at) {
  const std::uint32_t bits = u32At(bytes, at);
  float v = 0;
  std::memcpy(&v, &bits, sizeof(v));
  return v;
}

Mesh twoTriangles() {
  Mesh mesh;
  mesh.vertices_s = {{1, 0, 0}, {2, 0, 0.5f}, {2, 1, 0}, {1, 1, -0.25f}};
  mesh.triangles = {{0, 1, 2}, {0, 2, 3}};
  return mesh;
}

}  // namespace

TEST_CASE("compactVertices drops the unused vertices and keeps the others in input order") {
  Mesh mesh;
  for (int i = 0; i < 7; ++i) mesh.vertices_s.emplace_back(static_cast<float>(i), 0.0f, 0.0f);
  // Vertices 0, 2 and 6 are in no triangle; first use order (5, 1, 3, 4)
  // differs from input order.
  mesh.triangles = {{5, 1, 3}, {3, 1, 4}};
  const std::vector<std::uint32_t> kept = ta::compactVertices(mesh);
  CHECK(kept == std::vector<std::uint32_t>{1, 3, 4, 5});
  REQUIRE(mesh.vertexCount() == 4);
  for (std::size_t i = 0; i < kept.size(); ++i)
    CHECK(mesh.vertices_s[i].x() == static_cast<float>(kept[i]));
  // The same triangles, by position.
  REQUIRE(mesh.triangleCount() == 2);
  CHECK(mesh.triangles[0] == ta::Triangle{3, 0, 1});
  CHECK(mesh.triangles[1] == ta::Triangle{1, 0, 2});
}

TEST_CASE("compactVertices of a mesh that uses every vertex changes nothing") {
  Mesh mesh = twoTriangles();
  const Mesh before = mesh;
  CHECK(ta::compactVertices(mesh) == std::vector<std::uint32_t>{0, 1, 2, 3});
  CHECK(mesh.vertices_s == before.vertices_s);
  CHECK(mesh.triangles == before.triangles);
}

TEST_CASE("compactVertices of a mesh with no triangles leaves no vertices") {
  Mesh mesh;
  mesh.vertices_s = {{1, 2, 3}, {4, 5, 6}};
  CHECK(ta::compactVertices(mesh).empty());
  CHECK(mesh.vertexCount() == 0);
}

TEST_CASE(
    "writeMeshPly writes a binary little-endian header, 12 bytes per vertex and 13 per face") {
  const Mesh mesh = twoTriangles();
  const std::string ply = ta::formats::writeMeshPly(mesh);
  const std::string header =
      "ply\nformat binary_little_endian 1.0\nelement vertex 4\n"
      "property float x\nproperty float y\nproperty float z\nelement face 2\n"
      "property list uchar uint vertex_indices\nend_header\n";
  REQUIRE(ply.compare(0, header.size(), header) == 0);
  REQUIRE(ply.size() == header.size() + 4 * 12 + 2 * 13);
  // Second vertex, then the second face.
  CHECK(f32At(ply, header.size() + 12) == 2.0f);
  CHECK(f32At(ply, header.size() + 12 + 8) == 0.5f);
  const std::size_t face1 = header.size() + 4 * 12 + 13;
  CHECK(static_cast<unsigned char>(ply[face1]) == 3);
  CHECK(u32At(ply, face1 + 1) == 0);
  CHECK(u32At(ply, face1 + 5) == 2);
  CHECK(u32At(ply, face1 + 9) == 3);
}

TEST_CASE("writeMeshPly output reads back as the same vertices") {
  const Mesh mesh = twoTriangles();
  const ta::Result<ta::PointCloud> cloud = ta::formats::readPly(ta::formats::writeMeshPly(mesh));
  REQUIRE(cloud.ok());
  CHECK(cloud->points_s == mesh.vertices_s);
}

TEST_CASE("writeMeshPly of an empty mesh is a header alone") {
  const std::string ply = ta::formats::writeMeshPly(Mesh{});
  CHECK(ply.find("element vertex 0\n") != std::string::npos);
  CHECK(ply.find("element face 0\n") != std::string::npos);
  CHECK(ply.size() == ply.find("end_header\n") + std::string("end_header\n").size());
}

TEST_CASE("angularOf gives azimuth positive to the left and elevation positive up") {
  const ta::AngularPoint ahead = ta::angularOf({10, 0, 0});
  CHECK(ahead.azimuth_rad == 0.0);
  CHECK(ahead.elevation_rad == 0.0);
  const ta::AngularPoint left_up = ta::angularOf({0, 1, 1});
  CHECK(left_up.azimuth_rad == Approx(std::numbers::pi / 2));
  CHECK(left_up.elevation_rad == Approx(std::numbers::pi / 4));
  const ta::AngularPoint origin = ta::angularOf({0, 0, 0});
  CHECK(origin.azimuth_rad == 0.0);
  CHECK(origin.elevation_rad == 0.0);
}
