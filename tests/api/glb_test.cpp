#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>
#include <string>

#include "api/api_fixtures.hpp"
#include "storage/fixtures.hpp"
#include "support/glb_reader.hpp"
#include "ta/api/service.hpp"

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
    "a submap's mesh as glb-plain has no Draco, and frame=site puts the pose in the node matrix") {
  ApiHarness api;
  test::addSquare(*api.atlas, 1, test::poseAt(100, 200, 3), 2.0);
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
  const auto m = test::meshNodeMatrix(test::readGlb(site.body));
  // Column-major translation: glTF (x, y, z) = our (x, z, -y).
  CHECK(m[12] == Approx(100));
  CHECK(m[13] == Approx(3));
  CHECK(m[14] == Approx(-200));
  CHECK(api.get("/v1/submaps/1/mesh?format=glb&frame=site").status == 200);
}

TEST_CASE("a mesh in an unknown format is 400 naming format; of an unknown submap 404") {
  ApiHarness api;
  test::addSquare(*api.atlas, 1, test::poseAt(0, 0));
  CHECK(problemOf(api.get("/v1/submaps/1/mesh?format=gltf"), 400)["field"] == "format");
  CHECK(problemOf(api.get("/v1/submaps/1/mesh?format=glb&frame=world"), 400)["field"] == "frame");
  problemOf(api.get("/v1/submaps/9/mesh?format=glb"), 404);
}
