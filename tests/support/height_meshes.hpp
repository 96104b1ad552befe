#pragma once
// Meshes of known shape for the traversability tests, built directly in W
// (their pose is the identity): a heightfield sampled on a regular lattice,
// each lattice square two triangles, and a flat roof sheet for a tunnel.

#include <cstdint>
#include <functional>

#include "ta/core/mesh.hpp"

namespace ta::height_meshes {

// z = height(x, y) on [x0, x1] x [y0, y1], vertices spacing_m apart.
inline Mesh heightfield(double x0, double y0, double x1, double y1, double spacing_m,
                        const std::function<double(double, double)>& height) {
  Mesh m;
  const int nx = static_cast<int>((x1 - x0) / spacing_m + 0.5) + 1;
  const int ny = static_cast<int>((y1 - y0) / spacing_m + 0.5) + 1;
  for (int j = 0; j < ny; ++j)
    for (int i = 0; i < nx; ++i) {
      const double x = x0 + i * spacing_m, y = y0 + j * spacing_m;
      m.vertices_s.emplace_back(static_cast<float>(x), static_cast<float>(y),
                                static_cast<float>(height(x, y)));
    }
  const auto at = [&](int i, int j) { return static_cast<std::uint32_t>(j * nx + i); };
  for (int j = 0; j + 1 < ny; ++j)
    for (int i = 0; i + 1 < nx; ++i) {
      m.triangles.push_back({at(i, j), at(i + 1, j), at(i + 1, j + 1)});
      m.triangles.push_back({at(i, j), at(i + 1, j + 1), at(i, j + 1)});
    }
  return m;
}

// Appends `sheet`'s triangles and vertices to `into`.
inline void append(Mesh& into, const Mesh& sheet) {
  const auto base = static_cast<std::uint32_t>(into.vertices_s.size());
  into.vertices_s.insert(into.vertices_s.end(), sheet.vertices_s.begin(), sheet.vertices_s.end());
  for (const Triangle& t : sheet.triangles)
    into.triangles.push_back({t[0] + base, t[1] + base, t[2] + base});
}

}  // namespace ta::height_meshes
