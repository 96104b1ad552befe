#include "ta/terrain/merge.hpp"

#include <algorithm>
#include <array>
#include <cassert>
#include <cmath>
#include <cstdio>
#include <limits>
#include <map>
#include <memory>
#include <tuple>
#include <utility>

#include "ta/formats/ply.hpp"

namespace ta::terrain {
namespace {

constexpr double kRadToDeg = 180.0 / 3.14159265358979323846;

float slopeDegOf(const Eigen::Vector3d& a, const Eigen::Vector3d& b, const Eigen::Vector3d& c) {
  const Eigen::Vector3d n = (b - a).cross(c - a);
  const double len = n.norm();
  if (!(len > 0)) return 0.0f;  // degenerate: no normal, counted as flat
  return static_cast<float>(std::acos(std::min(1.0, std::abs(n.z()) / len)) * kRadToDeg);
}

void pushFace(MergedMesh& m, const Triangle& t, std::int64_t part, std::int16_t cls, float slope) {
  m.triangles.push_back(t);
  m.face_part.push_back(part);
  m.face_class.push_back(cls);
  m.face_slope_deg.push_back(slope);
}

// A clipping plane of the box in xy: keep points with sign * (p[axis] - at) <= 0.
struct HalfPlane {
  int axis;
  double at;
  double sign;
  double side(const Eigen::Vector3d& p) const { return sign * (p[axis] - at); }
};

// A polygon corner: its position, its intensity and colour (0 without them)
// and, for an original vertex, its index.
struct Corner {
  Eigen::Vector3d p;
  std::uint32_t index;  // kCut for a new vertex
  float intensity = 0;
  Rgb colour = {0, 0, 0};
};
constexpr std::uint32_t kCut = std::numeric_limits<std::uint32_t>::max();

// Where the segment a-b meets the plane, its intensity interpolated. The
// endpoints are put in a fixed order first, so both triangles that share the
// segment compute the very same point and the weld below joins them.
Corner cutPoint(const HalfPlane& h, Corner a, Corner b) {
  const Eigen::Vector3d &p0 = a.p, &q0 = b.p;
  if (std::tie(q0.x(), q0.y(), q0.z()) < std::tie(p0.x(), p0.y(), p0.z())) std::swap(a, b);
  const Eigen::Vector3d &p = a.p, &q = b.p;
  const double t = (h.at - p[h.axis]) / (q[h.axis] - p[h.axis]);
  Eigen::Vector3d r = p + t * (q - p);
  r[h.axis] = h.at;  // exactly on the box edge
  const auto intensity = static_cast<float>(a.intensity + t * (b.intensity - a.intensity));
  Rgb colour;
  for (int k = 0; k < 3; ++k) {
    colour[k] = static_cast<std::uint16_t>(
        std::lround(a.colour[k] + t * (static_cast<double>(b.colour[k]) - a.colour[k])));
  }
  return {r, kCut, intensity, colour};
}

}  // namespace

void appendVertexColour(MergedMesh& out, std::size_t first_vertex, const std::vector<Rgb>& colour,
                        int bits) {
  assert(colour.empty() || colour.size() == out.vertices.size() - first_vertex);
  if (colour.empty()) {
    if (out.vertices.size() > first_vertex) out.colour_missing = true;
    if (!out.vertex_colour.empty()) out.vertex_colour.resize(out.vertices.size(), Rgb{0, 0, 0});
    return;
  }
  if (out.vertex_colour.empty()) {
    out.colour_missing = out.colour_missing || first_vertex > 0;
    out.colour_bits = bits;
  }
  const auto widen = [](Rgb& c) {
    for (auto& v : c) v = static_cast<std::uint16_t>(v * 257u);
  };
  if (bits > out.colour_bits) {
    for (Rgb& c : out.vertex_colour) widen(c);
    out.colour_bits = bits;
  }
  out.vertex_colour.resize(first_vertex, Rgb{0, 0, 0});
  for (Rgb c : colour) {
    if (bits < out.colour_bits) widen(c);
    out.vertex_colour.push_back(c);
  }
}

bool MergedMesh::colourEverywhere() const {
  return !vertex_colour.empty() && vertex_colour.size() == vertices.size() && !colour_missing;
}

void appendPart(MergedMesh& out, const Mesh& mesh_s, const Pose& T_WS, std::int64_t part,
                std::optional<TerrainClass> terrain_class, MeshFrame frame) {
  constexpr std::uint32_t kUnused = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> index(mesh_s.vertices_s.size(), kUnused);
  std::vector<Eigen::Vector3d> w(mesh_s.vertices_s.size());
  for (std::size_t i = 0; i < w.size(); ++i) w[i] = T_WS.apply(mesh_s.vertices_s[i].cast<double>());
  const std::int16_t cls = terrain_class ? static_cast<std::int16_t>(*terrain_class) : kNoClass;
  const std::size_t first_vertex = out.vertices.size();
  for (const auto& t : mesh_s.triangles) {
    Triangle mapped;
    for (int k = 0; k < 3; ++k) {
      assert(t[k] < mesh_s.vertices_s.size());
      if (index[t[k]] == kUnused) {
        index[t[k]] = static_cast<std::uint32_t>(out.vertices.size());
        out.vertices.push_back(frame == MeshFrame::kSite ? w[t[k]]
                                                         : mesh_s.vertices_s[t[k]].cast<double>());
      }
      mapped[k] = index[t[k]];
    }
    pushFace(out, mapped, part, cls, slopeDegOf(w[t[0]], w[t[1]], w[t[2]]));
  }
  // The intensity of the vertices just appended, in the order they were.
  if (mesh_s.hasIntensity() || !out.vertex_intensity.empty()) {
    assert(!mesh_s.hasIntensity() || mesh_s.intensity.size() == mesh_s.vertices_s.size());
    out.vertex_intensity.resize(first_vertex, std::numeric_limits<float>::quiet_NaN());
    out.vertex_intensity.resize(out.vertices.size(), std::numeric_limits<float>::quiet_NaN());
    if (mesh_s.hasIntensity()) {
      for (std::size_t i = 0; i < index.size(); ++i) {
        if (index[i] != kUnused) out.vertex_intensity[index[i]] = mesh_s.intensity[i];
      }
    }
  }
  std::vector<Rgb> colour;
  if (mesh_s.hasColour()) {
    assert(mesh_s.colour.size() == mesh_s.vertices_s.size());
    colour.resize(out.vertices.size() - first_vertex);
    for (std::size_t i = 0; i < index.size(); ++i) {
      if (index[i] != kUnused) colour[index[i] - first_vertex] = mesh_s.colour[i];
    }
  }
  appendVertexColour(out, first_vertex, colour, mesh_s.colour_bits);
}

bool MergedMesh::intensityEverywhere() const {
  return !vertex_intensity.empty() && vertex_intensity.size() == vertices.size() &&
         std::none_of(vertex_intensity.begin(), vertex_intensity.end(),
                      [](float v) { return std::isnan(v); });
}

MergedMesh clipToBox(const MergedMesh& in, double min_x, double min_y, double max_x, double max_y) {
  assert(std::isfinite(min_x) && std::isfinite(min_y) && std::isfinite(max_x) &&
         std::isfinite(max_y));
  assert(min_x <= max_x && min_y <= max_y);
  const std::array<HalfPlane, 4> planes{
      {{0, min_x, -1}, {0, max_x, 1}, {1, min_y, -1}, {1, max_y, 1}}};
  MergedMesh out;
  constexpr std::uint32_t kUnused = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> kept(in.vertices.size(), kUnused);
  // Cut vertices welded by (part, exact position).
  std::map<std::tuple<std::int64_t, double, double, double>, std::uint32_t> welded;
  const bool with_intensity = !in.vertex_intensity.empty();
  const bool with_colour = !in.vertex_colour.empty();
  out.colour_bits = in.colour_bits;
  out.colour_missing = in.colour_missing;
  auto keep = [&](const Corner& c, std::int64_t part) {
    if (c.index != kCut) {
      if (kept[c.index] == kUnused) {
        kept[c.index] = static_cast<std::uint32_t>(out.vertices.size());
        out.vertices.push_back(c.p);
        if (with_intensity) out.vertex_intensity.push_back(c.intensity);
        if (with_colour) out.vertex_colour.push_back(c.colour);
      }
      return kept[c.index];
    }
    const auto [it, inserted] = welded.try_emplace({part, c.p.x(), c.p.y(), c.p.z()},
                                                   static_cast<std::uint32_t>(out.vertices.size()));
    if (inserted) {
      out.vertices.push_back(c.p);
      if (with_intensity) out.vertex_intensity.push_back(c.intensity);
      if (with_colour) out.vertex_colour.push_back(c.colour);
    }
    return it->second;
  };
  std::vector<Corner> poly, next;
  for (std::size_t f = 0; f < in.triangles.size(); ++f) {
    const Triangle& t = in.triangles[f];
    poly.clear();
    for (auto i : t)
      poly.push_back({in.vertices[i], i, with_intensity ? in.vertex_intensity[i] : 0,
                      with_colour ? in.vertex_colour[i] : Rgb{0, 0, 0}});
    for (const auto& h : planes) {
      next.clear();
      for (std::size_t k = 0; k < poly.size(); ++k) {
        const Corner& a = poly[k];
        const Corner& b = poly[(k + 1) % poly.size()];
        const double sa = h.side(a.p), sb = h.side(b.p);
        if (sa <= 0) next.push_back(a);
        if ((sa < 0 && sb > 0) || (sa > 0 && sb < 0)) next.push_back(cutPoint(h, a, b));
      }
      poly.swap(next);
      if (poly.size() < 3) break;
    }
    if (poly.size() < 3) continue;
    std::vector<std::uint32_t> ids;
    ids.reserve(poly.size());
    for (const auto& c : poly) ids.push_back(keep(c, in.face_part[f]));
    for (std::size_t k = 1; k + 1 < ids.size(); ++k) {
      const Triangle piece{ids[0], ids[k], ids[k + 1]};
      if (piece[0] == piece[1] || piece[1] == piece[2] || piece[0] == piece[2]) continue;
      const Eigen::Vector3d& a = out.vertices[piece[0]];
      const Eigen::Vector3d& b = out.vertices[piece[1]];
      const Eigen::Vector3d& c = out.vertices[piece[2]];
      if (!((b - a).cross(c - a).squaredNorm() > 0)) continue;
      pushFace(out, piece, in.face_part[f], in.face_class[f], in.face_slope_deg[f]);
    }
  }
  return out;
}

std::vector<std::int16_t> vertexClass(const MergedMesh& mesh) {
  std::vector<std::int16_t> cls(mesh.vertices.size(), kNoClass);
  for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
    for (auto i : mesh.triangles[f]) cls[i] = mesh.face_class[f];
  }
  return cls;
}

std::vector<float> vertexSlopeDeg(const MergedMesh& mesh) {
  std::vector<double> sum(mesh.vertices.size(), 0), weight(mesh.vertices.size(), 0);
  for (std::size_t f = 0; f < mesh.triangles.size(); ++f) {
    const Triangle& t = mesh.triangles[f];
    const double area = 0.5 * (mesh.vertices[t[1]] - mesh.vertices[t[0]])
                                  .cross(mesh.vertices[t[2]] - mesh.vertices[t[0]])
                                  .norm();
    for (auto i : t) {
      sum[i] += area * mesh.face_slope_deg[f];
      weight[i] += area;
    }
  }
  std::vector<float> out(mesh.vertices.size(), 0.0f);
  for (std::size_t i = 0; i < out.size(); ++i) {
    if (weight[i] > 0) out[i] = static_cast<float>(sum[i] / weight[i]);
  }
  return out;
}

namespace {

// The vertices carry an intensity where the merged submaps had one (NaN in
// those that had none: MergedMesh::vertex_intensity).
bool withIntensity(const MergedMesh& mesh) {
  return mesh.vertex_intensity.size() == mesh.vertices.size() && !mesh.vertex_intensity.empty();
}

std::unique_ptr<formats::PlyWriter> mergedPlyWriter(const MergedMesh& mesh,
                                                    const std::vector<std::string>& comments) {
  using Scalar = formats::PlyWriter::Scalar;
  formats::PlyWriter::Element vertex{
      "vertex",
      mesh.vertices.size(),
      {{"x", Scalar::kDouble}, {"y", Scalar::kDouble}, {"z", Scalar::kDouble}}};
  if (withIntensity(mesh)) vertex.properties.push_back({"intensity", Scalar::kFloat});
  if (mesh.colourEverywhere()) {
    const Scalar channel = mesh.colour_bits > 8 ? Scalar::kUshort : Scalar::kUchar;
    for (const char* name : {"red", "green", "blue"}) vertex.properties.push_back({name, channel});
  }
  return std::make_unique<formats::PlyWriter>(
      formats::PlyEncoding::kBinaryLittleEndian,
      std::vector<formats::PlyWriter::Element>{vertex,
                                               {"face",
                                                mesh.triangles.size(),
                                                {{"submap_id", Scalar::kInt},
                                                 {"terrain_class", Scalar::kUchar},
                                                 {"slope_deg", Scalar::kFloat}},
                                                true}},
      comments);
}

constexpr std::size_t kPlyVertexBytes = 24, kPlyFaceBytes = 22;

std::string objHeader(const std::vector<std::string>& comments) {
  std::string out;
  for (const auto& c : comments) out += "# " + c + "\n";
  return out;
}

std::string drain(MergedMeshWriter writer) {
  constexpr std::size_t kWhole = std::numeric_limits<std::size_t>::max();
  std::string out, piece;
  writer.next(out, kWhole);  // the whole file in one piece
  while (writer.next(piece, kWhole)) out += piece;
  return out;
}

}  // namespace

MergedMeshWriter::MergedMeshWriter(const MergedMesh& mesh, Format format,
                                   const std::vector<std::string>& comments)
    : mesh_(&mesh), format_(format) {
  if (format == Format::kPly) {
    ply_ = mergedPlyWriter(mesh, comments);  // holds the header until the first piece
  } else {
    header_ = objHeader(comments);
  }
}

MergedMeshWriter::MergedMeshWriter(MergedMeshWriter&&) noexcept = default;
MergedMeshWriter::~MergedMeshWriter() = default;

bool MergedMeshWriter::next(std::string& out, std::size_t max_bytes) {
  out.clear();
  const bool header = !header_.empty();
  if (header) out = std::exchange(header_, {});
  const bool rows = format_ == Format::kPly ? nextPly(out, max_bytes) : nextObj(out, max_bytes);
  return header || rows;
}

bool MergedMeshWriter::nextPly(std::string& out, std::size_t max_bytes) {
  const MergedMesh& m = *mesh_;
  const std::size_t nv = m.vertices.size(), nf = m.triangles.size();
  if (vertex_ == nv && face_ == nf && ply_->size() == 0) return false;
  const std::size_t left = (nv - vertex_) * kPlyVertexBytes + (nf - face_) * kPlyFaceBytes;
  const std::size_t room = max_bytes - std::min(max_bytes, ply_->size());
  ply_->reserve(std::min(left, room) + kPlyVertexBytes);  // a piece overshoots by under a row
  const bool intensity = withIntensity(m);
  const bool colour = m.colourEverywhere();
  const auto channel =
      m.colour_bits > 8 ? formats::PlyWriter::Scalar::kUshort : formats::PlyWriter::Scalar::kUchar;
  for (; vertex_ < nv && ply_->size() < max_bytes; ++vertex_) {
    ply_->put(m.vertices[vertex_].x());
    ply_->put(m.vertices[vertex_].y());
    ply_->put(m.vertices[vertex_].z());
    if (intensity) ply_->put(m.vertex_intensity[vertex_]);
    if (colour) ply_->putColour(m.vertex_colour[vertex_], channel);
  }
  for (; vertex_ == nv && face_ < nf && ply_->size() < max_bytes; ++face_) {
    ply_->putTriangle(m.triangles[face_]);
    ply_->put(static_cast<std::int32_t>(m.face_part[face_]));
    ply_->put(static_cast<std::uint8_t>(m.face_class[face_] < 0 ? 255 : m.face_class[face_]));
    ply_->put(m.face_slope_deg[face_]);
  }
  out = ply_->take();
  return true;
}

bool MergedMeshWriter::nextObj(std::string& out, std::size_t max_bytes) {
  const MergedMesh& m = *mesh_;
  const std::size_t nv = m.vertices.size(), nf = m.triangles.size();
  if (vertex_ == nv && face_ == nf) return false;
  char line[160];
  for (; vertex_ < nv && out.size() < max_bytes; ++vertex_) {
    const auto& v = m.vertices[vertex_];
    const int n = std::snprintf(line, sizeof line, "v %.6f %.6f %.6f\n", v.x(), v.y(), v.z());
    out.append(line, static_cast<std::size_t>(n));
  }
  for (; vertex_ == nv && face_ < nf && out.size() < max_bytes; ++face_) {
    if (group_ != m.face_part[face_]) {
      group_ = m.face_part[face_];
      const std::int16_t cls = m.face_class[face_];
      out += "g submap_" + std::to_string(*group_) + "_" +
             (cls < 0 ? "unclassified" : terrainClassName(static_cast<TerrainClass>(cls))) + "\n";
    }
    const Triangle& t = m.triangles[face_];
    const int n = std::snprintf(line, sizeof line, "f %u %u %u\n", t[0] + 1, t[1] + 1, t[2] + 1);
    out.append(line, static_cast<std::size_t>(n));
  }
  return true;
}

std::string writeMergedPly(const MergedMesh& mesh, const std::vector<std::string>& comments) {
  return drain(MergedMeshWriter(mesh, MergedMeshWriter::Format::kPly, comments));
}

std::string writeMergedObj(const MergedMesh& mesh, const std::vector<std::string>& comments) {
  return drain(MergedMeshWriter(mesh, MergedMeshWriter::Format::kObj, comments));
}

}  // namespace ta::terrain
