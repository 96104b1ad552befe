#include "ta/core/mesh.hpp"

#include <algorithm>
#include <cmath>
#include <limits>

namespace ta {

AngularPoint angularOf(const Eigen::Vector3f& p_s) {
  const double x = p_s.x(), y = p_s.y(), z = p_s.z();
  return {std::atan2(y, x), std::atan2(z, std::hypot(x, y))};
}

std::vector<std::uint32_t> compactVertices(Mesh& mesh) {
  constexpr std::uint32_t kUnused = std::numeric_limits<std::uint32_t>::max();
  // The used vertices keep their input order, so compaction never shuffles a
  // scan's raster order (Draco and PLY outputs stay stable): a used flag and
  // a prefix count number them, in linear time.
  std::vector<std::uint32_t> new_index(mesh.vertices_s.size(), kUnused);
  for (const auto& tri : mesh.triangles)
    new_index[tri[0]] = new_index[tri[1]] = new_index[tri[2]] = 0;
  std::vector<std::uint32_t> old_index;
  old_index.reserve(static_cast<std::size_t>(std::count(new_index.begin(), new_index.end(), 0u)));
  for (std::size_t v = 0; v < new_index.size(); ++v) {
    if (new_index[v] == kUnused) continue;
    new_index[v] = static_cast<std::uint32_t>(old_index.size());
    old_index.push_back(static_cast<std::uint32_t>(v));
  }
  for (auto& tri : mesh.triangles) tri = {new_index[tri[0]], new_index[tri[1]], new_index[tri[2]]};
  std::vector<Eigen::Vector3f> kept(old_index.size());
  for (std::size_t i = 0; i < old_index.size(); ++i) kept[i] = mesh.vertices_s[old_index[i]];
  mesh.vertices_s = std::move(kept);
  // An intensity that does not match the vertices (a caller added vertices
  // without one) is dropped rather than read past.
  if (mesh.intensity.size() != new_index.size()) mesh.intensity.clear();
  if (mesh.hasIntensity()) {
    std::vector<float> intensity(old_index.size());
    for (std::size_t i = 0; i < old_index.size(); ++i) intensity[i] = mesh.intensity[old_index[i]];
    mesh.intensity = std::move(intensity);
  }
  return old_index;
}

}  // namespace ta
