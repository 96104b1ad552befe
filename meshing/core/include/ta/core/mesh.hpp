#pragma once
// The triangle mesh every stage of the meshing pipeline passes along, and the
// sensor's angular coordinates it is triangulated in.
//
// Angular space of the sensor frame S (x forward, y left, z up):
//   azimuth   = atan2(y, x), radians in (-pi, pi], positive to the left;
//   elevation = atan2(z, hypot(x, y)), radians in [-pi/2, pi/2], positive up.
// Triangles are wound counter-clockwise as seen from the sensor, so the
// geometric normal (b - a) x (c - a) points toward the sensor's side of the
// surface: up on open ground, down under the roof of a tunnel.

#include <Eigen/Core>
#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "ta/core/colour.hpp"

namespace ta {

using Triangle = std::array<std::uint32_t, 3>;

struct Mesh {
  std::vector<Eigen::Vector3f> vertices_s;  // sensor frame S, metres
  std::vector<Triangle> triangles;          // indices into vertices_s
  // The scan's intensity at each vertex (the point it is): empty when the
  // scan had none, else one value per vertex. Carried, never used to mesh.
  std::vector<float> intensity;
  // Likewise the scan's colour (ta/core/colour.hpp) at its depth colour_bits
  // (8 or 16; 0 without a colour).
  std::vector<Rgb> colour;
  int colour_bits = 0;

  bool hasIntensity() const { return !intensity.empty(); }
  bool hasColour() const { return !colour.empty(); }

  std::size_t vertexCount() const { return vertices_s.size(); }
  std::size_t triangleCount() const { return triangles.size(); }
};

struct AngularPoint {
  double azimuth_rad = 0;
  double elevation_rad = 0;
};

// The angular coordinates of a point in S; (0, 0) for the origin.
AngularPoint angularOf(const Eigen::Vector3f& p_s);

// Drops vertices no triangle uses and renumbers the triangles; the kept
// vertices (and their intensity and colour) stay in their order. Returns, for each kept vertex, its
// index before compaction (ascending).
std::vector<std::uint32_t> compactVertices(Mesh& mesh);

// Gives each vertex of `mesh` the intensity and colour of the vertex of
// `source` at exactly its position (0 and black where none is), when
// `source` has them; what a decimation of `source` needs, since it makes
// its vertices from the source's without moving them (and drops the
// attributes). Nothing changes when `source` has neither.
void carryVertexAttributes(const Mesh& source, Mesh& mesh);

}  // namespace ta
