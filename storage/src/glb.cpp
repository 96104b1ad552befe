#include "ta/storage/glb.hpp"

#include <exception>
#include <memory>
#include <new>

#include "draco/compression/draco_compression_options.h"
#include "draco/io/gltf_encoder.h"
#include "draco/scene/scene.h"
#include "draco/scene/scene_utils.h"
#include "draco/scene/trs_matrix.h"
#include "draco_codec.hpp"
#include "draco_mesh.hpp"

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

}  // namespace

Result<GlbEncoding> encodeGlb(const Mesh& mesh, const GlbOptions& options) {
  TA_RETURN_IF_ERROR(validateForDraco(mesh, "glb"));
  if (options.T_WS) TA_RETURN_IF_ERROR(validatePose(*options.T_WS, "glb.T_WS"));
  GlbEncoding out;
  draco::DracoCompressionOptions compression;
  if (options.draco) {
    TA_ASSIGN_OR_RETURN(const DracoQuantization q, quantizationFor(mesh, options.max_quantization_error_m));
    out.position_bits = q.position_bits;
    out.quantization_error_m = q.quantization_error_m;
    compression.quantization_position.SetQuantizationBits(q.position_bits);
    // Draco's glTF encoder runs at speed 10 - level: level 6 is speed 4,
    // encodeDraco's choice (draco_codec.hpp DracoSpeed).
    compression.compression_level = 10 - DracoSpeed{}.encoding;
  }
  try {
    auto dm = std::make_unique<draco::Mesh>();
    fillDraco(mesh, *dm);
    auto scene_or = draco::SceneUtils::MeshToScene(std::move(dm));
    if (!scene_or.ok()) {
      return Error::internal("glb", std::string("Draco could not make a scene: ") + scene_or.status().error_msg());
    }
    std::unique_ptr<draco::Scene> scene = std::move(scene_or).value();
    if (scene->NumRootNodes() != 1) {
      return Error::internal("glb", "Draco made a scene of " + std::to_string(scene->NumRootNodes()) + " root nodes");
    }
    draco::TrsMatrix matrix;
    matrix.SetMatrix(nodeMatrix(options.T_WS));
    scene->GetNode(scene->GetRootNodeIndex(0))->SetTrsMatrix(matrix);
    // nullptr turns compression off for every mesh of the scene.
    draco::SceneUtils::SetDracoCompressionOptions(options.draco ? &compression : nullptr, scene.get());
    draco::GltfEncoder encoder;
    draco::EncoderBuffer buffer;
    const draco::Status status = encoder.EncodeToBuffer(*scene, &buffer);
    if (!status.ok()) return Error::internal("glb", std::string("Draco's glTF encoder failed: ") + status.error_msg());
    out.bytes.assign(buffer.data(), buffer.size());
  } catch (const std::bad_alloc&) {
    return Error::internal("glb", "out of memory encoding " + std::to_string(mesh.triangleCount()) + " triangles");
  } catch (const std::exception& e) {
    return Error::internal("glb", std::string("Draco threw: ") + e.what());
  }
  return out;
}

}  // namespace ta::storage
