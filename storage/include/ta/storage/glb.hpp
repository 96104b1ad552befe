#pragma once
// Submap meshes as binary glTF 2.0 (GLB), for web viewers and export tools,
// written by Draco's glTF encoder: one scene, one node, one mesh of one
// triangle primitive (POSITION and indices) with one white material, rough
// and not metallic (metallicFactor 0: terrain is no mirror), and
// asset.generator "terrain-atlas VERSION" (ta/core/version.hpp). The one GLB
// writer: `atlas export` and GET /v1/submaps/{id}/mesh reach it through
// export.hpp's encodeExportGlb.
//
// Frames. glTF is y-up; our frames S and W are z-up (pose.hpp). The
// vertices are written as given, in S (float, metres), and the node's
// `matrix` maps them into glTF's frame:
//
//   matrix = Y_from_Z * T,   T = T_WS (options.T_WS) or the identity,
//
//              [ 1  0  0 ]   glTF +X = our +x (east, or forward in S)
//   Y_from_Z = [ 0  0  1 ]   glTF +Y = our +z (up)
//              [ 0 -1  0 ]   glTF +Z = our -y (south, or right in S)
//
// so every glTF viewer shows the terrain upright, and a tool that wants our
// coordinates takes the accessor data (S) and applies T (or undoes
// Y_from_Z on the node matrix). The pose travels in the matrix (doubles in
// the JSON) rather than in the float vertices, so a site-frame mesh far
// from W's origin keeps the vertices' precision (floats at 4 km are 0.5 mm
// apart).
//
// Compression. With options.draco the primitive carries
// KHR_draco_mesh_compression (in extensionsUsed and extensionsRequired):
// one bufferView holds a Draco edgebreaker blob of the positions and
// triangles, quantized with the fewest position bits whose bound (the
// bound of draco_codec.hpp, float rounding included) is at most
// options.max_quantization_error_m; the accessors carry only counts (and
// POSITION min/max, as glTF requires). Draco may renumber vertices and split
// non-manifold ones, so the accessor counts are those of the decoded mesh.
// Without it, plain accessors: float32 VEC3 positions and uint16 or uint32
// indices, exact.
//
// Extra attributes. options.attributes adds per-vertex float32 SCALAR
// attributes under application-specific names (glTF requires a leading
// underscore: "_CLASS", "_SLOPE_DEG"); with Draco they are compressed
// losslessly (no quantization), so a decoder gets the floats back exactly.
//
// Colour. A mesh with a colour (Mesh::colour) carries COLOR_0: 8-bit colour
// as normalized unsigned byte RGBA, opaque (three bytes would break glTF's
// 4-byte alignment of vertex attributes); 16-bit colour as float RGB, each
// channel / 65535 (Debian's Draco 1.5.5 glTF encoder writes no unsigned
// short colour; round(v * 65535) is the channel again); with Draco, exact
// either way.

#include <optional>
#include <string>
#include <vector>

#include "ta/core/mesh.hpp"
#include "ta/core/pose.hpp"
#include "ta/core/result.hpp"

namespace ta::storage {

// One float per vertex of the mesh, under `name` ("_" then A-Z, 0-9, _).
struct GlbVertexAttribute {
  std::string name;
  std::vector<float> values;
};

struct GlbOptions {
  bool draco = true;                           // KHR_draco_mesh_compression, else plain accessors
  double max_quantization_error_m = 0.001;     // Draco only: how far quantization may move a vertex
  std::optional<Pose> T_WS;                    // place the mesh in W through the node matrix
  std::vector<GlbVertexAttribute> attributes;  // extra per-vertex attributes (above)
};

struct GlbEncoding {
  std::string bytes;                // the .glb file
  int position_bits = 0;            // Draco's position quantization; 0 without Draco
  double quantization_error_m = 0;  // its proven bound (metres, in S); 0 without Draco
};

// Encodes `mesh` (vertices in S or any z-up frame, metres) as GLB (above).
// Unused vertices are kept in the plain form and dropped by Draco.
// Errors: kInvalid at "glb" for a mesh Draco cannot take (no vertices or
// triangles, an index out of range or repeated within its triangle, a
// non-finite coordinate, more than 2^31 corners), at "glb.T_WS.*" for a
// bad pose, at "glb.attributes" for a name without its underscore or a
// value count other than the vertex count, at "draco.quantization" for a
// budget 22 bits cannot meet;
// kInternal ("glb") when Draco fails.
Result<GlbEncoding> encodeGlb(const Mesh& mesh, const GlbOptions& options);

}  // namespace ta::storage
