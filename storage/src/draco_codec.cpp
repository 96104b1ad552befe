#include "draco_codec.hpp"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <exception>
#include <limits>
#include <new>
#include <string>

#include "draco/compression/decode.h"
#include "draco/compression/encode.h"
#include "draco/core/decoder_buffer.h"
#include "draco/core/encoder_buffer.h"
#include "draco_mesh.hpp"
#include "ta/meshing/decimate.hpp"

namespace ta::storage {
namespace {

constexpr int kMinBits = 1;
// Draco accepts up to 30 bits, but its symbol coder counts frequencies in a
// table as long as the largest quantized value, so encoding costs O(2^bits)
// time and memory whatever the mesh: on a 256-vertex mesh 20 ms / 8 MB at 20
// bits, 80 ms / 19 MB at 22, 0.5 s / 124 MB at 25, doubling per bit (4 GB at
// 30). Past 22 bits the step is under an eighth of the float-rounding term of
// the bound, so bits 23-30 would improve the finest reachable bound by at
// most 11 % at that price; they are not offered.
constexpr int kMaxBits = 22;
constexpr double kFloatUnitRoundoff = 0x1.0p-24;

bool finitePositive(double v) {
  return std::isfinite(v) && v > 0;
}

// What Draco quantizes over: the largest side of the bounding box, each side
// computed in float as Draco's ComputeParameters does, 1 when it is 0.
struct QuantizationBox {
  double range_m = 0;
  double max_abs_m = 0;
};

QuantizationBox quantizationBoxOf(const Mesh& mesh) {
  Eigen::Vector3f lo = mesh.vertices_s.front(), hi = lo;
  float max_abs = 0;
  for (const auto& v : mesh.vertices_s) {
    lo = lo.cwiseMin(v);
    hi = hi.cwiseMax(v);
    max_abs = std::max(max_abs, v.cwiseAbs().maxCoeff());
  }
  float range = 0;
  for (int c = 0; c < 3; ++c) range = std::max(range, hi[c] - lo[c]);
  if (range == 0.f) range = 1.f;
  return {static_cast<double>(range), static_cast<double>(max_abs)};
}

}  // namespace

Status validateForDraco(const Mesh& mesh, const std::string& where) {
  if (mesh.vertices_s.empty() || mesh.triangles.empty()) {
    return Error::invalid(where, "the mesh has " + std::to_string(mesh.vertexCount()) +
                                     " vertices and " + std::to_string(mesh.triangleCount()) +
                                     " triangles; nothing to encode");
  }
  // Draco's corner indices are 32-bit signed (3 per face); its point ids 32-bit.
  if (mesh.triangles.size() >
          static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max() / 3) ||
      mesh.vertices_s.size() > static_cast<std::size_t>(std::numeric_limits<std::int32_t>::max())) {
    return Error::invalid(where, "the mesh is too large for Draco (" +
                                     std::to_string(mesh.triangleCount()) + " triangles, " +
                                     std::to_string(mesh.vertexCount()) + " vertices)");
  }
  for (std::size_t i = 0; i < mesh.vertices_s.size(); ++i) {
    if (!mesh.vertices_s[i].allFinite()) {
      return Error::invalid(where, "vertex " + std::to_string(i) + " has a non-finite coordinate");
    }
  }
  const std::size_t n = mesh.vertices_s.size();
  if (mesh.hasIntensity() && mesh.intensity.size() != n) {
    return Error::invalid(where, "the mesh has " + std::to_string(mesh.intensity.size()) +
                                     " intensities for " + std::to_string(n) + " vertices");
  }
  if (mesh.hasColour() && (mesh.colour.size() != n || !validColourBits(mesh.colour_bits))) {
    return Error::invalid(where, "the mesh has " + std::to_string(mesh.colour.size()) +
                                     " colours of " + std::to_string(mesh.colour_bits) +
                                     " bits for " + std::to_string(n) + " vertices");
  }
  for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
    const auto& t = mesh.triangles[i];
    if (t[0] >= n || t[1] >= n || t[2] >= n) {
      return Error::invalid(where, "triangle " + std::to_string(i) + " indexes past the " +
                                       std::to_string(n) + " vertices");
    }
    // Draco would drop such a face silently; say so instead.
    if (t[0] == t[1] || t[1] == t[2] || t[0] == t[2]) {
      return Error::invalid(where, "triangle " + std::to_string(i) + " repeats a vertex");
    }
  }
  return {};
}

void fillDraco(const Mesh& mesh, draco::Mesh& out) {
  const auto n = static_cast<std::uint32_t>(mesh.vertices_s.size());
  out.set_num_points(n);
  draco::GeometryAttribute position;
  position.Init(draco::GeometryAttribute::POSITION, nullptr, 3, draco::DT_FLOAT32, false,
                sizeof(float) * 3, 0);
  const int att_id = out.AddAttribute(position, /*identity_mapping=*/true, n);
  draco::PointAttribute* att = out.attribute(att_id);
  // Eigen::Vector3f is three packed floats, the attribute's layout.
  static_assert(sizeof(Eigen::Vector3f) == 3 * sizeof(float));
  att->buffer()->Write(0, mesh.vertices_s.data(), mesh.vertices_s.size() * sizeof(Eigen::Vector3f));
  // The intensity, when the mesh has one, as Draco's GENERIC attribute of
  // one value a vertex, kept exactly (never quantized: it is the scan's own
  // value; POSITION's encoding does not depend on it). Whole numbers in
  // [0, 65535], what LIDARs and LAS give, go as uint16, which Draco predicts
  // and entropy-codes (0.93 bytes a triangle more at 31k points against
  // 2.07 as raw floats: draco_bench); anything else as float.
  if (mesh.hasIntensity()) {
    assert(mesh.intensity.size() == mesh.vertices_s.size());
    const bool whole = std::all_of(mesh.intensity.begin(), mesh.intensity.end(), [](float v) {
      return v >= 0 && v <= 65535 && v == std::floor(v);
    });
    draco::GeometryAttribute intensity;
    intensity.Init(draco::GeometryAttribute::GENERIC, nullptr, 1,
                   whole ? draco::DT_UINT16 : draco::DT_FLOAT32, false,
                   whole ? sizeof(std::uint16_t) : sizeof(float), 0);
    const int id = out.AddAttribute(intensity, /*identity_mapping=*/true, n);
    if (whole) {
      std::vector<std::uint16_t> values(mesh.intensity.begin(), mesh.intensity.end());
      out.attribute(id)->buffer()->Write(0, values.data(), values.size() * sizeof(std::uint16_t));
    } else {
      out.attribute(id)->buffer()->Write(0, mesh.intensity.data(),
                                         mesh.intensity.size() * sizeof(float));
    }
  }
  // The colour, when the mesh has one, as Draco's COLOR attribute of three
  // normalized channels at the mesh's depth (uint8 or uint16), which Draco
  // predicts and entropy-codes as integers, exactly (glTF's COLOR_0 takes
  // both types). A mesh without colour encodes as it always did.
  if (mesh.hasColour()) {
    assert(mesh.colour.size() == mesh.vertices_s.size());
    const bool wide = mesh.colour_bits > 8;
    draco::GeometryAttribute colour;
    colour.Init(draco::GeometryAttribute::COLOR, nullptr, 3,
                wide ? draco::DT_UINT16 : draco::DT_UINT8, true,
                wide ? 3 * sizeof(std::uint16_t) : 3 * sizeof(std::uint8_t), 0);
    const int id = out.AddAttribute(colour, /*identity_mapping=*/true, n);
    if (wide) {
      static_assert(sizeof(Rgb) == 3 * sizeof(std::uint16_t));
      out.attribute(id)->buffer()->Write(0, mesh.colour.data(), mesh.colour.size() * sizeof(Rgb));
    } else {
      std::vector<std::uint8_t> values(3 * mesh.colour.size());
      for (std::size_t i = 0; i < mesh.colour.size(); ++i) {
        for (int k = 0; k < 3; ++k)
          values[3 * i + k] = static_cast<std::uint8_t>(mesh.colour[i][k]);
      }
      out.attribute(id)->buffer()->Write(0, values.data(), values.size());
    }
  }
  out.SetNumFaces(mesh.triangles.size());
  for (std::size_t i = 0; i < mesh.triangles.size(); ++i) {
    const auto& t = mesh.triangles[i];
    out.SetFace(draco::FaceIndex(static_cast<std::uint32_t>(i)),
                {draco::PointIndex(t[0]), draco::PointIndex(t[1]), draco::PointIndex(t[2])});
  }
}

namespace {

Result<Mesh> fromDraco(const draco::Mesh& in, const std::string& where) {
  const draco::PointAttribute* att = in.GetNamedAttribute(draco::GeometryAttribute::POSITION);
  if (att == nullptr) return Error::corrupt(where, "Draco mesh has no POSITION attribute");
  if (att->num_components() != 3 || att->data_type() != draco::DT_FLOAT32) {
    return Error::corrupt(
        where, "Draco POSITION is not float xyz (" + std::to_string(att->num_components()) +
                   " components of type " + std::to_string(att->data_type()) + ")");
  }
  const std::uint32_t n = in.num_points();
  if (n == 0 || in.num_faces() == 0) {
    return Error::corrupt(where, "Draco mesh has " + std::to_string(n) + " points and " +
                                     std::to_string(in.num_faces()) + " faces");
  }
  Mesh out;
  out.vertices_s.resize(n);
  for (std::uint32_t i = 0; i < n; ++i) {
    const draco::AttributeValueIndex avi = att->mapped_index(draco::PointIndex(i));
    std::array<float, 3> v{};
    // The checked GetValue: it refuses to read past the attribute's buffer.
    if (avi.value() >= att->size() || !att->GetValue<float, 3>(avi, &v)) {
      return Error::corrupt(where,
                            "Draco point " + std::to_string(i) + " maps past the POSITION values");
    }
    out.vertices_s[i] = Eigen::Vector3f(v[0], v[1], v[2]);
    if (!out.vertices_s[i].allFinite()) {
      return Error::corrupt(where,
                            "Draco point " + std::to_string(i) + " has a non-finite coordinate");
    }
  }
  if (const draco::PointAttribute* intensity =
          in.GetNamedAttribute(draco::GeometryAttribute::GENERIC)) {
    if (intensity->num_components() != 1 || (intensity->data_type() != draco::DT_FLOAT32 &&
                                             intensity->data_type() != draco::DT_UINT16)) {
      return Error::corrupt(where,
                            "Draco GENERIC attribute is not one float or uint16 (the intensity)");
    }
    out.intensity.resize(n);
    for (std::uint32_t i = 0; i < n; ++i) {
      const draco::AttributeValueIndex avi = intensity->mapped_index(draco::PointIndex(i));
      // ConvertValue reads either type as float, refusing past the buffer.
      std::array<float, 1> v{};
      if (avi.value() >= intensity->size() || !intensity->ConvertValue<float>(avi, 1, v.data())) {
        return Error::corrupt(where,
                              "Draco point " + std::to_string(i) + " maps past the intensities");
      }
      out.intensity[i] = v[0];
    }
  }
  if (const draco::PointAttribute* colour = in.GetNamedAttribute(draco::GeometryAttribute::COLOR)) {
    if (colour->num_components() != 3 ||
        (colour->data_type() != draco::DT_UINT8 && colour->data_type() != draco::DT_UINT16)) {
      return Error::corrupt(where, "Draco COLOR attribute is not three uint8 or uint16 channels");
    }
    out.colour_bits = colour->data_type() == draco::DT_UINT16 ? 16 : 8;
    out.colour.resize(n);
    for (std::uint32_t i = 0; i < n; ++i) {
      const draco::AttributeValueIndex avi = colour->mapped_index(draco::PointIndex(i));
      // Read as uint16 whichever the type (no normalization between
      // integers), refusing past the buffer.
      if (avi.value() >= colour->size() ||
          !colour->ConvertValue<std::uint16_t>(avi, 3, out.colour[i].data())) {
        return Error::corrupt(where, "Draco point " + std::to_string(i) + " maps past the colours");
      }
    }
  }
  out.triangles.resize(in.num_faces());
  for (std::uint32_t f = 0; f < in.num_faces(); ++f) {
    const draco::Mesh::Face& face = in.face(draco::FaceIndex(f));
    for (int k = 0; k < 3; ++k) {
      const std::uint32_t p = face[k].value();
      if (p >= n) {
        return Error::corrupt(where, "Draco face " + std::to_string(f) + " indexes point " +
                                         std::to_string(p) + " of " + std::to_string(n));
      }
      out.triangles[f][k] = p;
    }
  }
  return out;
}

}  // namespace

// With u = 2^-24 (float's unit roundoff), per coordinate, Draco 1.5.5
// (AttributeQuantizationTransform, Quantizer, Dequantizer) computes
//   encode: d = fl(x - min), v = fl(d * fl(M / R)), q = floor(fl(v + 0.5))
//   decode: y = fl(fl(float(q) * fl(R / M)) + min)
// v is off the exact (x - min) M / R by at most 3u M (three roundings), and
// fl(v + 0.5) by u (M + 1.5), so q is within 0.5 + 4u M + 1.5u quanta; the
// decode's product adds 3u R metres and its sum u (A + R). In metres:
//   |y - x| <= step / 2 + u (A + 9.6 R),
// taken here as step / 2 + u (2 A + 16 R) for margin, times sqrt(3) in 3D.
double quantizationErrorBound(int position_bits, double extent_m, double max_abs_coordinate_m) {
  assert(position_bits >= kMinBits && position_bits <= kMaxBits);
  // M as Draco holds it, a float (exact up to 24 bits).
  const auto max_quantized = static_cast<double>(static_cast<float>((1u << position_bits) - 1));
  const double step = extent_m / max_quantized;
  const double per_coordinate =
      0.5 * step + kFloatUnitRoundoff * (2 * max_abs_coordinate_m + 16 * extent_m);
  return std::sqrt(3.0) * per_coordinate;
}

Result<int> positionBitsFor(double extent_m, double max_quantization_error_m) {
  return positionBitsFor(extent_m, max_quantization_error_m, extent_m);
}

Result<int> positionBitsFor(double extent_m, double max_quantization_error_m,
                            double max_abs_coordinate_m) {
  if (!finitePositive(extent_m) || !finitePositive(max_quantization_error_m) ||
      !std::isfinite(max_abs_coordinate_m) || max_abs_coordinate_m < 0) {
    char detail[192];
    std::snprintf(detail, sizeof detail,
                  "extent_m %g and max_quantization_error_m %g must be finite and positive, "
                  "max_abs_coordinate_m %g "
                  "finite and not negative",
                  extent_m, max_quantization_error_m, max_abs_coordinate_m);
    return Error::invalid("draco.quantization", detail);
  }
  for (int bits = kMinBits; bits <= kMaxBits; ++bits) {
    if (quantizationErrorBound(bits, extent_m, max_abs_coordinate_m) <= max_quantization_error_m)
      return bits;
  }
  char detail[192];
  std::snprintf(
      detail, sizeof detail,
      "%d position bits bound the error by %g m over an extent of %g m, more than the %g m allowed",
      kMaxBits, quantizationErrorBound(kMaxBits, extent_m, max_abs_coordinate_m), extent_m,
      max_quantization_error_m);
  return Error::invalid("draco.quantization", detail);
}

Result<DracoEncoding> encodeDraco(const Mesh& mesh, double max_quantization_error_m) {
  return encodeDraco(mesh, max_quantization_error_m, DracoSpeed{});
}

Result<DracoQuantization> quantizationFor(const Mesh& mesh, double max_quantization_error_m) {
  const QuantizationBox box = quantizationBoxOf(mesh);
  TA_ASSIGN_OR_RETURN(const int bits,
                      positionBitsFor(box.range_m, max_quantization_error_m, box.max_abs_m));
  return DracoQuantization{bits, quantizationErrorBound(bits, box.range_m, box.max_abs_m)};
}

Result<DracoEncoding> encodeDraco(const Mesh& mesh, double max_quantization_error_m,
                                  const DracoSpeed& speed) {
  TA_RETURN_IF_ERROR(validateForDraco(mesh, "draco"));
  TA_ASSIGN_OR_RETURN(const DracoQuantization quantization,
                      quantizationFor(mesh, max_quantization_error_m));
  const int bits = quantization.position_bits;
  DracoEncoding out;
  out.position_bits = bits;
  out.quantization_error_m = quantization.quantization_error_m;
  try {
    draco::Mesh dm;
    fillDraco(mesh, dm);
    draco::Encoder encoder;
    // Edgebreaker explicitly: at speed 10 Draco would pick the sequential coder.
    encoder.SetEncodingMethod(draco::MESH_EDGEBREAKER_ENCODING);
    encoder.SetSpeedOptions(std::clamp(speed.encoding, 0, 10), std::clamp(speed.decoding, 0, 10));
    encoder.SetAttributeQuantization(draco::GeometryAttribute::POSITION, bits);
    draco::EncoderBuffer buffer;
    const draco::Status status = encoder.EncodeMeshToBuffer(dm, &buffer);
    if (!status.ok())
      return Error::internal("draco", std::string("Draco encoding failed: ") + status.error_msg());
    out.bytes.assign(buffer.data(), buffer.size());
  } catch (const std::bad_alloc&) {
    return Error::internal(
        "draco", "out of memory encoding " + std::to_string(mesh.triangleCount()) + " triangles");
  } catch (const std::exception& e) {
    return Error::internal("draco", std::string("Draco threw: ") + e.what());
  }
  return out;
}

Result<Mesh> decodeDraco(std::string_view bytes, const std::string& where) {
  if (bytes.empty()) return Error::corrupt(where, "empty Draco blob");
  try {
    draco::DecoderBuffer buffer;
    buffer.Init(bytes.data(), bytes.size());
    auto type = draco::Decoder::GetEncodedGeometryType(&buffer);
    if (!type.ok())
      return Error::corrupt(where, std::string("not a Draco blob: ") + type.status().error_msg());
    if (type.value() != draco::TRIANGULAR_MESH)
      return Error::corrupt(where, "the Draco blob is not a triangle mesh");
    draco::Decoder decoder;
    auto decoded = decoder.DecodeMeshFromBuffer(&buffer);
    if (!decoded.ok()) {
      return Error::corrupt(where,
                            std::string("Draco decoding failed: ") + decoded.status().error_msg());
    }
    const std::unique_ptr<draco::Mesh>& dm = decoded.value();
    if (dm == nullptr) return Error::corrupt(where, "Draco decoded no mesh");
    return fromDraco(*dm, where);
  } catch (const std::bad_alloc&) {
    // A forged count can make Draco ask for more memory than there is.
    return Error::corrupt(
        where, "Draco ran out of memory decoding " + std::to_string(bytes.size()) + " bytes");
  } catch (const std::exception& e) {
    return Error::corrupt(where, std::string("Draco threw: ") + e.what());
  }
}

Result<VerifiedEncoding> encodeVerified(const Mesh& mesh, double max_quantization_error_m,
                                        const std::vector<Eigen::Vector3f>& reference_s,
                                        double max_error_m) {
  VerifiedEncoding v;
  TA_ASSIGN_OR_RETURN(v.encoding, encodeDraco(mesh, max_quantization_error_m));
  TA_ASSIGN_OR_RETURN(v.decoded, decodeDraco(v.encoding.bytes, "draco"));
  v.measured_error_m = meshing::measureMaxError(reference_s, v.decoded);
  if (!(v.measured_error_m <= max_error_m)) {
    char detail[160];
    std::snprintf(detail, sizeof detail,
                  "the decoded mesh is %.2f mm from a retained point, over the bound of %.2f mm",
                  1e3 * v.measured_error_m, 1e3 * max_error_m);
    return Error::internal("draco", detail);
  }
  return v;
}

std::optional<double> decodedSurfaceError(double proven_m, const Mesh& encoded,
                                          const DracoEncoding& encoding, const Mesh& decoded) {
  if (!(std::isfinite(proven_m) && proven_m > 0)) return std::nullopt;
  if (decoded.triangleCount() != encoded.triangleCount()) return std::nullopt;
  return proven_m + encoding.quantization_error_m;
}

}  // namespace ta::storage
