#include "ta/core/pose.hpp"

#include <cmath>
#include <sstream>

namespace ta {

Eigen::Isometry3d Pose::isometry() const {
  Eigen::Isometry3d iso = Eigen::Isometry3d::Identity();
  iso.linear() = rotation.toRotationMatrix();
  iso.translation() = translation_m;
  return iso;
}

Status validatePose(const Pose& pose, const std::string& where) {
  if (!pose.translation_m.allFinite()) {
    return Error::invalid(where + ".t", "translation has a non-finite component");
  }
  const Eigen::Vector4d q = pose.rotation.coeffs();
  if (!q.allFinite()) return Error::invalid(where + ".q", "quaternion has a non-finite component");
  const double norm = q.norm();
  if (std::abs(norm - 1.0) > 1e-6) {
    std::ostringstream os;
    os << "not a unit quaternion (|q| = " << norm << ")";
    return Error::invalid(where + ".q", os.str());
  }
  if (pose.covariance) {
    const auto& c = *pose.covariance;
    if (!c.allFinite()) {
      return Error::invalid(where + ".covariance", "covariance has a non-finite entry");
    }
    if (!c.isApprox(c.transpose(), 1e-9) && (c - c.transpose()).cwiseAbs().maxCoeff() > 1e-12) {
      return Error::invalid(where + ".covariance", "covariance is not symmetric");
    }
    if ((c.diagonal().array() < 0).any()) {
      return Error::invalid(where + ".covariance", "covariance has a negative variance");
    }
  }
  return {};
}

}  // namespace ta
