#include "ta/bag/messages.hpp"

#include <cmath>
#include <limits>

#include "cdr.hpp"

namespace ta::bag {
namespace {

// sensor_msgs/msg/PointField's datatype constants.
enum PointFieldType : std::uint8_t {
  kInt8 = 1,
  kUint8 = 2,
  kInt16 = 3,
  kUint16 = 4,
  kInt32 = 5,
  kUint32 = 6,
  kFloat32 = 7,
  kFloat64 = 8
};

std::size_t fieldTypeBytes(std::uint8_t type) {
  switch (type) {
    case kInt8:
    case kUint8:
      return 1;
    case kInt16:
    case kUint16:
      return 2;
    case kInt32:
    case kUint32:
    case kFloat32:
      return 4;
    case kFloat64:
      return 8;
    default:
      return 0;
  }
}

double loadField(const char* p, std::uint8_t type, bool little) {
  switch (type) {
    case kInt8:
      return static_cast<std::int8_t>(*p);
    case kUint8:
      return static_cast<unsigned char>(*p);
    case kInt16:
      return loadScalar<std::int16_t>(p, little);
    case kUint16:
      return loadScalar<std::uint16_t>(p, little);
    case kInt32:
      return loadScalar<std::int32_t>(p, little);
    case kUint32:
      return loadScalar<std::uint32_t>(p, little);
    case kFloat32:
      return loadScalar<float>(p, little);
    default:
      return loadScalar<double>(p, little);
  }
}

Result<Stamp> readStamp(CdrReader& r) {
  TA_ASSIGN_OR_RETURN(const std::int32_t sec, r.i32("header.stamp.sec"));
  TA_ASSIGN_OR_RETURN(const std::uint32_t nanosec, r.u32("header.stamp.nanosec"));
  if (nanosec >= 1000000000u)
    return r.invalid("header.stamp.nanosec", std::to_string(nanosec) + " is not below 1e9");
  return Stamp{std::int64_t{sec} * 1000000000 + nanosec};
}

struct Header {
  Stamp stamp;
  std::string frame_id;
};

Result<Header> readHeader(CdrReader& r) {
  Header h;
  TA_ASSIGN_OR_RETURN(h.stamp, readStamp(r));
  TA_ASSIGN_OR_RETURN(h.frame_id, r.string("header.frame_id"));
  return h;
}

// geometry_msgs Point/Vector3 then Quaternion (x, y, z, w), as a Pose.
Result<Pose> readPose(CdrReader& r, const char* translation, const char* rotation) {
  Pose pose;
  for (int k = 0; k < 3; ++k) {
    TA_ASSIGN_OR_RETURN(pose.translation_m[k], r.f64(translation));
  }
  double q[4];  // x, y, z, w
  for (double& v : q) {
    TA_ASSIGN_OR_RETURN(v, r.f64(rotation));
  }
  pose.rotation = Eigen::Quaterniond(q[3], q[0], q[1], q[2]);
  for (int k = 0; k < 3; ++k) {
    if (!std::isfinite(pose.translation_m[k])) return r.invalid(translation, "not finite");
  }
  const double norm = std::sqrt(q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]);
  if (!(std::abs(norm - 1.0) <= 1e-6)) {
    return r.invalid(rotation, "not a unit quaternion (|q| = " + std::to_string(norm) + ")");
  }
  return pose;
}

Status readCovariance(CdrReader& r, Pose& pose) {
  Eigen::Matrix<double, 6, 6> c;
  for (int i = 0; i < 6; ++i) {
    for (int j = 0; j < 6; ++j) {
      TA_ASSIGN_OR_RETURN(c(i, j), r.f64("pose.covariance"));
      if (!std::isfinite(c(i, j))) return r.invalid("pose.covariance", "not finite");
    }
  }
  pose.covariance = c;
  return {};
}

}  // namespace

Result<CloudMessage> decodePointCloud2(std::string_view cdr) {
  TA_ASSIGN_OR_RETURN(CdrReader r, CdrReader::open(cdr, "PointCloud2"));
  CloudMessage m;
  TA_ASSIGN_OR_RETURN(const Header header, readHeader(r));
  m.stamp = header.stamp;
  m.frame_id = header.frame_id;
  TA_ASSIGN_OR_RETURN(m.height, r.u32("height"));
  TA_ASSIGN_OR_RETURN(m.width, r.u32("width"));
  // A PointField is at least a 5-byte name, offset, datatype and count.
  TA_ASSIGN_OR_RETURN(const std::uint32_t field_count, r.sequenceLength("fields", 13));
  struct Field {
    std::uint32_t offset = 0;
    std::uint8_t type = 0;
    bool found = false;
  };
  Field xyz[3], intensity, rgb;
  const char* const names[3] = {"x", "y", "z"};
  std::vector<std::pair<std::string, Field>> fields;
  for (std::uint32_t i = 0; i < field_count; ++i) {
    const std::string at = "fields[" + std::to_string(i) + "]";
    TA_ASSIGN_OR_RETURN(const std::string name, r.string("fields.name"));
    Field f;
    TA_ASSIGN_OR_RETURN(f.offset, r.u32("fields.offset"));
    TA_ASSIGN_OR_RETURN(f.type, r.u8("fields.datatype"));
    TA_ASSIGN_OR_RETURN(const std::uint32_t count, r.u32("fields.count"));
    f.found = true;
    for (int k = 0; k < 3; ++k) {
      if (name != names[k]) continue;
      if (xyz[k].found) return r.invalid(at + ".name", "a second field '" + name + "'");
      if (f.type != kFloat32 && f.type != kFloat64) {
        return Error::unsupported("PointCloud2." + at + ".datatype",
                                  "'" + name + "' of type " + std::to_string(f.type) +
                                      " (only FLOAT32 = 7 or FLOAT64 = 8 are read)");
      }
      if (count != 1)
        return r.invalid(at + ".count",
                         "'" + name + "' with count " + std::to_string(count) + ", not 1");
      xyz[k] = f;
    }
    if (name == "intensity" && fieldTypeBytes(f.type) > 0 && count >= 1 && !intensity.found)
      intensity = f;
    if (name == "rgb" || name == "rgba") {
      // PCL's packed colour, 0x(AA)RRGGBB in one 4-byte value.
      if (rgb.found) return r.invalid(at + ".name", "a second colour field '" + name + "'");
      if (f.type != kFloat32 && f.type != kUint32) {
        return Error::unsupported("PointCloud2." + at + ".datatype",
                                  "'" + name + "' of type " + std::to_string(f.type) +
                                      " (a packed colour is FLOAT32 = 7 or UINT32 = 6)");
      }
      if (count != 1)
        return r.invalid(at + ".count",
                         "'" + name + "' with count " + std::to_string(count) + ", not 1");
      rgb = f;
    }
    fields.emplace_back(at, f);
  }
  TA_ASSIGN_OR_RETURN(const std::uint8_t big, r.u8("is_bigendian"));
  if (big > 1) return r.invalid("is_bigendian", "a bool of value " + std::to_string(big));
  TA_ASSIGN_OR_RETURN(const std::uint32_t point_step, r.u32("point_step"));
  TA_ASSIGN_OR_RETURN(const std::uint32_t row_step, r.u32("row_step"));
  TA_ASSIGN_OR_RETURN(const std::uint32_t data_size, r.sequenceLength("data", 1));
  TA_ASSIGN_OR_RETURN(const std::string_view data, r.bytes("data", data_size));
  TA_ASSIGN_OR_RETURN(const std::uint8_t dense, r.u8("is_dense"));
  if (dense > 1) return r.invalid("is_dense", "a bool of value " + std::to_string(dense));

  for (int k = 0; k < 3; ++k) {
    if (!xyz[k].found) return r.invalid("fields", std::string("no field '") + names[k] + "'");
  }
  for (const Field* f : {&xyz[0], &xyz[1], &xyz[2], &intensity, &rgb}) {
    if (!f->found) continue;
    if (std::uint64_t{f->offset} + fieldTypeBytes(f->type) > point_step) {
      for (const auto& [at, g] : fields) {
        if (g.offset == f->offset && g.type == f->type) {
          return r.invalid(at + ".offset", "field at byte " + std::to_string(f->offset) + " of " +
                                               std::to_string(fieldTypeBytes(f->type)) +
                                               " bytes runs past point_step " +
                                               std::to_string(point_step));
        }
      }
    }
  }
  const std::uint64_t row_bytes = std::uint64_t{m.width} * point_step;
  if (m.height > 0 && m.width > 0) {
    if (m.height > 1 && row_step < row_bytes) {
      return r.invalid("row_step",
                       std::to_string(row_step) +
                           " is less than width x point_step = " + std::to_string(row_bytes));
    }
    const std::uint64_t need = std::uint64_t{m.height - 1} * row_step + row_bytes;
    if (need > data.size()) {
      return r.invalid("data", std::to_string(data.size()) + " bytes, " + std::to_string(m.height) +
                                   " rows of " + std::to_string(m.width) + " points need " +
                                   std::to_string(need));
    }
  }
  const bool little = big == 0;
  // An empty cloud (either dimension 0) has no rows to walk, however many it says.
  if (m.height == 0 || m.width == 0) return m;
  const std::size_t n = std::size_t{m.height} * m.width;
  m.cloud.points_s.reserve(n);
  if (intensity.found) m.cloud.intensity.reserve(n);
  if (rgb.found) {
    m.cloud.colour.reserve(n);
    m.cloud.colour_bits = 8;
  }
  for (std::uint32_t row = 0; row < m.height; ++row) {
    const char* base = data.data() + std::size_t{row} * row_step;
    for (std::uint32_t col = 0; col < m.width; ++col) {
      const char* p = base + std::size_t{col} * point_step;
      Eigen::Vector3f v;
      for (int k = 0; k < 3; ++k) {
        v[k] = xyz[k].type == kFloat32
                   ? loadScalar<float>(p + xyz[k].offset, little)
                   : static_cast<float>(loadScalar<double>(p + xyz[k].offset, little));
      }
      m.cloud.points_s.push_back(v);
      if (intensity.found) {
        m.cloud.intensity.push_back(
            static_cast<float>(loadField(p + intensity.offset, intensity.type, little)));
      }
      if (rgb.found) {
        // The value's four bytes in the cloud's byte order, either type.
        const auto packed = loadScalar<std::uint32_t>(p + rgb.offset, little);
        m.cloud.colour.push_back({static_cast<std::uint16_t>((packed >> 16) & 0xFF),
                                  static_cast<std::uint16_t>((packed >> 8) & 0xFF),
                                  static_cast<std::uint16_t>(packed & 0xFF)});
      }
    }
  }
  return m;
}

Result<StampedTransform> decodePoseStamped(std::string_view cdr) {
  TA_ASSIGN_OR_RETURN(CdrReader r, CdrReader::open(cdr, "PoseStamped"));
  StampedTransform t;
  TA_ASSIGN_OR_RETURN(const Header header, readHeader(r));
  t.stamp = header.stamp;
  t.frame_id = header.frame_id;
  TA_ASSIGN_OR_RETURN(t.T_parent_child, readPose(r, "pose.position", "pose.orientation"));
  return t;
}

Result<StampedTransform> decodePoseWithCovarianceStamped(std::string_view cdr) {
  TA_ASSIGN_OR_RETURN(CdrReader r, CdrReader::open(cdr, "PoseWithCovarianceStamped"));
  StampedTransform t;
  TA_ASSIGN_OR_RETURN(const Header header, readHeader(r));
  t.stamp = header.stamp;
  t.frame_id = header.frame_id;
  TA_ASSIGN_OR_RETURN(t.T_parent_child, readPose(r, "pose.pose.position", "pose.pose.orientation"));
  TA_RETURN_IF_ERROR(readCovariance(r, t.T_parent_child));
  return t;
}

Result<StampedTransform> decodeOdometry(std::string_view cdr) {
  TA_ASSIGN_OR_RETURN(CdrReader r, CdrReader::open(cdr, "Odometry"));
  StampedTransform t;
  TA_ASSIGN_OR_RETURN(const Header header, readHeader(r));
  t.stamp = header.stamp;
  t.frame_id = header.frame_id;
  TA_ASSIGN_OR_RETURN(t.child_frame_id, r.string("child_frame_id"));
  TA_ASSIGN_OR_RETURN(t.T_parent_child, readPose(r, "pose.pose.position", "pose.pose.orientation"));
  TA_RETURN_IF_ERROR(readCovariance(r, t.T_parent_child));
  return t;
}

Result<std::vector<StampedTransform>> decodeTfMessage(std::string_view cdr) {
  TA_ASSIGN_OR_RETURN(CdrReader r, CdrReader::open(cdr, "TFMessage"));
  // A TransformStamped is at least 8 + 5 + 5 + 56 bytes.
  TA_ASSIGN_OR_RETURN(const std::uint32_t n, r.sequenceLength("transforms", 74));
  std::vector<StampedTransform> out;
  out.reserve(n);
  for (std::uint32_t i = 0; i < n; ++i) {
    StampedTransform t;
    TA_ASSIGN_OR_RETURN(const Header header, readHeader(r));
    t.stamp = header.stamp;
    t.frame_id = header.frame_id;
    TA_ASSIGN_OR_RETURN(t.child_frame_id, r.string("transforms.child_frame_id"));
    TA_ASSIGN_OR_RETURN(t.T_parent_child, readPose(r, "transforms.transform.translation",
                                                   "transforms.transform.rotation"));
    out.push_back(std::move(t));
  }
  return out;
}

Result<StampedTransform> decodePoseMessage(std::string_view type, std::string_view cdr) {
  if (type == "geometry_msgs/msg/PoseStamped") return decodePoseStamped(cdr);
  if (type == "geometry_msgs/msg/PoseWithCovarianceStamped")
    return decodePoseWithCovarianceStamped(cdr);
  if (type == "nav_msgs/msg/Odometry") return decodeOdometry(cdr);
  return Error::unsupported("pose topic",
                            "messages of type '" + std::string(type) +
                                "' (PoseStamped, PoseWithCovarianceStamped or Odometry are read)");
}

}  // namespace ta::bag
