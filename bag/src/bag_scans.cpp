#include "ta/bag/bag_scans.hpp"

#include <cmath>
#include <set>

#include "ta/bag/bag_files.hpp"
#include "ta/bag/messages.hpp"
#include "ta/bag/scan_id.hpp"

namespace ta::bag {
namespace {

constexpr std::string_view kTf = "/tf";
constexpr std::string_view kTfStatic = "/tf_static";

Error at(const BagMessage& m, Error e) {
  e.where = m.where + ": " + std::string(m.topic) + ": " + e.where;
  return e;
}

Status checkCdr(const BagMessage& m) {
  if (m.encoding != "cdr") {
    return Error::unsupported(
        m.where + ": " + std::string(m.topic),
        "message encoding '" + std::string(m.encoding) + "' (only cdr is read)");
  }
  return {};
}

std::int64_t floorMs(Stamp t) {
  return t.ns >= 0 ? t.ns / 1000000 : -((-t.ns + 999999) / 1000000);
}

}  // namespace

Status validateBagScanOptions(const BagScanOptions& o) {
  if (o.topic.empty()) return Error::invalid("topic", "required: the PointCloud2 topic");
  if (o.pose_topic.empty() == o.tf_map.empty())
    return Error::invalid("pose_topic", "give one pose source: a pose topic or a tf map frame");
  if (!(o.max_gap_s > 0 && o.max_gap_s <= kMaxPoseGapS))
    return Error::invalid("max_gap_s", "must be in (0, 0.5] s");
  if (o.has_map_to_site) TA_RETURN_IF_ERROR(validatePose(o.T_site_map, "map_to_site"));
  TA_RETURN_IF_ERROR(validateSensorInfo(o.sensor, "sensor"));
  if (o.rover_id.empty()) return Error::invalid("rover_id", "must not be empty");
  return {};
}

Result<BagScanReport> readBagScans(const std::filesystem::path& path, const BagScanOptions& o,
                                   const std::function<Status(Scan&&)>& on_scan,
                                   const std::function<void(const Error&)>& on_refused) {
  TA_RETURN_IF_ERROR(validateBagScanOptions(o));
  TA_ASSIGN_OR_RETURN(const BagLayout bag, findBagFiles(path));
  const bool use_tf = !o.tf_map.empty();
  auto wanted = [&](std::string_view topic) {
    return topic == o.topic || (!use_tf && topic == o.pose_topic) ||
           (use_tf && (topic == kTf || topic == kTfStatic));
  };

  // Pass 1: every message checked, the poses kept.
  PoseTrack track;
  TfTree tf;
  BagScanReport report;
  std::size_t poses = 0;
  const Status first = readBag(bag, wanted, [&](const BagMessage& m) -> Status {
    TA_RETURN_IF_ERROR(checkCdr(m));
    if (m.topic == o.topic) {
      if (m.type != kPointCloud2Type) {
        return Error::unsupported(
            m.where + ": " + o.topic,
            "messages of type '" + std::string(m.type) + "', not " + std::string(kPointCloud2Type));
      }
      Result<CloudMessage> cloud = decodePointCloud2(m.data);
      if (!cloud.ok()) return at(m, std::move(cloud).takeError());
      ++report.clouds;
    } else if (use_tf) {
      Result<std::vector<StampedTransform>> ts = decodeTfMessage(m.data);
      if (!ts.ok()) return at(m, std::move(ts).takeError());
      for (const auto& t : *ts) tf.add(t, m.topic == kTfStatic);
      poses += ts->size();
    } else {
      Result<StampedTransform> t = decodePoseMessage(m.type, m.data);
      if (!t.ok()) return at(m, std::move(t).takeError());
      track.add(t->stamp, t->T_parent_child);
      ++poses;
    }
    return {};
  });
  if (!first.ok()) return first.error();
  if (report.clouds == 0)
    return Error::notFound(path.string() + ": " + o.topic, "no PointCloud2 messages on this topic");
  if (poses == 0) {
    return Error::notFound(path.string() + ": " + (use_tf ? std::string("/tf") : o.pose_topic),
                           "no poses: the clouds cannot be placed");
  }

  // Pass 2: the scans.
  auto only_clouds = [&](std::string_view topic) { return topic == o.topic; };
  const Status second = readBag(bag, only_clouds, [&](const BagMessage& m) -> Status {
    Result<CloudMessage> decoded = decodePointCloud2(m.data);
    if (!decoded.ok()) return at(m, std::move(decoded).takeError());
    CloudMessage& cloud = *decoded;
    Result<Pose> T_map_s =
        use_tf ? tf.lookup(o.tf_map, o.tf_frame.empty() ? cloud.frame_id : o.tf_frame, cloud.stamp,
                           o.max_gap_s)
               : track.at(cloud.stamp, o.max_gap_s);
    Result<Pose> T_WS = !T_map_s.ok()       ? std::move(T_map_s)
                        : o.has_map_to_site ? Result<Pose>(compose(o.T_site_map, *T_map_s))
                                            : std::move(T_map_s);
    if (T_WS.ok()) {
      if (Status valid = validatePose(*T_WS, "pose"); !valid.ok())
        T_WS = std::move(valid).takeError();
    }
    if (!T_WS.ok()) {
      Error e = std::move(T_WS).takeError();
      const std::string stamp = "stamp " + stampText(cloud.stamp);
      e.where = m.where + ": " + o.topic + ": cloud at " + stamp +
                (e.where == stamp ? std::string() : ": " + e.where);
      ++report.refused;
      on_refused(e);
      return {};
    }
    Scan scan;
    scan.meta.scan_id = bagScanId(bag.name, o.topic, cloud.stamp);
    scan.meta.rover_id = o.rover_id;
    scan.meta.captured_at_ms = floorMs(cloud.stamp);
    scan.meta.T_WS = *T_WS;
    scan.meta.sensor = o.sensor;
    scan.cloud = std::move(cloud.cloud);
    ++report.scans;
    return on_scan(std::move(scan));
  });
  if (!second.ok()) return second.error();
  return report;
}

}  // namespace ta::bag
