#include "ta/core/bounds.hpp"

#include <cmath>
#include <cstdio>
#include <limits>
#include <string>

#include "ta/core/number_text.hpp"

namespace ta {
namespace {

std::string field(std::string_view where, std::string_view name) {
  std::string out(where);
  if (!out.empty()) out += '.';
  out += name;
  return out;
}

double translationBound(PoseKind kind) {
  return kind == PoseKind::kSite ? kMaxSiteCoordM : kMaxRelativeCoordM;
}

Status checkPoseWith(const Pose& pose, std::string_view where, PoseKind kind, double q_tolerance) {
  const std::string t_field = field(where, "t");
  for (int i = 0; i < 3; ++i) {
    const double v = pose.translation_m[i];
    const std::string at = t_field + "[" + std::to_string(i) + "]";
    if (!std::isfinite(v)) return Error::invalid(t_field, at + " is not finite");
    const double bound = translationBound(kind);
    // A W coordinate past this is no site on any planet's map; it would
    // make the submap's box, and so its R*Tree row, unbounded.
    if (std::abs(v) > bound) {
      return Error::invalid(t_field, at + " = " + shortNumber(v) + " m, beyond the +-" +
                                         shortNumber(bound) + " m limit");
    }
  }
  const Eigen::Vector4d q = pose.rotation.coeffs();
  if (!q.allFinite())
    return Error::invalid(field(where, "q"), "quaternion has a non-finite component");
  const double norm = q.norm();
  if (!(std::abs(norm - 1.0) <= q_tolerance)) {
    return Error::invalid(field(where, "q"), "not a unit quaternion (|q| = " + shortNumber(norm) +
                                                 ", allowed 1 +- " + shortNumber(q_tolerance) +
                                                 ")");
  }
  if (pose.covariance)
    TA_RETURN_IF_ERROR(checkCovariance(*pose.covariance, field(where, "covariance")));
  return {};
}

}  // namespace

Status checkPose(const Pose& pose, std::string_view where, PoseKind kind) {
  return checkPoseWith(pose, where, kind, kInputQuaternionTolerance);
}

Result<Pose> normalizedPose(const Pose& pose, std::string_view where, PoseKind kind) {
  TA_RETURN_IF_ERROR(checkPose(pose, where, kind));
  Pose out = pose;
  // Only a quaternion off unit norm by more than rounding is renormalised:
  // normalize() is not idempotent in floating point (a second pass can move
  // the last bits), and a pose read back from our own output must come out
  // bit for bit as it went in (a sidecar written and parsed again, a pose
  // GET and PATCHed back).
  if (std::abs(out.rotation.norm() - 1.0) > 4 * std::numeric_limits<double>::epsilon())
    out.rotation.normalize();
  return out;
}

Status checkStoredPose(const Pose& pose, std::string_view where, PoseKind kind) {
  return checkPoseWith(pose, where, kind, kStoredQuaternionTolerance);
}

Status checkCovariance(const Eigen::Matrix<double, 6, 6>& c, std::string_view where) {
  if (!c.allFinite())
    return Error::invalid(std::string(where), "covariance has a non-finite entry");
  const double largest = c.cwiseAbs().maxCoeff();
  const double asymmetry = (c - c.transpose()).cwiseAbs().maxCoeff();
  if (asymmetry > kCovarianceSymmetryTolerance * largest) {
    return Error::invalid(std::string(where), "covariance is not symmetric (max |c_ij - c_ji| = " +
                                                  shortNumber(asymmetry) + ", largest entry " +
                                                  shortNumber(largest) + ")");
  }
  if ((c.diagonal().array() < 0).any()) {
    return Error::invalid(std::string(where), "covariance has a negative variance");
  }
  return {};
}

Status checkSubmapBox(const Eigen::Vector3d& min_m, const Eigen::Vector3d& max_m,
                      std::string_view where) {
  if (!min_m.allFinite() || !max_m.allFinite()) {
    return Error::invalid(std::string(where), "bounding box has a non-finite coordinate");
  }
  if ((min_m.array() > max_m.array()).any()) {
    return Error::invalid(std::string(where), "bounding box has min > max");
  }
  if (min_m.cwiseAbs().maxCoeff() > kMaxSubmapBoxCoordM ||
      max_m.cwiseAbs().maxCoeff() > kMaxSubmapBoxCoordM) {
    return Error::invalid(std::string(where), "bounding box reaches beyond the +-" +
                                                  shortNumber(kMaxSubmapBoxCoordM) + " m limit");
  }
  return {};
}

}  // namespace ta
