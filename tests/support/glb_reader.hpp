#pragma once
// A strict reader of binary glTF 2.0 (GLB) for tests: the 12-byte header,
// a JSON chunk and a BIN chunk, each checked against the spec's layout, and
// the bytes of a buffer view.

#include <array>
#include <catch2/catch.hpp>
#include <cstdint>
#include <cstring>
#include <nlohmann/json.hpp>
#include <string>

namespace ta::test {

struct Glb {
  std::uint32_t version = 0;
  nlohmann::json json;
  std::string bin;
};

inline std::uint32_t u32le(const std::string& bytes, std::size_t at) {
  REQUIRE(at + 4 <= bytes.size());
  std::uint32_t v = 0;
  for (int i = 3; i >= 0; --i)
    v = (v << 8) | static_cast<unsigned char>(bytes[at + static_cast<std::size_t>(i)]);
  return v;
}

inline Glb readGlb(const std::string& bytes) {
  constexpr std::uint32_t kMagic = 0x46546C67;      // "glTF"
  constexpr std::uint32_t kJsonChunk = 0x4E4F534A;  // "JSON"
  constexpr std::uint32_t kBinChunk = 0x004E4942;   // "BIN\0"
  Glb glb;
  REQUIRE(bytes.size() >= 20);
  REQUIRE(u32le(bytes, 0) == kMagic);
  glb.version = u32le(bytes, 4);
  REQUIRE(u32le(bytes, 8) == bytes.size());
  const std::uint32_t json_length = u32le(bytes, 12);
  REQUIRE(u32le(bytes, 16) == kJsonChunk);
  REQUIRE(json_length % 4 == 0);
  REQUIRE(20 + std::size_t{json_length} <= bytes.size());
  glb.json = nlohmann::json::parse(bytes.substr(20, json_length));
  const std::size_t bin_at = 20 + std::size_t{json_length};
  if (bin_at < bytes.size()) {
    const std::uint32_t bin_length = u32le(bytes, bin_at);
    REQUIRE(u32le(bytes, bin_at + 4) == kBinChunk);
    REQUIRE(bin_length % 4 == 0);
    REQUIRE(bin_at + 8 + bin_length == bytes.size());
    glb.bin = bytes.substr(bin_at + 8, bin_length);
  }
  return glb;
}

// The bytes of buffer view `view` (of buffer 0, the BIN chunk).
inline std::string bufferViewBytes(const Glb& glb, std::size_t view) {
  const auto& v = glb.json.at("bufferViews").at(view);
  REQUIRE(v.value("buffer", 0) == 0);
  const std::size_t offset = v.value("byteOffset", std::size_t{0});
  const std::size_t length = v.at("byteLength").get<std::size_t>();
  REQUIRE(offset + length <= glb.bin.size());
  return glb.bin.substr(offset, length);
}

// The one triangle primitive of the one mesh.
inline const nlohmann::json& onlyPrimitive(const Glb& glb) {
  REQUIRE(glb.json.at("meshes").size() == 1);
  REQUIRE(glb.json["meshes"][0].at("primitives").size() == 1);
  const auto& p = glb.json["meshes"][0]["primitives"][0];
  REQUIRE(p.value("mode", 4) == 4);  // TRIANGLES
  return p;
}

// The node holding the mesh, its 4x4 matrix (column-major, as glTF writes it).
inline std::array<double, 16> meshNodeMatrix(const Glb& glb) {
  for (const auto& node : glb.json.at("nodes")) {
    if (!node.contains("mesh")) continue;
    REQUIRE(node.contains("matrix"));
    std::array<double, 16> m{};
    for (std::size_t i = 0; i < 16; ++i) m[i] = node["matrix"].at(i).get<double>();
    return m;
  }
  FAIL("no node holds the mesh");
  return {};
}

}  // namespace ta::test
