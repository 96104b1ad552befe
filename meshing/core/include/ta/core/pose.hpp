#pragma once
// Rigid transforms between named frames.
//   S: the sensor frame (x forward, y left, z up, origin at the LIDAR).
//   W: the site frame (x east, y north, z up, metres), shared by the atlas
//      and its DEM.
// A Pose is T_WS: it maps a point in S to W, p_w = rotation * p_s + translation_m.

#include <Eigen/Core>
#include <Eigen/Geometry>
#include <optional>

#include "ta/core/result.hpp"

namespace ta {

struct Pose {
  Eigen::Vector3d translation_m = Eigen::Vector3d::Zero();
  Eigen::Quaterniond rotation = Eigen::Quaterniond::Identity();  // unit, (w, x, y, z)
  // Optional 6x6 covariance over (x, y, z, roll, pitch, yaw) in m^2 / rad^2.
  std::optional<Eigen::Matrix<double, 6, 6>> covariance;

  Eigen::Vector3d apply(const Eigen::Vector3d& p_s) const { return rotation * p_s + translation_m; }
  Eigen::Isometry3d isometry() const;

  static Pose identity() { return {}; }
};

// checkStoredPose (ta/core/bounds.hpp) for a T_WS: finite, t within
// kMaxSiteCoordM, q unit within 1e-6, the covariance (if any) finite and
// symmetric. Errors name the field under `where`.
Status validatePose(const Pose& pose, const std::string& where = "pose");

}  // namespace ta
