#pragma once
// Analytic scenes for the meshing tests: exact raster scans of planes, boxes
// and a tube, with the part each point lies on, so tests can check what a
// stage did to each surface.
//
// Frames: the scene is built in the rover frame R (x forward, y left, z up,
// origin at the LIDAR); the ground, when there is one, is the plane
// z = -mast_height_m. The sensor frame S is R pitched by pitch_deg about y
// (negative looks down), as the simulator does for its 40 x 40 deg raster.
// A ray of S has azimuth az and elevation el (mesh.hpp); its point is
// range * (cos el cos az, cos el sin az, sin el) in S, stored as float.
//
// Rasters run like the simulator's: rows from the top elevation down,
// columns from left (+az) to right; a ray that hits nothing within
// max_range_m gives no point.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <algorithm>
#include <cmath>
#include <cstdint>
#include <functional>
#include <initializer_list>
#include <limits>
#include <numbers>
#include <optional>
#include <unordered_map>
#include <utility>
#include <vector>

#include "ta/core/mesh.hpp"
#include "ta/core/scan.hpp"

namespace ta::scenes {

inline constexpr double kDegToRad = std::numbers::pi / 180.0;

enum class Part : std::uint8_t { kGround, kWall, kBox, kTube, kCap };

struct Hit {
  double range_m = 0;
  Part part = Part::kGround;
};

// What a ray (origin at the sensor, unit direction in R) hits first.
using Scene = std::function<std::optional<Hit>(const Eigen::Vector3d& dir_r)>;

struct Raster {
  double az_left_rad = 20 * kDegToRad;  // first column
  double az_right_rad = -20 * kDegToRad;
  int columns = 101;
  double el_top_rad = 20 * kDegToRad;  // first row
  double el_bottom_rad = -20 * kDegToRad;
  int rows = 101;
  // 360 deg pan: columns at cell centres around the full circle, starting
  // half a step left of +pi (az_left/right are ignored), so none repeats.
  bool full_circle = false;
  double pitch_deg = 0;       // S relative to R
  double max_range_m = 50.0;  // farther hits give no point
  double noise_sigma_m = 0;   // Gaussian range noise, from a hash of the ray

  double azimuthOf(int column) const {
    if (full_circle) return std::numbers::pi - (column + 0.5) * (2 * std::numbers::pi / columns);
    return az_left_rad + (az_right_rad - az_left_rad) * column / (columns - 1);
  }
  double elevationOf(int row) const {
    return el_top_rad + (el_bottom_rad - el_top_rad) * row / (rows - 1);
  }
  double azimuthStepRad() const {
    return full_circle ? 2 * std::numbers::pi / columns
                       : std::abs(az_left_rad - az_right_rad) / (columns - 1);
  }
};

// A square raster of `step_deg` over a width x height field centred on S's
// boresight.
inline Raster squareRaster(double width_deg, double height_deg, double step_deg,
                           double pitch_deg = 0) {
  Raster r;
  r.columns = static_cast<int>(std::lround(width_deg / step_deg)) + 1;
  r.rows = static_cast<int>(std::lround(height_deg / step_deg)) + 1;
  r.az_left_rad = 0.5 * width_deg * kDegToRad;
  r.az_right_rad = -r.az_left_rad;
  r.el_top_rad = 0.5 * height_deg * kDegToRad;
  r.el_bottom_rad = -r.el_top_rad;
  r.pitch_deg = pitch_deg;
  return r;
}

struct ScenePoints {
  PointCloud cloud;        // in S, raster order
  std::vector<Part> part;  // per point
  std::vector<int> row, column;
  Raster raster;

  std::size_t size() const { return cloud.size(); }
};

// A scene's points as a Scan whose pose puts R's origin mast_height_m above
// the site origin: S is R pitched by the raster's pitch, as the simulator does.
inline Scan sceneScan(const ScenePoints& points, double mast_height_m) {
  Scan scan;
  scan.cloud = points.cloud;
  scan.meta.T_WS.translation_m = Eigen::Vector3d(0, 0, mast_height_m);
  scan.meta.T_WS.rotation = Eigen::Quaterniond(
      Eigen::AngleAxisd(-points.raster.pitch_deg * kDegToRad, Eigen::Vector3d::UnitY()));
  scan.meta.sensor.mast_height_m = mast_height_m;
  return scan;
}

namespace detail {
inline std::uint64_t mix(std::uint64_t x) {
  x += 0x9E3779B97F4A7C15ULL;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ULL;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBULL;
  return x ^ (x >> 31);
}
inline double gaussian(std::uint64_t key) {
  const double u1 = (static_cast<double>(mix(key) >> 11) + 1.0) * 0x1.0p-53;
  const double u2 = static_cast<double>(mix(key ^ 0xD1B54A32D192ED03ULL) >> 11) * 0x1.0p-53;
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}
}  // namespace detail

// Casts every ray of the raster into the scene.
inline ScenePoints scan(const Scene& scene, const Raster& raster) {
  ScenePoints out;
  out.raster = raster;
  const double p = raster.pitch_deg * kDegToRad;
  const double cp = std::cos(p), sp = std::sin(p);
  for (int row = 0; row < raster.rows; ++row) {
    for (int col = 0; col < raster.columns; ++col) {
      const double az = raster.azimuthOf(col), el = raster.elevationOf(row);
      const Eigen::Vector3d d_s(std::cos(el) * std::cos(az), std::cos(el) * std::sin(az),
                                std::sin(el));
      // R = S pitched by p about y: x forward tips down for p < 0.
      const Eigen::Vector3d d_r(cp * d_s.x() - sp * d_s.z(), d_s.y(), sp * d_s.x() + cp * d_s.z());
      const std::optional<Hit> hit = scene(d_r);
      if (!hit) continue;
      double range = hit->range_m;
      if (raster.noise_sigma_m > 0) {
        range +=
            raster.noise_sigma_m * detail::gaussian(static_cast<std::uint64_t>(row) * 1000003ULL +
                                                    static_cast<std::uint64_t>(col));
      }
      if (!(range > 0) || range > raster.max_range_m) continue;
      out.cloud.points_s.push_back((range * d_s).cast<float>());
      out.part.push_back(hit->part);
      out.row.push_back(row);
      out.column.push_back(col);
    }
  }
  return out;
}

// --- primitives, all in R with the ray starting at the origin -------------

// The plane through `point` with normal `normal` (either side).
inline std::optional<double> hitPlane(const Eigen::Vector3d& dir, const Eigen::Vector3d& point,
                                      const Eigen::Vector3d& normal) {
  const double denom = normal.dot(dir);
  if (std::abs(denom) < 1e-12) return std::nullopt;
  const double t = normal.dot(point) / denom;
  if (!(t > 0)) return std::nullopt;
  return t;
}

// An axis-aligned box [lo, hi] seen from outside.
inline std::optional<double> hitBox(const Eigen::Vector3d& dir, const Eigen::Vector3d& lo,
                                    const Eigen::Vector3d& hi) {
  double t0 = 0, t1 = std::numeric_limits<double>::infinity();
  for (int k = 0; k < 3; ++k) {
    if (std::abs(dir[k]) < 1e-15) {
      if (0 < lo[k] || 0 > hi[k]) return std::nullopt;
      continue;
    }
    double a = lo[k] / dir[k], b = hi[k] / dir[k];
    if (a > b) std::swap(a, b);
    t0 = std::max(t0, a);
    t1 = std::min(t1, b);
  }
  if (!(t0 > 0) || t0 > t1) return std::nullopt;
  return t0;
}

inline std::optional<Hit> nearest(
    std::initializer_list<std::pair<std::optional<double>, Part>> hits) {
  std::optional<Hit> best;
  for (const auto& [t, part] : hits) {
    if (t && (!best || *t < best->range_m)) best = Hit{*t, part};
  }
  return best;
}

// --- scenes ---------------------------------------------------------------

// Open flat ground z = -mast_height_m.
inline Scene flatGround(double mast_height_m = 0.5) {
  return [=](const Eigen::Vector3d& d) -> std::optional<Hit> {
    if (d.z() >= 0) return std::nullopt;
    return Hit{-mast_height_m / d.z(), Part::kGround};
  };
}

// Ground tilted by tilt_deg, rising away from the sensor along +x: the plane
// through (0, 0, -mast_height_m) whose normal is +z turned toward -x.
inline Scene tiltedPlane(double tilt_deg, double mast_height_m = 0.5) {
  const double t = tilt_deg * kDegToRad;
  const Eigen::Vector3d normal(-std::sin(t), 0, std::cos(t));
  const Eigen::Vector3d point(0, 0, -mast_height_m);
  return [=](const Eigen::Vector3d& d) -> std::optional<Hit> {
    const auto h = hitPlane(d, point, normal);
    if (!h) return std::nullopt;
    return Hit{*h, Part::kGround};
  };
}

// A box [box_lo, box_hi] in front of the wall x = wall_x_m (no ground).
inline Scene boxInFrontOfWall(double wall_x_m = 8.0, Eigen::Vector3d box_lo = {4.0, -0.5, -0.5},
                              Eigen::Vector3d box_hi = {5.0, 0.5, 0.5}) {
  return [=](const Eigen::Vector3d& d) -> std::optional<Hit> {
    return nearest(
        {{hitBox(d, box_lo, box_hi), Part::kBox},
         {hitPlane(d, Eigen::Vector3d(wall_x_m, 0, 0), Eigen::Vector3d::UnitX()), Part::kWall}});
  };
}

// A box standing on flat ground: [box_x_m, box_x_m + depth] x [-w/2, w/2],
// box_height_m tall, the ground at z = -mast_height_m.
inline Scene boxOnGround(double box_x_m = 5.0, double box_width_m = 1.0, double box_depth_m = 1.0,
                         double box_height_m = 0.4, double mast_height_m = 0.5) {
  const Eigen::Vector3d lo(box_x_m, -0.5 * box_width_m, -mast_height_m);
  const Eigen::Vector3d hi(box_x_m + box_depth_m, 0.5 * box_width_m, -mast_height_m + box_height_m);
  return [=](const Eigen::Vector3d& d) -> std::optional<Hit> {
    const std::optional<double> ground =
        d.z() < 0 ? std::optional<double>(-mast_height_m / d.z()) : std::nullopt;
    return nearest({{hitBox(d, lo, hi), Part::kBox}, {ground, Part::kGround}});
  };
}

// The tunnel: a horizontal tube along +x, radius radius_m, its axis
// axis_z_m above the sensor, from behind the sensor (it stands inside the
// mouth) to a closed cap at x = length_m. Floor and roof share x, y.
inline Scene tube(double radius_m = 0.8, double axis_z_m = 0.3, double length_m = 6.0) {
  return [=](const Eigen::Vector3d& d) -> std::optional<Hit> {
    // Inside the tube: (t dy)^2 + (t dz - z0)^2 = r^2 has one positive root.
    const double a = d.y() * d.y() + d.z() * d.z();
    std::optional<double> wall;
    if (a > 1e-15) {
      const double b = -2 * d.z() * axis_z_m;
      const double c = axis_z_m * axis_z_m - radius_m * radius_m;
      const double t = (-b + std::sqrt(b * b - 4 * a * c)) / (2 * a);
      if (t > 0 && t * d.x() <= length_m) wall = t;
    }
    if (wall) return Hit{*wall, Part::kTube};
    if (d.x() <= 0) return std::nullopt;
    return Hit{length_m / d.x(), Part::kCap};
  };
}

// --- mesh inspection ------------------------------------------------------

inline std::uint64_t edgeKey(std::uint32_t a, std::uint32_t b) {
  if (a > b) std::swap(a, b);
  return (static_cast<std::uint64_t>(a) << 32) | b;
}

// Number of triangles on each undirected edge.
inline std::unordered_map<std::uint64_t, int> edgeUse(const Mesh& mesh) {
  std::unordered_map<std::uint64_t, int> use;
  use.reserve(mesh.triangles.size() * 2);
  for (const auto& t : mesh.triangles) {
    for (int e = 0; e < 3; ++e) ++use[edgeKey(t[e], t[(e + 1) % 3])];
  }
  return use;
}

// Vertices on an edge with a single triangle.
inline std::vector<char> boundaryVertices(const Mesh& mesh) {
  std::vector<char> on(mesh.vertices_s.size(), 0);
  for (const auto& [key, count] : edgeUse(mesh)) {
    if (count != 1) continue;
    on[key >> 32] = 1;
    on[key & 0xFFFFFFFFu] = 1;
  }
  return on;
}

// dot((b - a) x (c - a), centroid): negative when the triangle is wound
// counter-clockwise as seen from the sensor (mesh.hpp).
inline double windingSign(const Mesh& mesh, const Triangle& t) {
  const Eigen::Vector3d a = mesh.vertices_s[t[0]].cast<double>();
  const Eigen::Vector3d b = mesh.vertices_s[t[1]].cast<double>();
  const Eigen::Vector3d c = mesh.vertices_s[t[2]].cast<double>();
  return (b - a).cross(c - a).dot((a + b + c) / 3.0);
}

}  // namespace ta::scenes
