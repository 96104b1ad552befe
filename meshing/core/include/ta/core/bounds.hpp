#pragma once
// The bounds every value entering the atlas is held to, in one place.
//
// A value past these bounds is not a measurement: a pose 1e308 m from the
// site origin makes an infinite R*Tree row, hides its submap from every box
// query and fails `atlas check`. Each entry point checks them where the value
// arrives (the sidecar parser, the api's pose JSON, a graph edge, a DEM
// import), and storage checks them again before it writes a row, so no tool
// can write one either. `atlas check` flags stored rows beyond them.
//
// - a site-frame (W) coordinate: |x|, |y|, |z| <= kMaxSiteCoordM;
// - a sensor-frame (S) distance (max_range_m, so every point the crop keeps):
//   <= kMaxSensorRangeM;
// - a submap's bounding box in W: within kMaxSubmapBoxCoordM, a pose's
//   translation plus the sensor range;
// - a graph edge's relative translation (two poses in W): within
//   kMaxRelativeCoordM;
// - a quaternion arriving from outside: | |q| - 1 | <= kInputQuaternionTolerance,
//   then renormalised; a stored one: within kStoredQuaternionTolerance;
// - a 6x6 covariance: every entry finite, no negative variance, symmetric:
//   |c_ij - c_ji| <= kCovarianceSymmetryTolerance * max |c|.

#include <Eigen/Core>
#include <string_view>

#include "ta/core/pose.hpp"
#include "ta/core/result.hpp"

namespace ta {

inline constexpr double kMaxSiteCoordM = 1e7;
inline constexpr double kMaxSensorRangeM = 1e4;
inline constexpr double kMaxSubmapBoxCoordM = kMaxSiteCoordM + kMaxSensorRangeM;
inline constexpr double kMaxRelativeCoordM = 2 * kMaxSiteCoordM;
inline constexpr double kInputQuaternionTolerance = 1e-3;
inline constexpr double kStoredQuaternionTolerance = 1e-6;
inline constexpr double kCovarianceSymmetryTolerance = 1e-9;

// What a pose maps between, which sets the bound on its translation.
enum class PoseKind {
  kSite,      // T_WS: |t_i| <= kMaxSiteCoordM
  kRelative,  // a graph edge's T_from_to: |t_i| <= kMaxRelativeCoordM
};

// Checks a pose arriving from outside: t finite and within its kind's bound,
// q finite with | |q| - 1 | <= kInputQuaternionTolerance, the covariance (if
// any) as checkCovariance. Errors: kInvalid naming `where` + ".t", ".q" or
// ".covariance" (where "" names them "t", "q", "covariance").
Status checkPose(const Pose& pose, std::string_view where, PoseKind kind = PoseKind::kSite);

// checkPose, then the pose with q renormalised to |q| = 1 (left as it is when
// |q| is 1 to within 4 ulp, so a pose it returned comes back bit for bit):
// what an entry point hands on to storage. Errors as checkPose.
Result<Pose> normalizedPose(const Pose& pose, std::string_view where,
                            PoseKind kind = PoseKind::kSite);

// checkPose with q held to kStoredQuaternionTolerance: what storage and the
// pipeline accept (a pose renormalised by normalizedPose passes). Errors as
// checkPose.
Status checkStoredPose(const Pose& pose, std::string_view where, PoseKind kind = PoseKind::kSite);

// A 6x6 covariance over (x, y, z, roll, pitch, yaw) in m^2 / rad^2: finite,
// symmetric within kCovarianceSymmetryTolerance relative to its largest
// entry, no negative variance. Errors: kInvalid naming `where`.
Status checkCovariance(const Eigen::Matrix<double, 6, 6>& covariance, std::string_view where);

// A submap's bounding box in W: finite, min <= max on each axis, every
// coordinate within kMaxSubmapBoxCoordM. Errors: kInvalid naming `where`.
Status checkSubmapBox(const Eigen::Vector3d& min_m, const Eigen::Vector3d& max_m,
                      std::string_view where);

}  // namespace ta
