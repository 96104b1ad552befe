#include "ta/core/pose.hpp"

#include "ta/core/bounds.hpp"

namespace ta {

Eigen::Isometry3d Pose::isometry() const {
  Eigen::Isometry3d iso = Eigen::Isometry3d::Identity();
  iso.linear() = rotation.toRotationMatrix();
  iso.translation() = translation_m;
  return iso;
}

Status validatePose(const Pose& pose, const std::string& where) {
  return checkStoredPose(pose, where);
}

}  // namespace ta
