#pragma once
// The Draco codec of submap meshes (DESIGN.md: "statistics, classification,
// Draco encoding"). Private to storage: Draco's own types stay in
// draco_codec.cpp, callers see ta::Mesh and bytes.
//
// Quantization. Draco stores each POSITION coordinate as an integer on a grid
// over the mesh's bounding cube: with R the largest side of the bounding box
// (computed in float, 1 if all vertices coincide), b the quantization bits and
// M = 2^b - 1, a coordinate x becomes round((x - min) * M / R) and decodes to
// q * R / M + min. Each coordinate moves by at most step / 2, step = R / M, so
// a vertex moves by at most sqrt(3) / 2 * step (Euclidean). Draco does that
// arithmetic in float; the bound used here adds that rounding, per coordinate
// 2^-24 * (2 * A + 16 * R) with A the largest |coordinate|, 1.6 to 2 times
// what an error analysis of Draco 1.5.5's quantizer gives (draco_codec.cpp). The
// rounding term is what keeps very fine budgets from being met: at R = 50 m
// it alone is about 0.09 mm (A = R).
//
// Bits go up to 22, not Draco's 30: Draco's encoder spends O(2^bits) time and
// memory (a frequency table as long as the largest quantized value), and past
// 22 bits the float rounding dominates the bound anyway (draco_codec.cpp).

#include <Eigen/Core>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "ta/core/mesh.hpp"
#include "ta/core/result.hpp"

namespace ta::storage {

struct DracoEncoding {
  std::string bytes;                // the Draco blob
  int position_bits = 0;            // quantization bits chosen for POSITION
  double quantization_error_m = 0;  // proven upper bound of the Euclidean distance a vertex moves
};

// Draco's speed settings, 0 (smallest, slowest) to 10 (fastest). The larger
// of the two picks the methods: the connectivity coder (valence below 5,
// standard edgebreaker from 5), the position predictor (constrained
// multi-parallelogram at 0-1, parallelogram at 2-7, difference from 8) and
// the entropy coders' effort.
//
// encodeDraco uses 4, the fastest setting with valence coding. Measured with
// bench/draco_bench on simulator scans meshed at 0.9 / 1.5 cm, 1 mm budget:
// against Draco's default 5 it is 5 % (31k points) to 8 % (500k) smaller for
// 10-30 % more codec time (500k: 1.22 vs 1.32 bytes/triangle, 34 vs 30 ms
// encode, 8.8 vs 7.0 ms decode for 100k triangles); speeds 0-1 save another
// 2-5 % at twice the time, speeds 8-10 cost 10-15 % more bytes and save little
// time. Submaps are encoded once and kept and shipped for good, so bytes win
// over milliseconds down to that knee.
struct DracoSpeed {
  int encoding = 4;
  int decoding = 4;
};

// The quantization error bound above, in metres, for `position_bits` in
// [1, 22] over a mesh whose largest bounding-box side is extent_m and whose
// coordinates are at most max_abs_coordinate_m in magnitude.
double quantizationErrorBound(int position_bits, double extent_m, double max_abs_coordinate_m);

// The fewest position bits in [1, 22] whose quantization error bound is at
// most max_quantization_error_m for a mesh whose largest bounding-box side is
// extent_m. The two-argument form counts the float rounding of decoded
// coordinates as for coordinates up to extent_m in magnitude (a mesh within
// extent_m of its origin, as a scan is of its sensor); pass the largest
// |coordinate| when it may be larger. kInvalid ("draco.quantization") when
// 22 bits do not suffice or an input is not finite and positive
// (max_abs_coordinate_m may be 0).
Result<int> positionBitsFor(double extent_m, double max_quantization_error_m);
Result<int> positionBitsFor(double extent_m, double max_quantization_error_m,
                            double max_abs_coordinate_m);

// The position bits and error bound encodeDraco picks for this mesh and
// budget (over the mesh's own bounding box). Precondition: the mesh has a
// vertex. Errors as positionBitsFor.
struct DracoQuantization {
  int position_bits = 0;
  double quantization_error_m = 0;
};
Result<DracoQuantization> quantizationFor(const Mesh& mesh, double max_quantization_error_m);

// What encodeDraco refuses before Draco sees the mesh, kInvalid at `where`:
// no vertices or triangles, a triangle index out of range or repeated within
// its triangle (Draco would drop that face silently), a non-finite
// coordinate, a mesh too large for Draco's 32-bit corner indices.
Status validateForDraco(const Mesh& mesh, const std::string& where);

// Encodes a mesh (float positions in S, triangles) with Draco's edgebreaker
// mesh compression and the fewest position bits whose bound is at most
// max_quantization_error_m over this mesh's own bounding box; the bound is
// returned as quantization_error_m. Deterministic: the same mesh and budget
// give the same bytes. POSITION is stored, and the intensity when the mesh
// has one (a GENERIC attribute, exact floats; decodeDraco gives it back in
// Mesh::intensity), and the colour when it has one (COLOR, three uint8 or
// uint16 channels at Mesh::colour_bits, exact; back in Mesh::colour); a mesh
// without them encodes to the bytes it always did. Vertices no triangle uses
// are not kept, and the decoder may renumber vertices (differently with
// attributes) and split non-manifold ones.
// Errors, where = "draco": kInvalid for no vertices or triangles, a triangle
// index out of range or repeated within its triangle, intensities or colours
// that do not match the vertices (or a depth other than 8 or 16), a non-finite
// coordinate or a mesh too large for Draco's 32-bit corner indices;
// kInternal when Draco itself fails. A budget 22 bits cannot meet (or not
// finite and positive) is kInvalid at "draco.quantization".
Result<DracoEncoding> encodeDraco(const Mesh& mesh, double max_quantization_error_m);
Result<DracoEncoding> encodeDraco(const Mesh& mesh, double max_quantization_error_m,
                                  const DracoSpeed& speed);

// Decodes a blob encodeDraco wrote into a mesh whose every triangle index is
// in range and whose every coordinate is finite. Any failure — not Draco,
// not a triangle mesh, no float xyz POSITION attribute, no triangles, bad
// sizes or indices, Draco running out of memory on a forged size — is
// kCorrupt with `where` as given (e.g. "submap 17"). Safe on any bytes.
Result<Mesh> decodeDraco(std::string_view bytes, const std::string& where);

// A mesh encoded for the atlas, with what a reader will get back and how far
// that is from the points it must stay near.
struct VerifiedEncoding {
  DracoEncoding encoding;
  Mesh decoded;                 // decodeDraco(encoding.bytes)
  double measured_error_m = 0;  // exact: largest distance of a reference point to `decoded`
};

// The encode-decode-measure step every stored mesh goes through (ingest's
// storeSubmap, compaction from the raw scan): encodes `mesh` (S) with at most
// max_quantization_error_m of quantization, decodes the bytes, and measures
// exactly (measureMaxError, ta/meshing/decimate.hpp) the largest distance from
// each of reference_s (the retained points, S) to the decoded mesh, so the
// bound is checked on the very bytes stored. Errors: encodeDraco's and
// decodeDraco's (where "draco"); kInternal at "draco" when the measured error
// is over max_error_m (nothing a retry would change).
Result<VerifiedEncoding> encodeVerified(const Mesh& mesh, double max_quantization_error_m,
                                        const std::vector<Eigen::Vector3f>& reference_s,
                                        double max_error_m);

// Direction (b) of the bound (DESIGN.md, "Decimation semantics") on the
// decoded mesh, from the one proven before encoding: proven_m (the distance
// from any point of the encoded surface to the reference surface is at most
// this) plus encoding.quantization_error_m. Why the sum holds: the decoder
// gives each triangle back with every vertex moved by at most
// quantization_error_m (Euclidean: sqrt(3) times half a quantization step per
// coordinate, plus Draco's float rounding; quantizationErrorBound above); a
// point sum w_i (v_i + d_i) of a decoded triangle (w_i >= 0, sum 1) is
// |sum w_i d_i| <= max |d_i| from the point sum w_i v_i of the encoded one
// with the same weights, and the triangle inequality adds the two. So it
// needs the decoded triangles to be the encoded ones, one for one: a decoded
// mesh with another triangle count gives nothing, as does a proven_m that is
// not finite and positive (the proof did not run: meshScan leaves 0 without
// MeshingParams::prove_surface, and every proof it runs adds a rounding
// margin, so a real one is never 0).
std::optional<double> decodedSurfaceError(double proven_m, const Mesh& encoded,
                                          const DracoEncoding& encoding, const Mesh& decoded);

}  // namespace ta::storage
