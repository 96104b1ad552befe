#include "ta/core/mesh.hpp"

#include <algorithm>
#include <cmath>
#include <cstring>
#include <limits>
#include <unordered_map>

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
  // An intensity or colour that does not match the vertices (a caller added vertices
  // without one) is dropped rather than read past.
  if (mesh.intensity.size() != new_index.size()) mesh.intensity.clear();
  if (mesh.hasIntensity()) {
    std::vector<float> intensity(old_index.size());
    for (std::size_t i = 0; i < old_index.size(); ++i) intensity[i] = mesh.intensity[old_index[i]];
    mesh.intensity = std::move(intensity);
  }
  if (mesh.colour.size() != new_index.size()) mesh.colour.clear();
  if (mesh.hasColour()) {
    std::vector<Rgb> colour(old_index.size());
    for (std::size_t i = 0; i < old_index.size(); ++i) colour[i] = mesh.colour[old_index[i]];
    mesh.colour = std::move(colour);
  } else {
    mesh.colour_bits = 0;
  }
  return old_index;
}

void carryVertexAttributes(const Mesh& source, Mesh& mesh) {
  const bool intensity = source.hasIntensity() && source.intensity.size() == source.vertexCount();
  const bool colour = source.hasColour() && source.colour.size() == source.vertexCount();
  if (!intensity && !colour) return;
  std::unordered_map<std::uint64_t, std::vector<std::uint32_t>> at;
  const auto key = [](const Eigen::Vector3f& p) {
    std::uint32_t b[3];
    std::memcpy(b, p.data(), sizeof b);
    return (std::uint64_t{b[0]} * 0x9E3779B97F4A7C15ull) ^ (std::uint64_t{b[1]} << 21) ^
           (std::uint64_t{b[2]} * 0xC2B2AE3D27D4EB4Full);
  };
  at.reserve(source.vertices_s.size());
  for (std::uint32_t v = 0; v < source.vertices_s.size(); ++v)
    at[key(source.vertices_s[v])].push_back(v);
  if (intensity) mesh.intensity.assign(mesh.vertices_s.size(), 0.0f);
  if (colour) {
    mesh.colour.assign(mesh.vertices_s.size(), Rgb{0, 0, 0});
    mesh.colour_bits = source.colour_bits;
  }
  for (std::size_t i = 0; i < mesh.vertices_s.size(); ++i) {
    const auto found = at.find(key(mesh.vertices_s[i]));
    if (found == at.end()) continue;
    for (const std::uint32_t v : found->second) {
      if (source.vertices_s[v] == mesh.vertices_s[i]) {
        if (intensity) mesh.intensity[i] = source.intensity[v];
        if (colour) mesh.colour[i] = source.colour[v];
        break;
      }
    }
  }
}

}  // namespace ta
