#include "ta/terrain/merge.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <map>

namespace {

// A w x h grid of unit squares (two triangles each) at z = slope * x, in S,
// placed in W by a pure translation.
ta::Mesh grid(int w, int h, double slope) {
  ta::Mesh m;
  for (int y = 0; y <= h; ++y) {
    for (int x = 0; x <= w; ++x) m.vertices_s.emplace_back(x, y, static_cast<float>(slope * x));
  }
  auto at = [&](int x, int y) { return static_cast<std::uint32_t>(y * (w + 1) + x); };
  for (int y = 0; y < h; ++y) {
    for (int x = 0; x < w; ++x) {
      m.triangles.push_back({at(x, y), at(x + 1, y), at(x + 1, y + 1)});
      m.triangles.push_back({at(x, y), at(x + 1, y + 1), at(x, y + 1)});
    }
  }
  return m;
}

double projectedArea(const ta::terrain::MergedMesh& m) {
  double a = 0;
  for (const auto& t : m.triangles) {
    const auto& p = m.vertices[t[0]];
    const auto& q = m.vertices[t[1]];
    const auto& r = m.vertices[t[2]];
    a += 0.5 * std::abs((q - p).x() * (r - p).y() - (r - p).x() * (q - p).y());
  }
  return a;
}

// Edges used by exactly one triangle.
std::size_t boundaryEdges(const ta::terrain::MergedMesh& m) {
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> uses;
  for (const auto& t : m.triangles) {
    for (int k = 0; k < 3; ++k) {
      auto a = t[k], b = t[(k + 1) % 3];
      if (a > b) std::swap(a, b);
      ++uses[{a, b}];
    }
  }
  std::size_t n = 0;
  for (const auto& [e, c] : uses) n += c == 1;
  return n;
}

}  // namespace

TEST_CASE("appendPart maps a part into W with its class and the slope of each triangle") {
  ta::terrain::MergedMesh m;
  ta::Pose T;
  T.translation_m = {100, 200, 3};
  ta::terrain::appendPart(m, grid(2, 1, 1.0), T, 7, ta::TerrainClass::kHill);
  REQUIRE(m.triangleCount() == 4);
  REQUIRE(m.vertexCount() == 6);
  CHECK(m.vertices[0].x() == 100);
  CHECK(m.vertices[0].y() == 200);
  for (std::size_t f = 0; f < m.triangleCount(); ++f) {
    CHECK(m.face_part[f] == 7);
    CHECK(m.face_class[f] == 1);
    CHECK(m.face_slope_deg[f] == Approx(45.0).margin(1e-4));
  }
  for (auto c : ta::terrain::vertexClass(m)) CHECK(c == 1);
  for (auto s : ta::terrain::vertexSlopeDeg(m)) CHECK(s == Approx(45.0).margin(1e-4));
  ta::terrain::MergedMesh s;
  ta::terrain::appendPart(s, grid(2, 1, 1.0), T, 7, std::nullopt, ta::terrain::MeshFrame::kSensor);
  CHECK(s.vertices[0].x() == 0);
  CHECK(s.face_class[0] == ta::terrain::kNoClass);
  CHECK(s.face_slope_deg[0] == Approx(45.0).margin(1e-4));
}

TEST_CASE("clipToBox keeps exactly the area inside the box and opens no cracks") {
  ta::terrain::MergedMesh m;
  ta::terrain::appendPart(m, grid(10, 10, 0.2), ta::Pose::identity(), 1, ta::TerrainClass::kFlat);
  const auto c = ta::terrain::clipToBox(m, 2.3, 3.7, 6.1, 8.45);
  CHECK(projectedArea(c) == Approx((6.1 - 2.3) * (8.45 - 3.7)).epsilon(1e-12));
  for (const auto& v : c.vertices) {
    CHECK(v.x() >= 2.3);
    CHECK(v.x() <= 6.1);
    CHECK(v.y() >= 3.7);
    CHECK(v.y() <= 8.45);
    CHECK(v.z() == Approx(0.2 * v.x()).margin(1e-12));  // cut vertices lie on the surface
  }
  // Welded cuts: the clipped patch is one piece whose boundary is the box's
  // outline only. Along a 3.8 x 4.75 box crossing a unit grid, each box side
  // is split at every grid line and diagonal it crosses, so count instead
  // that no interior edge is a boundary: total boundary length = perimeter.
  double boundary_length = 0;
  std::map<std::pair<std::uint32_t, std::uint32_t>, int> uses;
  for (const auto& t : c.triangles) {
    for (int k = 0; k < 3; ++k) {
      auto a = t[k], b = t[(k + 1) % 3];
      if (a > b) std::swap(a, b);
      ++uses[{a, b}];
    }
  }
  for (const auto& [e, n] : uses) {
    if (n == 1) boundary_length += (c.vertices[e.first] - c.vertices[e.second]).head<2>().norm();
  }
  CHECK(boundary_length == Approx(2 * (3.8 + 4.75)).epsilon(1e-12));
  CHECK(boundaryEdges(c) > 4);
  const double slope_deg = std::atan(0.2) * 180 / 3.14159265358979323846;
  for (std::size_t f = 0; f < c.triangleCount(); ++f)
    CHECK(c.face_slope_deg[f] == Approx(slope_deg).margin(1e-4));

  CHECK(ta::terrain::clipToBox(m, 20, 20, 30, 30).triangleCount() == 0);
  const auto whole = ta::terrain::clipToBox(m, -1, -1, 11, 11);
  CHECK(whole.triangleCount() == m.triangleCount());
  CHECK(whole.vertexCount() == m.vertexCount());
}

TEST_CASE(
    "writeMergedPly and writeMergedObj write the counts, attributes and groups they promise") {
  ta::terrain::MergedMesh m;
  ta::terrain::appendPart(m, grid(1, 1, 0), ta::Pose::identity(), 3, std::nullopt);
  ta::terrain::appendPart(m, grid(1, 1, 0), ta::Pose::identity(), 4, ta::TerrainClass::kObstacles);
  const std::string ply = ta::terrain::writeMergedPly(m, {"hello"});
  CHECK(ply.find("comment hello\nelement vertex 8\n") != std::string::npos);
  CHECK(ply.find("element face 4\n") != std::string::npos);
  const auto body = ply.find("end_header\n") + 11;
  CHECK(ply.size() == body + 8 * 24 + 4 * 22);
  const std::string obj = ta::terrain::writeMergedObj(m);
  CHECK(obj.find("g submap_3_unclassified\nf 1 2 3\n") != std::string::npos);
  CHECK(obj.find("g submap_4_obstacles\nf 5 6 7\n") != std::string::npos);
}

TEST_CASE("MergedMeshWriter's pieces, however small, join to the whole PLY and OBJ files") {
  using Writer = ta::terrain::MergedMeshWriter;
  ta::terrain::MergedMesh m;
  ta::terrain::appendPart(m, grid(7, 5, 0.3), ta::Pose::identity(), 3, std::nullopt);
  ta::terrain::appendPart(m, grid(4, 9, 0.1), ta::Pose::identity(), 9, ta::TerrainClass::kHill);
  const std::vector<std::string> comments = {"region 0,0,10,10", "2 submaps"};
  for (const auto format : {Writer::Format::kPly, Writer::Format::kObj}) {
    const std::string whole = format == Writer::Format::kPly
                                  ? ta::terrain::writeMergedPly(m, comments)
                                  : ta::terrain::writeMergedObj(m, comments);
    for (const std::size_t max_bytes : {std::size_t{1}, std::size_t{23}, std::size_t{500}}) {
      INFO((format == Writer::Format::kPly ? "ply" : "obj") << " in pieces of " << max_bytes);
      Writer writer(m, format, comments);
      std::string joined, piece;
      std::size_t pieces = 0, largest = 0;
      while (writer.next(piece, max_bytes)) {
        REQUIRE_FALSE(piece.empty());
        joined += piece;
        largest = std::max(largest, piece.size());
        ++pieces;
      }
      CHECK(piece.empty());
      CHECK(joined == whole);
      CHECK(pieces > 1);
      // The header comes whole in the first piece; the others hold at most
      // max_bytes plus one row (a vertex or face, an OBJ group line beside).
      if (pieces > 1 && max_bytes == 500) CHECK(largest < 500 + 80);
      CHECK_FALSE(writer.next(piece, max_bytes));  // done stays done
    }
  }
}
