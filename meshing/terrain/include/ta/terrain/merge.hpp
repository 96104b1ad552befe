#pragma once
// One mesh made of several submap meshes, for export: vertices as doubles
// (in W, metres, for a region; in S for a single submap exported in its
// sensor frame), triangles, and per-triangle attributes: the part (submap)
// it came from, that part's terrain class, and its slope in W.
//
// Slope follows statistics.hpp: the angle between the triangle's unit
// normal in W and +z, folded into [0, 90] degrees (acos |n_z|). It is always
// taken in W, whatever frame the vertices are in, because slope means
// "against gravity".
//
// Parts are not welded to each other: each keeps its own vertices, so a
// vertex belongs to exactly one part (and so has one class).

#include <Eigen/Core>
#include <cstdint>
#include <memory>
#include <optional>
#include <string>
#include <vector>

#include "ta/core/mesh.hpp"
#include "ta/core/pose.hpp"
#include "ta/core/scan.hpp"

namespace ta::formats {
class PlyWriter;
}

namespace ta::terrain {

inline constexpr std::int16_t kNoClass = -1;  // face_class of an unclassified part

struct MergedMesh {
  std::vector<Eigen::Vector3d> vertices;  // metres, in the frame appendPart placed them in
  std::vector<Triangle> triangles;        // indices into vertices
  std::vector<std::int64_t> face_part;    // per triangle: the part id given to appendPart
  std::vector<std::int16_t> face_class;   // per triangle: TerrainClass value, or kNoClass
  std::vector<float> face_slope_deg;      // per triangle: slope in W, [0, 90]
  // Per vertex, the scan's intensity (Mesh::intensity): empty while no part
  // had one, else one a vertex, NaN at the vertices of parts that had none.
  std::vector<float> vertex_intensity;
  // Per vertex, the scan's colour (Mesh::colour) at colour_bits: empty while
  // no part had one, else one a vertex, black at the vertices of parts that
  // had none (colour_missing then says so). Parts of both depths merge at 16
  // bits, an 8-bit channel widened by 257 (255 is 65535).
  std::vector<Rgb> vertex_colour;
  int colour_bits = 0;
  bool colour_missing = false;  // some part had no colour

  std::size_t vertexCount() const { return vertices.size(); }
  // Whether every vertex has an intensity (some part had one, every part did).
  bool intensityEverywhere() const;
  // Whether every vertex has a colour (some part had one, every part did).
  bool colourEverywhere() const;
  std::size_t triangleCount() const { return triangles.size(); }
};

// Gives the vertices [first_vertex, vertices.size()) of `out` their colour,
// `colour` (one per such vertex, `bits` deep), or none when `colour` is
// empty (MergedMesh::vertex_colour's rules). Precondition: colour is empty or
// has one per such vertex (asserted).
void appendVertexColour(MergedMesh& out, std::size_t first_vertex, const std::vector<Rgb>& colour,
                        int bits);

// Where appendPart puts a part's vertices.
enum class MeshFrame { kSite, kSensor };

// Appends `mesh_s` (vertices in its sensor frame S) as part `part`: its
// vertices mapped to W by T_WS (kSite) or kept in S (kSensor), its triangles
// with `terrain_class` (kNoClass when absent) and their slope in W. Vertices
// no triangle uses are dropped. Precondition: every index of mesh_s is in
// range (asserted), T_WS is a valid pose.
void appendPart(MergedMesh& out, const Mesh& mesh_s, const Pose& T_WS, std::int64_t part,
                std::optional<TerrainClass> terrain_class, MeshFrame frame = MeshFrame::kSite);

// The part of `in` (vertices in W) inside the vertical prism over the box
// [min_x, max_x] x [min_y, max_y]: triangles wholly inside are kept as they
// are, those wholly outside dropped, and those crossing an edge of the box
// cut along it (Sutherland-Hodgman in xy, new vertices interpolated in 3D
// along the cut edges, so they lie on the original surface; each piece is a
// convex polygon fanned into triangles that keep their parent's
// attributes; a cut vertex's intensity and colour are interpolated along its edge). Cut vertices
// are shared by the neighbouring triangles of the same part (the cut of a shared edge is computed
// identically on both sides), so clipping opens no cracks. Pieces of no area are dropped.
// Precondition: min_x <= max_x, min_y <= max_y, all finite (asserted).
MergedMesh clipToBox(const MergedMesh& in, double min_x, double min_y, double max_x, double max_y);

// Per-vertex attributes for formats that have no per-face ones (glTF):
// the class of the vertex's part (exact: parts share no vertices), and the
// area-weighted mean slope of the triangles around the vertex (0 for a
// vertex no triangle uses).
std::vector<std::int16_t> vertexClass(const MergedMesh& mesh);
std::vector<float> vertexSlopeDeg(const MergedMesh& mesh);

// Binary little-endian PLY: double x, y, z per vertex (and float intensity
// when a part had one, NaN where a part had none; red, green, blue as uchar
// or ushort at colour_bits when every part had a colour); per face the
// `vertex_indices` list (uchar count, uint index), `int submap_id` (the
// part), `uchar terrain_class` (0 flat, 1 hill, 2 obstacles, 255
// unclassified) and `float slope_deg`. `comments` become "comment" lines.
std::string writeMergedPly(const MergedMesh& mesh, const std::vector<std::string>& comments = {});

// Wavefront OBJ text: "v x y z" (micrometre decimals), then per part a group
// "g submap_<id>_<class>" and its faces "f a b c" (1-based). OBJ has no
// per-face values, so slope is not written; the class is in the group name.
std::string writeMergedObj(const MergedMesh& mesh, const std::vector<std::string>& comments = {});

// The file of writeMergedPly or writeMergedObj in pieces, for an answer sent
// while it is written (GET /v1/region/mesh streams it): the pieces joined
// are that file's bytes exactly, and no piece holds more than about
// `max_bytes`, so the file is never whole in memory. It reads `mesh` as it
// goes: the mesh must outlive the writer, unchanged.
class MergedMeshWriter {
 public:
  enum class Format { kPly, kObj };
  MergedMeshWriter(const MergedMesh& mesh, Format format,
                   const std::vector<std::string>& comments = {});
  MergedMeshWriter(MergedMeshWriter&&) noexcept;
  ~MergedMeshWriter();

  // Replaces `out` with the next piece: the header first, then whole rows
  // until `out` holds at least `max_bytes` or the file ends (so a piece is
  // at most max_bytes plus one row). False, with `out` empty, once the file
  // is complete.
  bool next(std::string& out, std::size_t max_bytes);

 private:
  bool nextPly(std::string& out, std::size_t max_bytes);
  bool nextObj(std::string& out, std::size_t max_bytes);

  const MergedMesh* mesh_;
  Format format_;
  std::unique_ptr<formats::PlyWriter> ply_;  // PLY: the one PLY writer, a piece at a time
  std::string header_;      // OBJ: the comments, not yet given out (empty once they have been)
  std::size_t vertex_ = 0;  // the next vertex row
  std::size_t face_ = 0;    // the next face row
  std::optional<std::int64_t> group_;  // OBJ: the part of the last "g" line
};

}  // namespace ta::terrain
