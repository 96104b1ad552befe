#pragma once
// Scans out of a ROS 2 bag: every sensor_msgs/msg/PointCloud2 on a topic,
// each with its pose at the cloud's stamp, from a pose topic
// (PoseStamped, PoseWithCovarianceStamped, Odometry: the pose of the cloud's
// frame in the map frame) or from tf2's /tf and /tf_static chain between the
// map frame and the cloud's frame, then taken into the site frame by a
// fixed map -> site transform.

#include <filesystem>
#include <functional>
#include <string>

#include "ta/bag/pose_track.hpp"
#include "ta/core/result.hpp"
#include "ta/core/scan.hpp"

namespace ta::bag {

struct BagScanOptions {
  std::string topic;       // the clouds' topic (required)
  std::string pose_topic;  // either this,
  std::string tf_map;      // or the map frame of a /tf chain,
  std::string tf_frame;    // to this frame (empty: each cloud's frame_id)
  Pose T_site_map;         // --map-to-site; identity by default
  bool has_map_to_site = false;
  std::string rover_id = "ros2";
  SensorInfo sensor;
  double max_gap_s = kMaxPoseGapS;
};

// Checks the options alone (one pose source, a topic). Errors name the flag's field.
Status validateBagScanOptions(const BagScanOptions& o);

struct BagScanReport {
  std::size_t clouds = 0;   // on the topic
  std::size_t scans = 0;    // handed to on_scan
  std::size_t refused = 0;  // no pose within max_gap_s on both sides (on_refused)
};

// Reads the bag at `path` twice: first every cloud (decoded, so a
// malformed one is an error before any scan is handed over) and every
// pose; then each cloud again as a Scan (points as decoded, in the cloud's
// frame; T_WS = T_site_map * T_map_cloud; captured_at_ms the stamp floored
// to ms; scan id bagScanId(bag name, topic, stamp); rover_id and sensor from
// the options) to `on_scan`, in bag order. A cloud whose pose is refused
// (PoseTrack::at) goes to `on_refused` with an error naming its stamp and
// the gap, and is not a scan. Errors: any bag or message error (naming the
// file and offset or row), a topic with no clouds or of another type, a
// pose topic with no poses, an error from on_scan.
Result<BagScanReport> readBagScans(const std::filesystem::path& path, const BagScanOptions& o,
                                   const std::function<Status(Scan&&)>& on_scan,
                                   const std::function<void(const Error&)>& on_refused);

}  // namespace ta::bag
