#include "ta/storage/glb.hpp"

#include <algorithm>
#include <cstdint>
#include <exception>
#include <memory>
#include <new>
#include <string>
#include <vector>

#include "draco/compression/draco_compression_options.h"
#include "draco/io/gltf_encoder.h"
#include "draco/material/material_library.h"
#include "draco/metadata/geometry_metadata.h"
#include "draco/scene/scene.h"
#include "draco/scene/scene_utils.h"
#include "draco/scene/trs_matrix.h"
#include "draco_codec.hpp"
#include "draco_mesh.hpp"
#include "ta/core/version.hpp"

namespace ta::storage {
namespace {

Eigen::Matrix4d nodeMatrix(const std::optional<Pose>& T_WS) {
  Eigen::Matrix4d y_from_z = Eigen::Matrix4d::Zero();
  y_from_z(0, 0) = 1;
  y_from_z(1, 2) = 1;
  y_from_z(2, 1) = -1;
  y_from_z(3, 3) = 1;
  if (!T_WS) return y_from_z;
  Eigen::Matrix4d t = Eigen::Matrix4d::Identity();
  t.topLeftCorner<3, 3>() = T_WS->rotation.normalized().toRotationMatrix();
  t.topRightCorner<3, 1>() = T_WS->translation_m;
  return y_from_z * t;
}

Status validateAttributes(const Mesh& mesh, const std::vector<GlbVertexAttribute>& attributes) {
  for (const auto& a : attributes) {
    const bool named = a.name.size() >= 2 && a.name[0] == '_' &&
                       std::all_of(a.name.begin() + 1, a.name.end(), [](char c) {
                         return (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') || c == '_';
                       });
    if (!named)
      return Error::invalid("glb.attributes",
                            "'" + a.name + "' is not an application-specific glTF name");
    if (a.values.size() != mesh.vertices_s.size()) {
      return Error::invalid("glb.attributes",
                            a.name + " has " + std::to_string(a.values.size()) + " values for " +
                                std::to_string(mesh.vertices_s.size()) + " vertices");
    }
  }
  return {};
}

// Adds each attribute as a GENERIC float attribute whose metadata carries
// its glTF name: Draco's glTF encoder writes such attributes under that name.
void addAttributes(const std::vector<GlbVertexAttribute>& attributes, draco::Mesh& dm) {
  for (const auto& a : attributes) {
    draco::GeometryAttribute generic;
    generic.Init(draco::GeometryAttribute::GENERIC, nullptr, 1, draco::DT_FLOAT32, false,
                 sizeof(float), 0);
    const int id = dm.AddAttribute(generic, /*identity_mapping=*/true,
                                   static_cast<std::uint32_t>(a.values.size()));
    dm.attribute(id)->buffer()->Write(0, a.values.data(), a.values.size() * sizeof(float));
    auto metadata = std::make_unique<draco::AttributeMetadata>();
    metadata->AddEntryString(draco::GltfEncoder::kDracoMetadataGltfAttributeName, a.name);
    dm.AddAttributeMetadata(id, std::move(metadata));
  }
}

// The colour as glTF's COLOR_0 takes it. Every vertex attribute's elements
// must sit on 4-byte boundaries, which three uint8 channels do not: 8-bit
// colour goes as RGBA, opaque, normalized unsigned bytes. 16-bit colour goes
// as float RGB (channel / 65535, exact: a float holds 24 bits), since
// Debian's Draco 1.5.5 glTF encoder writes no unsigned short COLOR; a reader
// gets the 16-bit value back as round(v * 65535).
void colourForGltf(const Mesh& mesh, draco::Mesh& dm) {
  if (!mesh.hasColour()) return;
  const int old_id = dm.GetNamedAttributeId(draco::GeometryAttribute::COLOR);
  if (old_id >= 0) dm.DeleteAttribute(old_id);
  const bool wide = mesh.colour_bits > 8;
  const auto n = static_cast<std::uint32_t>(mesh.colour.size());
  draco::GeometryAttribute colour;
  if (wide) {
    colour.Init(draco::GeometryAttribute::COLOR, nullptr, 3, draco::DT_FLOAT32, false,
                3 * sizeof(float), 0);
  } else {
    colour.Init(draco::GeometryAttribute::COLOR, nullptr, 4, draco::DT_UINT8, true,
                4 * sizeof(std::uint8_t), 0);
  }
  const int id = dm.AddAttribute(colour, /*identity_mapping=*/true, n);
  if (wide) {
    std::vector<float> values;
    values.reserve(3 * n);
    for (const Rgb& c : mesh.colour) {
      for (const std::uint16_t v : c) values.push_back(static_cast<float>(v) / 65535.0f);
    }
    dm.attribute(id)->buffer()->Write(0, values.data(), values.size() * sizeof(float));
  } else {
    std::vector<std::uint8_t> values;
    values.reserve(4 * n);
    for (const Rgb& c : mesh.colour) {
      for (const std::uint16_t v : c) values.push_back(static_cast<std::uint8_t>(v));
      values.push_back(255);
    }
    dm.attribute(id)->buffer()->Write(0, values.data(), values.size());
  }
}

std::uint32_t readU32le(const std::string& bytes, std::size_t at) {
  std::uint32_t v = 0;
  for (int k = 3; k >= 0; --k) v = (v << 8) | static_cast<unsigned char>(bytes[at + k]);
  return v;
}

void writeU32le(std::string& bytes, std::size_t at, std::uint32_t v) {
  for (int k = 0; k < 4; ++k) bytes[at + k] = static_cast<char>((v >> (8 * k)) & 0xFF);
}

// Draco's glTF encoder names itself the asset's generator ("draco_decoder")
// and has no setting for it: the JSON chunk is rewritten to name us. The
// chunk is padded with spaces to 4 bytes, as glTF requires, and the chunk and
// file lengths follow.
Status nameGenerator(std::string& glb) {
  static const std::string kDraco = "\"generator\":\"draco_decoder\"";
  const std::string ours = "\"generator\":\"terrain-atlas " + std::string(kVersion) + "\"";
  // GLB: 12-byte header, then the JSON chunk's length and type, then its text.
  if (glb.size() < 20 || readU32le(glb, 16) != 0x4E4F534Au)
    return Error::internal("glb", "Draco's glTF encoder wrote no JSON chunk first");
  const std::uint32_t json_bytes = readU32le(glb, 12);
  std::string json = glb.substr(20, json_bytes);
  const std::size_t at = json.find(kDraco);
  if (at == std::string::npos)
    return Error::internal("glb", "Draco's glTF encoder named no generator we know");
  json.replace(at, kDraco.size(), ours);
  while (!json.empty() && json.back() == ' ') json.pop_back();
  json.append((4 - json.size() % 4) % 4, ' ');
  std::string out = glb.substr(0, 20) + json + glb.substr(20 + json_bytes);
  writeU32le(out, 12, static_cast<std::uint32_t>(json.size()));
  writeU32le(out, 8, static_cast<std::uint32_t>(out.size()));
  glb = std::move(out);
  return {};
}

}  // namespace

Result<GlbEncoding> encodeGlb(const Mesh& mesh, const GlbOptions& options) {
  TA_RETURN_IF_ERROR(validateForDraco(mesh, "glb"));
  if (options.T_WS) TA_RETURN_IF_ERROR(validatePose(*options.T_WS, "glb.T_WS"));
  TA_RETURN_IF_ERROR(validateAttributes(mesh, options.attributes));
  GlbEncoding out;
  draco::DracoCompressionOptions compression;
  if (options.draco) {
    TA_ASSIGN_OR_RETURN(const DracoQuantization q,
                        quantizationFor(mesh, options.max_quantization_error_m));
    out.position_bits = q.position_bits;
    out.quantization_error_m = q.quantization_error_m;
    compression.quantization_position.SetQuantizationBits(q.position_bits);
    // Draco's glTF encoder runs at speed 10 - level: level 6 is speed 4,
    // encodeDraco's choice (draco_codec.hpp DracoSpeed).
    compression.compression_level = 10 - DracoSpeed{}.encoding;
    // Class and slope values come back exactly, not on an 8-bit grid.
    compression.quantization_bits_generic = 0;
    // And a 16-bit colour's floats exactly (8-bit colour is integers, never
    // quantized).
    compression.quantization_bits_color = 0;
  }
  try {
    auto dm = std::make_unique<draco::Mesh>();
    fillDraco(mesh, *dm);
    colourForGltf(mesh, *dm);
    addAttributes(options.attributes, *dm);
    auto scene_or = draco::SceneUtils::MeshToScene(std::move(dm));
    if (!scene_or.ok()) {
      return Error::internal(
          "glb", std::string("Draco could not make a scene: ") + scene_or.status().error_msg());
    }
    std::unique_ptr<draco::Scene> scene = std::move(scene_or).value();
    if (scene->NumRootNodes() != 1) {
      return Error::internal(
          "glb", "Draco made a scene of " + std::to_string(scene->NumRootNodes()) + " root nodes");
    }
    draco::TrsMatrix matrix;
    matrix.SetMatrix(nodeMatrix(options.T_WS));
    scene->GetNode(scene->GetRootNodeIndex(0))->SetTrsMatrix(matrix);
    // Terrain is not metal: Draco's default material is (metallicFactor 1),
    // which glTF viewers draw dark and mirror-like. Rough and dielectric.
    draco::MaterialLibrary& materials = scene->GetMaterialLibrary();
    if (materials.NumMaterials() == 0) materials.MutableMaterial(0);
    for (std::size_t i = 0; i < materials.NumMaterials(); ++i) {
      draco::Material* material = materials.MutableMaterial(static_cast<int>(i));
      material->SetMetallicFactor(0.0f);
      material->SetRoughnessFactor(1.0f);
    }
    // nullptr turns compression off for every mesh of the scene.
    draco::SceneUtils::SetDracoCompressionOptions(options.draco ? &compression : nullptr,
                                                  scene.get());
    draco::GltfEncoder encoder;
    draco::EncoderBuffer buffer;
    const draco::Status status = encoder.EncodeToBuffer(*scene, &buffer);
    if (!status.ok())
      return Error::internal("glb",
                             std::string("Draco's glTF encoder failed: ") + status.error_msg());
    out.bytes.assign(buffer.data(), buffer.size());
    TA_RETURN_IF_ERROR(nameGenerator(out.bytes));
  } catch (const std::bad_alloc&) {
    return Error::internal(
        "glb", "out of memory encoding " + std::to_string(mesh.triangleCount()) + " triangles");
  } catch (const std::exception& e) {
    return Error::internal("glb", std::string("Draco threw: ") + e.what());
  }
  return out;
}

}  // namespace ta::storage
