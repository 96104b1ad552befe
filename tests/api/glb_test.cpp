#include <Eigen/Core>
#include <catch2/catch.hpp>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "api/api_fixtures.hpp"
#include "storage/fixtures.hpp"
#include "support/glb_reader.hpp"
#include "support/temp_dir.hpp"
#include "ta/api/service.hpp"
#include "ta/core/version.hpp"
#include "ta/storage/export.hpp"
#include "tools/run_program.hpp"

using namespace ta;
using nlohmann::json;
using test::ApiHarness;
using test::problemOf;

namespace {

bool contains(const json& list, const std::string& name) {
  for (const auto& e : list) {
    if (e == name) return true;
  }
  return false;
}

using ta::test::headerOf;

}  // namespace

TEST_CASE("a submap's mesh as glb is binary glTF with its mesh Draco-compressed") {
  ApiHarness api;
  const auto rec = test::addSquare(*api.atlas, 1, test::poseAt(100, 200), 2.0);
  const auto r = api.get("/v1/submaps/1/mesh?format=glb");
  INFO(r.body.substr(0, 200));
  REQUIRE(r.status == 200);
  CHECK(r.content_type == "model/gltf-binary");
  CHECK(headerOf(r, "Content-Disposition") == "attachment; filename=\"submap-1-sensor.glb\"");
  const auto glb = test::readGlb(r.body);
  CHECK(glb.version == 2);
  CHECK(contains(glb.json["extensionsRequired"], "KHR_draco_mesh_compression"));
  CHECK(contains(glb.json["extensionsUsed"], "KHR_draco_mesh_compression"));
  const auto& primitive = test::onlyPrimitive(glb);
  CHECK(primitive["extensions"].contains("KHR_draco_mesh_compression"));
  const auto& position =
      glb.json["accessors"][primitive["attributes"]["POSITION"].get<std::size_t>()];
  const auto& indices = glb.json["accessors"][primitive["indices"].get<std::size_t>()];
  CHECK(position["count"] == rec.counts.vertices);
  CHECK(indices["count"] == rec.counts.triangles * 3);
}

TEST_CASE(
    "a submap's mesh as glb-plain has no Draco, and with frame=site its node matrix maps its "
    "vertices onto the submap in W") {
  ApiHarness api;
  const auto rec = test::addSquare(*api.atlas, 1, test::poseAt(100, 200, 3, 0.5), 2.0);
  const auto plain = api.get("/v1/submaps/1/mesh?format=glb-plain");
  REQUIRE(plain.status == 200);
  const auto p = test::readGlb(plain.body);
  CHECK_FALSE(p.json.contains("extensionsRequired"));
  CHECK(test::onlyPrimitive(p)["attributes"].contains("POSITION"));
  const auto sensor = test::meshNodeMatrix(p);
  CHECK(sensor[12] == 0.0);  // no translation in S

  const auto site = api.get("/v1/submaps/1/mesh?format=glb-plain&frame=site");
  REQUIRE(site.status == 200);
  CHECK(headerOf(site, "Content-Disposition") == "attachment; filename=\"submap-1-site.glb\"");
  const auto glb = test::readGlb(site.body);
  const auto m = test::meshNodeMatrix(glb);
  // The float vertices, through the column-major node matrix into glTF's
  // frame, then glTF (x, y, z) = our (x, z, -y): the submap's box in W.
  const auto& position =
      glb.json["accessors"][test::onlyPrimitive(glb)["attributes"]["POSITION"].get<std::size_t>()];
  REQUIRE(position["componentType"] == 5126);  // float
  const std::string bytes = test::bufferViewBytes(glb, position["bufferView"].get<std::size_t>());
  const std::size_t count = position["count"].get<std::size_t>();
  REQUIRE(count == rec.counts.vertices);
  Eigen::Vector3d lo = Eigen::Vector3d::Constant(1e300), hi = -lo;
  for (std::size_t i = 0; i < count; ++i) {
    float v[3];
    std::memcpy(v, bytes.data() + 12 * i, sizeof v);
    double g[3];
    for (int r = 0; r < 3; ++r)
      g[r] = m[static_cast<std::size_t>(r)] * v[0] + m[static_cast<std::size_t>(4 + r)] * v[1] +
             m[static_cast<std::size_t>(8 + r)] * v[2] + m[static_cast<std::size_t>(12 + r)];
    const Eigen::Vector3d w(g[0], -g[2], g[1]);
    lo = lo.cwiseMin(w);
    hi = hi.cwiseMax(w);
  }
  CHECK((lo - rec.box_w.min_m).norm() < 1e-4);
  CHECK((hi - rec.box_w.max_m).norm() < 1e-4);
  CHECK(api.get("/v1/submaps/1/mesh?format=glb&frame=site").status == 200);
}

TEST_CASE(
    "the HTTP GLB is atlas export's: _CLASS and _SLOPE_DEG per vertex, terrain-atlas as its "
    "generator, a material that is not metallic, the same bytes") {
  ApiHarness api;
  test::addSquare(*api.atlas, 1, test::poseAt(10, 20, 1), 2.0);
  for (const std::string format : {"glb", "glb-plain"}) {
    for (const std::string frame : {"sensor", "site"}) {
      INFO(format << " " << frame);
      const auto r = api.get("/v1/submaps/1/mesh?format=" + format + "&frame=" + frame);
      REQUIRE(r.status == 200);
      const auto glb = test::readGlb(r.body);
      const auto& attributes = test::onlyPrimitive(glb)["attributes"];
      CHECK(attributes.contains("_CLASS"));
      CHECK(attributes.contains("_SLOPE_DEG"));
      CHECK(glb.json["asset"]["generator"] == "terrain-atlas " + std::string(ta::kVersion));
      REQUIRE(glb.json["materials"].size() == 1);
      CHECK(glb.json["materials"][0]["pbrMetallicRoughness"]["metallicFactor"] == 0);
      // What `atlas export submap` writes, byte for byte.
      const auto mesh = storage::exportSubmapMesh(
          *api.atlas, SubmapId{1},
          frame == "site" ? terrain::MeshFrame::kSite : terrain::MeshFrame::kSensor);
      REQUIRE(mesh.ok());
      const auto cli = storage::encodeExportMesh(
          *mesh, format == "glb" ? storage::ExportFormat::kGlb : storage::ExportFormat::kGlbPlain,
          {});
      REQUIRE(cli.ok());
      CHECK(r.body == *cli);
    }
  }
}

TEST_CASE(
    "the HTTP GLB passes the Khronos glTF validator and Draco's own decoder, in both frames, with "
    "and without Draco") {
  INFO("the GLB checkers are installed by `make deps` (npm ci in " << TA_JS_DIR << ")");
  REQUIRE(std::filesystem::exists(std::filesystem::path(TA_JS_DIR) / "node_modules" /
                                  "gltf-validator"));
  ApiHarness api;
  const auto rec = test::addSquare(*api.atlas, 1, test::poseAt(1500, -2500, 4, 1.0), 3.0);
  test::TempDir dir;
  for (const std::string format : {"glb", "glb-plain"}) {
    for (const std::string frame : {"sensor", "site"}) {
      INFO(format << " " << frame);
      const auto r = api.get("/v1/submaps/1/mesh?format=" + format + "&frame=" + frame);
      REQUIRE(r.status == 200);
      const auto file = dir.path() / (format + "-" + frame + ".glb");
      std::ofstream(file, std::ios::binary) << r.body;
      const auto run = test::runProgram(
          TA_NODE_PATH,
          {std::string(TA_JS_DIR) + "/check_glb.mjs", file.string(),
           format == "glb" ? "--draco" : "--plain", "--triangles",
           std::to_string(rec.counts.triangles), "--attributes", "_CLASS,_SLOPE_DEG"},
          std::chrono::seconds(120));
      INFO(run.output);
      REQUIRE(run.exit_code == 0);
      const auto report = json::parse(run.output.substr(0, run.output.find('\n')));
      CHECK(report["errors"] == 0);
      CHECK(report["warnings"] == 0);
    }
  }
}

TEST_CASE("a submap's mesh as obj is atlas export's OBJ, in the frame asked") {
  ApiHarness api;
  const auto rec = test::addSquare(*api.atlas, 1, test::poseAt(10, 20, 1), 2.0);
  const auto r = api.get("/v1/submaps/1/mesh?format=obj&frame=site");
  INFO(r.body.substr(0, 300));
  REQUIRE(r.status == 200);
  CHECK(r.content_type == "model/obj");
  CHECK(headerOf(r, "Content-Disposition") == "attachment; filename=\"submap-1-site.obj\"");
  std::size_t vertices = 0, faces = 0, groups = 0;
  std::istringstream lines(r.body);
  for (std::string line; std::getline(lines, line);) {
    if (line.rfind("v ", 0) == 0) ++vertices;
    if (line.rfind("f ", 0) == 0) ++faces;
    if (line.rfind("g submap_1_", 0) == 0) ++groups;
  }
  CHECK(vertices == rec.counts.vertices);
  CHECK(faces == rec.counts.triangles);
  CHECK(groups == 1);
  const auto sensor = api.get("/v1/submaps/1/mesh?format=obj");
  REQUIRE(sensor.status == 200);
  CHECK(headerOf(sensor, "Content-Disposition") == "attachment; filename=\"submap-1-sensor.obj\"");
  CHECK(sensor.body != r.body);
}

TEST_CASE("a mesh in an unknown format is 400 naming format, of an unknown submap 404") {
  ApiHarness api;
  test::addSquare(*api.atlas, 1, test::poseAt(0, 0));
  CHECK(problemOf(api.get("/v1/submaps/1/mesh?format=gltf"), 400)["field"] == "format");
  CHECK(problemOf(api.get("/v1/submaps/1/mesh?format=glb&frame=world"), 400)["field"] == "frame");
  problemOf(api.get("/v1/submaps/9/mesh?format=glb"), 404);
}

TEST_CASE(
    "a coloured submap's GLB carries COLOR_0 (8 bits as normalized unsigned bytes, 16 as floats) "
    "and passes the Khronos glTF validator and Draco's own decoder") {
  INFO("the GLB checkers are installed by `make deps` (npm ci in " << TA_JS_DIR << ")");
  REQUIRE(std::filesystem::exists(std::filesystem::path(TA_JS_DIR) / "node_modules" /
                                  "gltf-validator"));
  ApiHarness api;
  for (const int bits : {8, 16}) {
    const std::uint64_t n = bits == 8 ? 1 : 2;
    const Scan scan = test::tinyScan(n, test::poseAt(30.0 * n, 10, 1));
    REQUIRE(api.atlas->enqueueScan(scan, 1).ok());
    meshing::MeshedScan meshed = test::squareMeshed(3.0);
    const std::uint16_t top = bits == 8 ? 255 : 65535;
    meshed.mesh.colour = {{top, 0, 0}, {0, top, 0}, {0, 0, top}, {top, top, 7}};
    meshed.mesh.colour_bits = bits;
    meshed.full_resolution.colour = meshed.mesh.colour;
    meshed.full_resolution.colour_bits = bits;
    REQUIRE(api.atlas->storeSubmap(test::sourceOf(scan), meshed).ok());
  }
  test::TempDir dir;
  for (const int bits : {8, 16}) {
    for (const std::string format : {"glb", "glb-plain"}) {
      INFO(bits << "-bit " << format);
      const std::string id = bits == 8 ? "1" : "2";
      const auto r = api.get("/v1/submaps/" + id + "/mesh?format=" + format + "&frame=site");
      REQUIRE(r.status == 200);
      const auto file = dir.path() / (format + "-" + id + ".glb");
      std::ofstream(file, std::ios::binary) << r.body;
      const auto run = test::runProgram(TA_NODE_PATH,
                                        {std::string(TA_JS_DIR) + "/check_glb.mjs", file.string(),
                                         format == "glb" ? "--draco" : "--plain", "--triangles",
                                         "2", "--attributes", "COLOR_0,_CLASS,_SLOPE_DEG"},
                                        std::chrono::seconds(120));
      INFO(run.output);
      REQUIRE(run.exit_code == 0);
      const auto report = json::parse(run.output.substr(0, run.output.find('\n')));
      CHECK(report["errors"] == 0);
      CHECK(report["warnings"] == 0);
      REQUIRE(report["colour"].is_object());
      // 8 bits: RGBA (glTF's 4-byte alignment), 16: float RGB (Draco 1.5.5's
      // glTF encoder writes no unsigned short colour).
      CHECK(report["colour"]["componentType"] == (bits == 8 ? 5121 : 5126));
      CHECK(report["colour"]["normalized"] == (bits == 8));
      CHECK(report["colour"]["type"] == (bits == 8 ? "VEC4" : "VEC3"));
      if (format == "glb") {
        // Draco's decoder gives the channels back as 0..1.
        CHECK(report["attributes"]["COLOR_0"]["min"] == 0.0);
        CHECK(report["attributes"]["COLOR_0"]["max"] == 1.0);
      }
    }
  }
}
