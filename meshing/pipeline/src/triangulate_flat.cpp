// The mesh's vertices and the flat-triangle filter (triangulate_steps.hpp):
// triangles that, seen from the sensor, cover no solid angle are left out.

#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <vector>

#include "parallel_chunks.hpp"
#include "triangulate_steps.hpp"

namespace ta::meshing::detail {
namespace {

// det of a triangle's unit directions below which it is taken as flat as
// seen from the sensor (1e-12 sr, far below any real raster cell and far
// above the rounding of the determinant).
constexpr double kMinSolidAngle = 1e-12;

}  // namespace

void gatherVertices(const std::vector<Eigen::Vector3f>& points_s,
                    const std::vector<std::uint32_t>& source, unsigned threads,
                    std::vector<Eigen::Vector3f>& vertices_s, std::vector<double>& norm2) {
  const std::size_t n = source.size();
  vertices_s.resize(n);
  norm2.resize(n);
  const std::size_t ranges = std::min<std::size_t>(threads, n / 65536 + 1);
  forEachIndex(ranges, threads, [&](std::size_t r) {
    for (std::size_t k = n * r / ranges, end = n * (r + 1) / ranges; k < end; ++k) {
      const Eigen::Vector3f& p = points_s[source[k]];
      vertices_s[k] = p;
      // As the test computed it per corner: a Vector3d, then its norm.
      const Eigen::Vector3d d = p.cast<double>();
      norm2[k] = d.squaredNorm();
    }
  });
}

void dropFlatTriangles(const std::vector<Eigen::Vector3f>& vertices_s,
                       const std::vector<double>& norm2, std::vector<Triangle>& triangles) {
  std::size_t kept = 0;
  for (const Triangle& t : triangles) {
    const Eigen::Vector3d a = vertices_s[t[0]].cast<double>();
    const Eigen::Vector3d b = vertices_s[t[1]].cast<double>();
    const Eigen::Vector3d c = vertices_s[t[2]].cast<double>();
    const double det = a.dot(b.cross(c));
    const double scale = std::sqrt(norm2[t[0]] * norm2[t[1]] * norm2[t[2]]);
    if (det < -kMinSolidAngle * scale) triangles[kept++] = t;
  }
  triangles.resize(kept);
}

void dropFlatTrianglesParallel(const std::vector<Eigen::Vector3f>& vertices_s,
                               const std::vector<double>& norm2, std::vector<Triangle>& triangles,
                               unsigned threads) {
  const std::size_t ranges = std::min<std::size_t>(threads, triangles.size() / 16384 + 1);
  std::vector<std::vector<Triangle>> kept(ranges);
  forEachIndex(ranges, threads, [&](std::size_t r) {
    const auto first =
        triangles.begin() + static_cast<std::ptrdiff_t>(triangles.size() * r / ranges);
    const auto last =
        triangles.begin() + static_cast<std::ptrdiff_t>(triangles.size() * (r + 1) / ranges);
    kept[r].assign(first, last);
    dropFlatTriangles(vertices_s, norm2, kept[r]);
  });
  std::size_t out = 0;
  for (const auto& k : kept) {
    std::copy(k.begin(), k.end(), triangles.begin() + static_cast<std::ptrdiff_t>(out));
    out += k.size();
  }
  triangles.resize(out);
}

}  // namespace ta::meshing::detail
