#include "ta/storage/glb.hpp"

#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstring>
#include <limits>
#include <string>

#include "draco_codec.hpp"
#include "storage/fixtures.hpp"
#include "support/glb_reader.hpp"
#include "ta/core/version.hpp"

using namespace ta;
using nlohmann::json;

namespace {

// A 21 x 21 grid of 0.5 m cells with a bump, 2 m ahead of the sensor, 0.5 m below it.
Mesh bumpyGrid() {
  Mesh m;
  constexpr int n = 21;
  for (int j = 0; j < n; ++j) {
    for (int i = 0; i < n; ++i) {
      const float x = 2 + 0.5f * static_cast<float>(i);
      const float y = -5 + 0.5f * static_cast<float>(j);
      const float z = -0.5f + 0.3f * std::exp(-((x - 7) * (x - 7) + y * y) / 4);
      m.vertices_s.emplace_back(x, y, z);
    }
  }
  for (int j = 0; j + 1 < n; ++j) {
    for (int i = 0; i + 1 < n; ++i) {
      const auto a = static_cast<std::uint32_t>(j * n + i);
      m.triangles.push_back({a, a + 1, a + n + 1});
      m.triangles.push_back({a, a + n + 1, a + n});
    }
  }
  return m;
}

bool contains(const json& list, const std::string& name) {
  for (const auto& e : list) {
    if (e == name) return true;
  }
  return false;
}

std::vector<float> floatsOf(const std::string& bytes) {
  std::vector<float> out(bytes.size() / 4);
  std::memcpy(out.data(), bytes.data(), out.size() * 4);
  return out;
}

// glTF's matrix (column-major) applied to a point.
Eigen::Vector3d applyMatrix(const std::array<double, 16>& m, const Eigen::Vector3d& p) {
  Eigen::Vector3d out;
  for (int r = 0; r < 3; ++r) {
    out[r] = m[static_cast<std::size_t>(r)] * p.x() + m[static_cast<std::size_t>(4 + r)] * p.y() +
             m[static_cast<std::size_t>(8 + r)] * p.z() + m[static_cast<std::size_t>(12 + r)];
  }
  return out;
}

}  // namespace

TEST_CASE(
    "a Draco GLB has the glTF header, a JSON and a BIN chunk, and requires "
    "KHR_draco_mesh_compression") {
  const Mesh mesh = bumpyGrid();
  auto glb = storage::encodeGlb(mesh, {});
  REQUIRE(glb.ok());
  CHECK(glb->position_bits > 0);
  CHECK(glb->quantization_error_m > 0);
  CHECK(glb->quantization_error_m <= storage::GlbOptions{}.max_quantization_error_m);
  const auto file = test::readGlb(glb->bytes);
  CHECK(file.version == 2);
  CHECK(file.json["asset"]["version"] == "2.0");
  CHECK(contains(file.json.at("extensionsUsed"), "KHR_draco_mesh_compression"));
  CHECK(contains(file.json.at("extensionsRequired"), "KHR_draco_mesh_compression"));

  const auto& primitive = test::onlyPrimitive(file);
  const auto& draco = primitive.at("extensions").at("KHR_draco_mesh_compression");
  const auto& position =
      file.json["accessors"].at(primitive["attributes"].at("POSITION").get<std::size_t>());
  const auto& indices = file.json["accessors"].at(primitive.at("indices").get<std::size_t>());
  // Compressed accessors point at no buffer view of their own.
  CHECK_FALSE(position.contains("bufferView"));
  CHECK(position["type"] == "VEC3");
  CHECK(position["componentType"] == 5126);
  CHECK(indices["type"] == "SCALAR");

  // The Draco blob inside decodes with storage's own decoder to the counts
  // the accessors announce, every vertex within the bound of the mesh's.
  const std::string blob = test::bufferViewBytes(file, draco.at("bufferView").get<std::size_t>());
  auto decoded = storage::decodeDraco(blob, "glb");
  REQUIRE(decoded.ok());
  CHECK(decoded->vertexCount() == position["count"].get<std::size_t>());
  CHECK(decoded->triangleCount() * 3 == indices["count"].get<std::size_t>());
  CHECK(decoded->vertexCount() == mesh.vertexCount());
  CHECK(decoded->triangleCount() == mesh.triangleCount());
  double worst = 0;
  for (const auto& v : decoded->vertices_s) {
    double nearest = std::numeric_limits<double>::infinity();
    for (const auto& w : mesh.vertices_s)
      nearest = std::min(nearest, (v - w).cast<double>().norm());
    worst = std::max(worst, nearest);
  }
  CHECK(worst <= glb->quantization_error_m);
  // POSITION min/max (required by glTF) bound the decoded vertices.
  for (int k = 0; k < 3; ++k) {
    const auto ku = static_cast<std::size_t>(k);
    float lo = std::numeric_limits<float>::infinity(), hi = -lo;
    for (const auto& v : decoded->vertices_s) {
      lo = std::min(lo, v[k]);
      hi = std::max(hi, v[k]);
    }
    CHECK(position.at("min")[ku].get<double>() == Approx(lo).margin(glb->quantization_error_m));
    CHECK(position.at("max")[ku].get<double>() == Approx(hi).margin(glb->quantization_error_m));
  }
}

TEST_CASE(
    "a GLB names terrain-atlas and its version as its generator and has one rough material that "
    "is not metallic") {
  for (const bool draco : {true, false}) {
    INFO("draco " << draco);
    storage::GlbOptions options;
    options.draco = draco;
    auto glb = storage::encodeGlb(bumpyGrid(), options);
    REQUIRE(glb.ok());
    const auto file = test::readGlb(glb->bytes);  // lengths and padding checked
    CHECK(file.json["asset"]["version"] == "2.0");
    CHECK(file.json["asset"]["generator"] == "terrain-atlas " + std::string(kVersion));
    REQUIRE(file.json["materials"].size() == 1);
    const auto& pbr = file.json["materials"][0]["pbrMetallicRoughness"];
    CHECK(pbr["metallicFactor"] == 0);
    CHECK(pbr["roughnessFactor"] == 1);
    CHECK(test::onlyPrimitive(file)["material"] == 0);
  }
}

TEST_CASE("a finer quantization budget takes more position bits and keeps its bound") {
  const Mesh mesh = bumpyGrid();
  storage::GlbOptions coarse;
  coarse.max_quantization_error_m = 0.01;
  storage::GlbOptions fine;
  fine.max_quantization_error_m = 0.0001;
  auto a = storage::encodeGlb(mesh, coarse);
  auto b = storage::encodeGlb(mesh, fine);
  REQUIRE(a.ok());
  REQUIRE(b.ok());
  CHECK(a->position_bits < b->position_bits);
  CHECK(a->quantization_error_m <= 0.01);
  CHECK(b->quantization_error_m <= 0.0001);
}

TEST_CASE("a plain GLB holds the exact float positions and indices and no Draco extension") {
  const Mesh mesh = bumpyGrid();
  storage::GlbOptions options;
  options.draco = false;
  auto glb = storage::encodeGlb(mesh, options);
  REQUIRE(glb.ok());
  CHECK(glb->position_bits == 0);
  CHECK(glb->quantization_error_m == 0);
  const auto file = test::readGlb(glb->bytes);
  CHECK_FALSE(file.json.contains("extensionsRequired"));
  const auto& primitive = test::onlyPrimitive(file);
  CHECK_FALSE(primitive.contains("extensions"));
  const auto& position =
      file.json["accessors"].at(primitive["attributes"].at("POSITION").get<std::size_t>());
  const auto& indices = file.json["accessors"].at(primitive.at("indices").get<std::size_t>());
  REQUIRE(position["count"] == mesh.vertexCount());
  REQUIRE(indices["count"] == mesh.triangleCount() * 3);
  CHECK(position["componentType"] == 5126);

  const auto floats =
      floatsOf(test::bufferViewBytes(file, position.at("bufferView").get<std::size_t>()));
  REQUIRE(floats.size() >= mesh.vertexCount() * 3);
  // A plain encoder may reorder vertices; every one must be there exactly.
  std::vector<Eigen::Vector3f> got;
  for (std::size_t i = 0; i < mesh.vertexCount(); ++i)
    got.emplace_back(floats[3 * i], floats[3 * i + 1], floats[3 * i + 2]);
  const auto less = [](const Eigen::Vector3f& a, const Eigen::Vector3f& b) {
    return std::lexicographical_compare(a.data(), a.data() + 3, b.data(), b.data() + 3);
  };
  auto want = mesh.vertices_s;
  std::sort(got.begin(), got.end(), less);
  std::sort(want.begin(), want.end(), less);
  CHECK(got == want);

  const std::string index_bytes =
      test::bufferViewBytes(file, indices.at("bufferView").get<std::size_t>());
  const int size = indices["componentType"] == 5123 ? 2 : 4;
  REQUIRE((indices["componentType"] == 5123 || indices["componentType"] == 5125));
  REQUIRE(index_bytes.size() >= mesh.triangleCount() * 3 * static_cast<std::size_t>(size));
  std::uint32_t max_index = 0;
  for (std::size_t i = 0; i < mesh.triangleCount() * 3; ++i) {
    std::uint32_t v = 0;
    std::memcpy(&v, index_bytes.data() + i * static_cast<std::size_t>(size),
                static_cast<std::size_t>(size));
    max_index = std::max(max_index, v);
  }
  CHECK(max_index == mesh.vertexCount() - 1);
}

TEST_CASE("the node matrix turns our z-up frame into glTF's y-up, with the site pose when given") {
  const Mesh mesh = bumpyGrid();
  storage::GlbOptions options;
  options.draco = false;
  auto sensor = storage::encodeGlb(mesh, options);
  REQUIRE(sensor.ok());
  const auto m = test::meshNodeMatrix(test::readGlb(sensor->bytes));
  // (x, y, z) -> (x, z, -y): up is glTF's +Y.
  const Eigen::Vector3d p(3, 4, 5);
  CHECK((applyMatrix(m, p) - Eigen::Vector3d(3, 5, -4)).norm() < 1e-12);

  // Far from W's origin, the pose's digits survive in the matrix.
  Pose T_WS = test::poseAt(1234.567891, -890.123457, 10.5, 0.5236);
  options.T_WS = T_WS;
  auto site = storage::encodeGlb(mesh, options);
  REQUIRE(site.ok());
  const auto ms = test::meshNodeMatrix(test::readGlb(site->bytes));
  const Eigen::Vector3d w = T_WS.apply(p);
  CHECK((applyMatrix(ms, p) - Eigen::Vector3d(w.x(), w.z(), -w.y())).norm() < 1e-9);
}

TEST_CASE("encodeGlb refuses what Draco cannot take, naming the field") {
  Mesh empty;
  auto none = storage::encodeGlb(empty, {});
  REQUIRE_FALSE(none.ok());
  CHECK(none.error().code == ErrorCode::kInvalid);
  CHECK(none.error().where == "glb");

  Mesh out_of_range = bumpyGrid();
  out_of_range.triangles[3][1] = 100000;
  auto oor = storage::encodeGlb(out_of_range, {});
  REQUIRE_FALSE(oor.ok());
  CHECK(oor.error().where == "glb");

  Mesh nan = bumpyGrid();
  nan.vertices_s[5].y() = std::numeric_limits<float>::quiet_NaN();
  storage::GlbOptions plain;
  plain.draco = false;
  auto n = storage::encodeGlb(nan, plain);
  REQUIRE_FALSE(n.ok());
  CHECK(n.error().where == "glb");

  storage::GlbOptions bad_pose;
  bad_pose.T_WS = Pose{};
  bad_pose.T_WS->rotation = Eigen::Quaterniond(2, 0, 0, 0);
  auto p = storage::encodeGlb(bumpyGrid(), bad_pose);
  REQUIRE_FALSE(p.ok());
  CHECK(p.error().where == "glb.T_WS.q");

  storage::GlbOptions too_fine;
  too_fine.max_quantization_error_m = 1e-9;
  auto f = storage::encodeGlb(bumpyGrid(), too_fine);
  REQUIRE_FALSE(f.ok());
  CHECK(f.error().where == "draco.quantization");
}
