#include "ta/core/bounds.hpp"

#include <catch2/catch.hpp>
#include <limits>

#include "ta/core/dem_grid.hpp"

using namespace ta;

namespace {

Pose poseWithT(double x) {
  Pose p;
  p.translation_m = {x, 0, 0};
  return p;
}

Eigen::Matrix<double, 6, 6> diagonalCovariance() {
  return Eigen::Matrix<double, 6, 6>::Identity() * 0.01;
}

}  // namespace

TEST_CASE("a site pose past 1e7 m or non-finite is refused naming pose.t") {
  CHECK(checkPose(poseWithT(1e7), "pose").ok());
  for (const double x : {1e308, -1.0000001e7, std::numeric_limits<double>::quiet_NaN(),
                         std::numeric_limits<double>::infinity()}) {
    INFO(x);
    const auto s = checkPose(poseWithT(x), "pose");
    REQUIRE_FALSE(s.ok());
    CHECK(s.error().code == ErrorCode::kInvalid);
    CHECK(s.error().where == "pose.t");
  }
  // A relative transform spans two site poses.
  CHECK(checkPose(poseWithT(1.5e7), "T_from_to", PoseKind::kRelative).ok());
  CHECK(checkPose(poseWithT(2.1e7), "T_from_to", PoseKind::kRelative).error().where ==
        "T_from_to.t");
}

TEST_CASE("a quaternion within 1e-3 of unit norm is accepted and renormalised, past it refused") {
  Pose p;
  p.rotation = Eigen::Quaterniond(1.0005, 0, 0, 0);
  const auto n = normalizedPose(p, "pose");
  REQUIRE(n.ok());
  CHECK(n->rotation.norm() == Approx(1.0).margin(1e-15));
  CHECK(checkStoredPose(*n, "pose").ok());
  CHECK_FALSE(checkStoredPose(p, "pose").ok());  // storage holds poses renormalised
  p.rotation = Eigen::Quaterniond(1.01, 0, 0, 0);
  const auto bad = normalizedPose(p, "pose");
  REQUIRE_FALSE(bad.ok());
  CHECK(bad.error().where == "pose.q");
  CHECK_THAT(bad.error().detail, Catch::Contains("1.01"));
  p.rotation = Eigen::Quaterniond(0, 0, 0, 0);
  CHECK(checkPose(p, "").error().where == "q");
}

// Found by fuzz_sidecar (fuzz/corpus/fuzz_sidecar/drifting_quaternion.json):
// renormalising an already renormalised quaternion moved its last bits, so a
// sidecar written from a parsed one did not read back the same.
TEST_CASE("normalizedPose gives back a pose it returned bit for bit") {
  Pose p;
  p.rotation = Eigen::Quaterniond(0.9625365484550991, -0.02276423418005838, 0.08083998899941375,
                                  0.25781789125327276);
  const auto once = normalizedPose(p, "pose");
  REQUIRE(once.ok());
  CHECK(once->rotation.coeffs() != p.rotation.coeffs());  // |q| was 1 - 6.8e-9: renormalised
  const auto twice = normalizedPose(*once, "pose");
  REQUIRE(twice.ok());
  CHECK(twice->rotation.coeffs() == once->rotation.coeffs());
}

TEST_CASE("a covariance with a NaN, an asymmetry or a negative variance is refused") {
  Pose p;
  p.covariance = diagonalCovariance();
  CHECK(checkPose(p, "pose").ok());
  // Asymmetry within the relative tolerance (rounding of a printed matrix) passes.
  (*p.covariance)(0, 1) = 1e-4;
  (*p.covariance)(1, 0) = 1e-4 + 1e-13;
  CHECK(checkPose(p, "pose").ok());
  (*p.covariance)(1, 0) = 2e-4;
  CHECK(checkPose(p, "pose").error().where == "pose.covariance");
  p.covariance = diagonalCovariance();
  (*p.covariance)(3, 4) = std::numeric_limits<double>::quiet_NaN();
  CHECK(checkPose(p, "pose").error().where == "pose.covariance");
  p.covariance = diagonalCovariance();
  (*p.covariance)(2, 2) = -1;
  CHECK(checkPose(p, "pose").error().where == "pose.covariance");
}

TEST_CASE("a submap box must be finite, ordered and within the site plus the sensor range") {
  const Eigen::Vector3d lo(-1, -1, -1), hi(1, 1, 1);
  CHECK(checkSubmapBox(lo, hi, "bbox").ok());
  CHECK(checkSubmapBox(lo, Eigen::Vector3d(kMaxSiteCoordM + 50, 0, 0), "bbox").ok());
  CHECK_FALSE(checkSubmapBox(lo, Eigen::Vector3d(1e308, 1, 1), "bbox").ok());
  CHECK_FALSE(
      checkSubmapBox(lo, Eigen::Vector3d(std::numeric_limits<double>::infinity(), 1, 1), "bbox")
          .ok());
  CHECK_FALSE(checkSubmapBox(hi, lo, "bbox").ok());
}

TEST_CASE("a DEM is held to the site bound") {
  CHECK(kMaxDemCoordM == kMaxSiteCoordM);
  DemGrid g;
  g.ncols = 2;
  g.nrows = 1;
  g.heights_m = {1.0f, 2.0f};
  g.x0_m = kMaxSiteCoordM - 2;
  CHECK(validateDemGrid(g).ok());
  g.x0_m = kMaxSiteCoordM - 1;
  CHECK(validateDemGrid(g).error().where == "dem.x0_m");
}
