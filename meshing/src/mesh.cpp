#include "ta/meshing/mesh.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

#include "little_endian.hpp"

namespace ta {

AngularPoint angularOf(const Eigen::Vector3f& p_s) {
  const double x = p_s.x(), y = p_s.y(), z = p_s.z();
  return {std::atan2(y, x), std::atan2(z, std::hypot(x, y))};
}

std::vector<std::uint32_t> compactVertices(Mesh& mesh) {
  constexpr std::uint32_t kUnused = std::numeric_limits<std::uint32_t>::max();
  std::vector<std::uint32_t> new_index(mesh.vertices_s.size(), kUnused);
  std::vector<std::uint32_t> old_index;
  old_index.reserve(mesh.vertices_s.size());
  for (auto& tri : mesh.triangles) {
    for (auto& v : tri) {
      if (new_index[v] == kUnused) {
        new_index[v] = static_cast<std::uint32_t>(old_index.size());
        old_index.push_back(v);
      }
      v = new_index[v];
    }
  }
  // Keep the vertices in their input order, so compaction never shuffles a
  // scan's raster order (Draco and PLY outputs stay stable).
  std::vector<std::uint32_t> order(old_index);
  std::sort(order.begin(), order.end());
  std::vector<std::uint32_t> rank(mesh.vertices_s.size(), kUnused);
  for (std::size_t i = 0; i < order.size(); ++i) rank[order[i]] = static_cast<std::uint32_t>(i);
  for (auto& tri : mesh.triangles) {
    for (auto& v : tri) v = rank[old_index[v]];
  }
  std::vector<Eigen::Vector3f> kept(order.size());
  for (std::size_t i = 0; i < order.size(); ++i) kept[i] = mesh.vertices_s[order[i]];
  mesh.vertices_s = std::move(kept);
  return order;
}

std::string writeMeshPly(const Mesh& mesh) {
  std::string out = "ply\nformat binary_little_endian 1.0\nelement vertex " +
                    std::to_string(mesh.vertices_s.size()) +
                    "\nproperty float x\nproperty float y\nproperty float z\nelement face " +
                    std::to_string(mesh.triangles.size()) + "\nproperty list uchar uint vertex_indices\nend_header\n";
  out.reserve(out.size() + mesh.vertices_s.size() * 12 + mesh.triangles.size() * 13);
  for (const auto& v : mesh.vertices_s) {
    appendLe(out, v.x());
    appendLe(out, v.y());
    appendLe(out, v.z());
  }
  for (const auto& tri : mesh.triangles) {
    out.push_back(static_cast<char>(3));
    for (const auto v : tri) appendLe(out, v);
  }
  return out;
}

}  // namespace ta
