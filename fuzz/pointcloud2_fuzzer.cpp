// The CDR decoders of a bag's messages on any bytes: PointCloud2 never
// crashes or allocates past what its data can hold (height x width checked
// against row_step and the bytes), and a cloud it reads has height x width
// points and one intensity each or none; the pose and tf decoders give unit
// quaternions and finite translations, or an error naming a field.

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "fuzz_check.hpp"
#include "ta/bag/messages.hpp"

namespace {

void checkPose(const ta::Pose& p) {
  TA_FUZZ_CHECK(std::abs(p.rotation.norm() - 1.0) <= 1e-6);
  TA_FUZZ_CHECK(p.translation_m.allFinite());
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto bytes = ta::fuzz::bytesOf(data, size);
  const auto cloud = ta::bag::decodePointCloud2(bytes);
  if (!cloud.ok()) {
    TA_FUZZ_CHECK_NAMED(cloud);
  } else {
    TA_FUZZ_CHECK(cloud->cloud.size() == std::size_t{cloud->height} * cloud->width);
    TA_FUZZ_CHECK(!cloud->cloud.hasIntensity() ||
                  cloud->cloud.intensity.size() == cloud->cloud.size());
  }
  for (const char* type :
       {"geometry_msgs/msg/PoseStamped", "geometry_msgs/msg/PoseWithCovarianceStamped",
        "nav_msgs/msg/Odometry"}) {
    const auto pose = ta::bag::decodePoseMessage(type, bytes);
    if (!pose.ok()) {
      TA_FUZZ_CHECK_NAMED(pose);
    } else {
      checkPose(pose->T_parent_child);
    }
  }
  const auto tf = ta::bag::decodeTfMessage(bytes);
  if (!tf.ok()) {
    TA_FUZZ_CHECK_NAMED(tf);
  } else {
    for (const auto& t : *tf) checkPose(t.T_parent_child);
  }
  return 0;
}
