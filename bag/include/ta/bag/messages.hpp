#pragma once
// The ROS 2 messages a scan is made of, decoded from their CDR (XCDR1 plain
// CDR as ROS 2's rmw writes it: a 4-byte encapsulation header whose second
// byte says the byte order, then every primitive aligned to its own size
// counted from the end of that header; strings and sequences with a uint32
// length). Every decoder checks each length against the bytes left and
// errors naming the message and the field ("PointCloud2.fields[1].offset")
// rather than reading past the end.

#include <cstdint>
#include <string>
#include <string_view>
#include <vector>

#include "ta/core/pose.hpp"
#include "ta/core/result.hpp"
#include "ta/core/scan.hpp"

namespace ta::bag {

// A header's stamp as nanoseconds since the Unix epoch (builtin_interfaces/Time:
// int32 sec, uint32 nanosec; a nanosec >= 1e9 is refused).
struct Stamp {
  std::int64_t ns = 0;
  auto operator<=>(const Stamp&) const = default;
};

// sensor_msgs/msg/PointCloud2 as points: x, y, z (FLOAT32 or FLOAT64, any
// offset inside point_step, count 1) of every point of every row, in the
// cloud's byte order (is_bigendian), narrowed to float; "intensity" too when
// the cloud has one of a numeric type, and the colour of an "rgb" or "rgba"
// field (PCL's 0x(AA)RRGGBB packed into a FLOAT32 or UINT32, kept at 8 bits,
// alpha dropped; another type is kUnsupported naming the field). Points are kept as they are, NaN
// and all (is_dense false): the crop drops them as it drops any other.
struct CloudMessage {
  Stamp stamp;
  std::string frame_id;
  PointCloud cloud;
  std::uint32_t height = 0, width = 0;
};

// Errors: kInvalid naming the field on a length, offset or layout that does
// not fit the bytes; kUnsupported for a field type we do not read (x of
// INT16), a CDR kind other than plain CDR (XCDR2, parameter lists).
Result<CloudMessage> decodePointCloud2(std::string_view cdr);

// A transform between two frames at a time: T_parent_child maps a point in
// `child_frame_id` to `frame_id` (tf2's convention: a pose of the child in
// the parent). Poses' covariances (PoseWithCovarianceStamped, Odometry) are
// ROS's 6x6 row-major over (x, y, z, rotation about x, y, z), kept as the
// pose's covariance.
struct StampedTransform {
  Stamp stamp;
  std::string frame_id;
  std::string child_frame_id;  // empty for PoseStamped and its kin
  Pose T_parent_child;
};

// geometry_msgs/msg/PoseStamped, geometry_msgs/msg/PoseWithCovarianceStamped,
// nav_msgs/msg/Odometry (its pose; the twist is not read). The quaternion must
// be unit within 1e-6 after ROS's (x, y, z, w) order is taken as (w, x, y, z).
// Errors as decodePointCloud2.
Result<StampedTransform> decodePoseStamped(std::string_view cdr);
Result<StampedTransform> decodePoseWithCovarianceStamped(std::string_view cdr);
Result<StampedTransform> decodeOdometry(std::string_view cdr);
// tf2_msgs/msg/TFMessage: its geometry_msgs/TransformStamped list.
Result<std::vector<StampedTransform>> decodeTfMessage(std::string_view cdr);

// The decoder of a pose message by its ROS type name
// ("geometry_msgs/msg/PoseStamped"); kUnsupported for any other type.
Result<StampedTransform> decodePoseMessage(std::string_view type, std::string_view cdr);

inline constexpr std::string_view kPointCloud2Type = "sensor_msgs/msg/PointCloud2";
inline constexpr std::string_view kTfMessageType = "tf2_msgs/msg/TFMessage";

}  // namespace ta::bag
