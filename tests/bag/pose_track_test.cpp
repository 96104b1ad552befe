// Poses at a cloud's stamp: SLERP between the bracketing poses, the exact
// pose at an exact stamp, refusals beyond 0.5 s and outside the track; tf
// chains; UUIDv5 scan ids.

#include "ta/bag/pose_track.hpp"

#include <catch2/catch.hpp>

#include "ta/bag/scan_id.hpp"

namespace {

ta::Pose poseAt(double x, double yaw_rad) {
  ta::Pose p;
  p.translation_m = {x, 2.0 * x, 0.5};
  p.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(yaw_rad, Eigen::Vector3d::UnitZ()));
  return p;
}

constexpr std::int64_t kS = 1000000000;

}  // namespace

TEST_CASE("a pose between two poses is their SLERP, and one at a pose's stamp is that pose") {
  ta::bag::PoseTrack track;
  track.add({10 * kS + 400000000}, poseAt(2.0, 1.0));  // out of order on purpose
  track.add({10 * kS}, poseAt(1.0, 0.2));
  const auto mid = track.at({10 * kS + 100000000});  // a quarter of the way
  REQUIRE(mid.ok());
  CHECK(mid->translation_m.x() == Approx(1.25));
  CHECK(mid->translation_m.y() == Approx(2.5));
  const double yaw = 2.0 * std::atan2(mid->rotation.z(), mid->rotation.w());
  CHECK(yaw == Approx(0.4));
  const auto exact = track.at({10 * kS + 400000000});
  REQUIRE(exact.ok());
  CHECK(exact->rotation.coeffs() == poseAt(2.0, 1.0).rotation.coeffs());
  CHECK(exact->translation_m == poseAt(2.0, 1.0).translation_m);
}

TEST_CASE("a pose is refused beyond 0.5 s of either bracketing pose and never extrapolated") {
  ta::bag::PoseTrack track;
  track.add({10 * kS}, poseAt(1.0, 0.0));
  track.add({11 * kS + 200000000}, poseAt(2.0, 0.0));
  const auto gap = track.at({10 * kS + 600000000});
  REQUIRE_FALSE(gap.ok());
  CHECK(gap.error().where == "stamp 10.600000000");
  CHECK_THAT(gap.error().detail,
             Catch::Contains("0.600 s before") && Catch::Contains("0.600 s after"));
  const auto before = track.at({9 * kS + 900000000});
  REQUIRE_FALSE(before.ok());
  CHECK_THAT(before.error().detail, Catch::Contains("no pose before"));
  const auto after = track.at({11 * kS + 200000001});
  REQUIRE_FALSE(after.ok());
  CHECK_THAT(after.error().detail, Catch::Contains("no pose after"));
  ta::bag::PoseTrack close;
  close.add({10 * kS}, poseAt(1.0, 0.0));
  close.add({11 * kS}, poseAt(2.0, 0.0));
  CHECK(close.at({10 * kS + 500000000}).ok());  // 0.5 s on both sides: within
}

TEST_CASE("a tf chain composes static and dynamic links from the map frame to the cloud's") {
  ta::bag::TfTree tf;
  ta::bag::StampedTransform odom{{0}, "map", "odom", poseAt(10.0, 0.5)};
  tf.add(odom, true);
  ta::bag::StampedTransform base{{1 * kS}, "odom", "base_link", poseAt(1.0, 0.0)};
  tf.add(base, false);
  base.stamp = {2 * kS};
  base.T_parent_child = poseAt(3.0, 0.0);
  tf.add(base, false);
  ta::bag::StampedTransform lidar{{0}, "base_link", "lidar", poseAt(0.0, 0.1)};
  lidar.T_parent_child.translation_m = {0.2, 0.0, 1.0};
  tf.add(lidar, true);
  const auto T = tf.lookup("map", "lidar", {1 * kS + 500000000});
  REQUIRE(T.ok());
  const Eigen::Isometry3d want =
      poseAt(10.0, 0.5).isometry() * poseAt(2.0, 0.0).isometry() * lidar.T_parent_child.isometry();
  CHECK((T->isometry().matrix() - want.matrix()).norm() < 1e-12);
  const auto broken = tf.lookup("map", "camera", {1 * kS});
  REQUIRE_FALSE(broken.ok());
  CHECK_THAT(broken.error().detail, Catch::Contains("'camera'"));
  const auto late = tf.lookup("map", "lidar", {3 * kS});
  REQUIRE_FALSE(late.ok());
  CHECK_THAT(late.error().where,
             Catch::Contains("odom -> base_link") && Catch::Contains("stamp 3."));
}

TEST_CASE("scan ids are RFC 9562 UUIDv5, the same for the same bag, topic and stamp") {
  // RFC 9562's example: the DNS namespace and "www.example.com".
  const auto dns = ta::ScanId::parse("6ba7b810-9dad-11d1-80b4-00c04fd430c8");
  REQUIRE(dns.ok());
  CHECK(ta::bag::uuidV5(*dns, "www.example.com").str() == "2ed6657d-e927-568b-95e1-2665a8aea6a2");
  const auto a = ta::bag::bagScanId("run1", "/points", {1700000000000000000});
  CHECK(a == ta::bag::bagScanId("run1", "/points", {1700000000000000000}));
  CHECK(a != ta::bag::bagScanId("run1", "/points", {1700000000000000001}));
  CHECK(a != ta::bag::bagScanId("run2", "/points", {1700000000000000000}));
  CHECK(a != ta::bag::bagScanId("run1", "/cloud", {1700000000000000000}));
  CHECK(a.str()[14] == '5');
}
