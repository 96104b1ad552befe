// The CDR decoders on messages @foxglove/cdr wrote (tests/js/write_bag.mjs):
// every layout of PointCloud2 the issue names, the pose messages, tf; and
// their rejections of damaged bytes.

#include "ta/bag/messages.hpp"

#include <catch2/catch.hpp>
#include <cmath>
#include <limits>

#include "support/bag_writer.hpp"
#include "support/temp_dir.hpp"

namespace {

std::vector<Eigen::Vector3f> somePoints(std::size_t n) {
  std::vector<Eigen::Vector3f> p;
  for (std::size_t i = 0; i < n; ++i) {
    const float f = static_cast<float>(i);
    p.emplace_back(0.1f * f + 1.0f / 3.0f, -2.5f + 0.013f * f, 1e-3f * f * f);
  }
  return p;
}

// The CDR of each message, through node.
std::vector<std::string> cdrOf(const ta::test::TempDir& dir, const nlohmann::json& messages) {
  ta::test::writeBagWithNode(dir.path() / "plan.json", messages, {}, "", dir.path());
  std::vector<std::string> out;
  for (std::size_t i = 0; i < messages.size(); ++i)
    out.push_back(ta::test::readBytes(dir.path() / (std::to_string(i) + ".cdr")));
  return out;
}

bool sameBits(float a, float b) {
  return std::memcmp(&a, &b, sizeof a) == 0;
}

}  // namespace

TEST_CASE("PointCloud2 messages of @foxglove/cdr decode to their points in every field layout") {
  ta::test::TempDir dir;
  auto points = somePoints(24);
  points[5] = Eigen::Vector3f::Constant(std::numeric_limits<float>::quiet_NaN());
  struct Case {
    const char* name;
    ta::test::CloudLayout layout;
  };
  std::vector<Case> cases;
  cases.push_back({"packed FLOAT32, little-endian", {}});
  ta::test::CloudLayout f64;
  f64.xyz_type = 8;
  f64.x_offset = 16;
  f64.y_offset = 0;
  f64.z_offset = 8;
  f64.point_step = 32;
  f64.is_bigendian = true;
  f64.big_endian_cdr = true;
  cases.push_back({"FLOAT64 shuffled, big-endian data and CDR", f64});
  ta::test::CloudLayout organised;
  organised.height = 4;
  organised.row_padding = 7;
  organised.point_step = 16;
  organised.intensity = true;
  organised.is_dense = false;
  cases.push_back({"organised 4 rows with row padding, intensity, not dense", organised});
  ta::test::CloudLayout mixed;
  mixed.big_endian_cdr = true;
  mixed.x_offset = 4;
  mixed.y_offset = 8;
  mixed.z_offset = 12;
  mixed.point_step = 20;
  cases.push_back({"little-endian data in big-endian CDR, x at offset 4", mixed});
  nlohmann::json messages = nlohmann::json::array();
  for (std::size_t i = 0; i < cases.size(); ++i) {
    messages.push_back(ta::test::cloudMessage("/points", 1700000000123456789 + std::int64_t(i),
                                              "lidar", points, cases[i].layout,
                                              dir.path() / ("p" + std::to_string(i) + ".bin")));
  }
  const auto cdr = cdrOf(dir, messages);
  for (std::size_t i = 0; i < cases.size(); ++i) {
    CAPTURE(cases[i].name);
    const auto m = ta::bag::decodePointCloud2(cdr[i]);
    INFO((m.ok() ? "" : m.error().message()));
    REQUIRE(m.ok());
    CHECK(m->stamp.ns == 1700000000123456789 + std::int64_t(i));
    CHECK(m->frame_id == "lidar");
    CHECK(m->height == cases[i].layout.height);
    REQUIRE(m->cloud.size() == points.size());
    std::size_t differing = 0;
    for (std::size_t k = 0; k < points.size(); ++k) {
      for (int c = 0; c < 3; ++c) differing += !sameBits(m->cloud.points_s[k][c], points[k][c]);
    }
    CHECK(differing == 0);
    CHECK(m->cloud.hasIntensity() == cases[i].layout.intensity);
    if (m->cloud.hasIntensity()) CHECK(m->cloud.intensity[7] == 7.0f);
  }
}

TEST_CASE("pose and tf messages of @foxglove/cdr decode to their poses and covariances") {
  ta::test::TempDir dir;
  ta::Pose p;
  p.translation_m = {12.5, -3.25, 0.75};
  p.rotation =
      Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d(0.2, 0.3, 0.9).normalized()));
  std::vector<double> cov(36, 0.0);
  for (int i = 0; i < 6; ++i) cov[static_cast<std::size_t>(7 * i)] = 0.01 * (i + 1);
  cov[1] = cov[6] = 0.002;
  const nlohmann::json messages = {
      ta::test::poseMessage("/pose", "geometry_msgs/msg/PoseStamped", 5000000001, p),
      ta::test::poseMessage("/pose", "geometry_msgs/msg/PoseWithCovarianceStamped", 5000000002, p,
                            cov),
      ta::test::poseMessage("/odom", "nav_msgs/msg/Odometry", 5000000003, p, cov),
      ta::test::tfMessage("/tf", 5000000004, "map", "base_link", p)};
  const auto cdr = cdrOf(dir, messages);
  for (std::size_t i = 0; i < 3; ++i) {
    CAPTURE(i);
    const auto t = ta::bag::decodePoseMessage(messages[i].at("type").get<std::string>(), cdr[i]);
    INFO((t.ok() ? "" : t.error().message()));
    REQUIRE(t.ok());
    CHECK(t->stamp.ns == 5000000001 + std::int64_t(i));
    CHECK(t->frame_id == "map");
    CHECK(t->T_parent_child.translation_m == p.translation_m);
    CHECK(t->T_parent_child.rotation.coeffs() == p.rotation.coeffs());
    CHECK(t->T_parent_child.covariance.has_value() == (i > 0));
    if (i > 0) {
      CHECK((*t->T_parent_child.covariance)(0, 1) == 0.002);
      CHECK((*t->T_parent_child.covariance)(5, 5) == 0.06);
    }
  }
  const auto tf = ta::bag::decodeTfMessage(cdr[3]);
  REQUIRE(tf.ok());
  REQUIRE(tf->size() == 1);
  CHECK((*tf)[0].child_frame_id == "base_link");
  CHECK((*tf)[0].T_parent_child.translation_m == p.translation_m);
  CHECK(ta::bag::decodePoseMessage("sensor_msgs/msg/Imu", cdr[0]).error().code ==
        ta::ErrorCode::kUnsupported);
}

TEST_CASE("a damaged PointCloud2 is refused with an error naming its field, never read past") {
  ta::test::TempDir dir;
  const auto points = somePoints(10);
  ta::test::CloudLayout layout;
  const auto cdr =
      cdrOf(dir, nlohmann::json::array({ta::test::cloudMessage("/points", 1, "lidar", points,
                                                               layout, dir.path() / "p.bin")}))[0];
  REQUIRE(ta::bag::decodePointCloud2(cdr).ok());
  // Every cut short of the whole message: an error with a field, never a crash.
  for (std::size_t n = 0; n < cdr.size(); ++n) {
    CAPTURE(n);
    const auto cut = ta::bag::decodePointCloud2(std::string_view(cdr).substr(0, n));
    REQUIRE_FALSE(cut.ok());
    CHECK_FALSE(cut.error().where.empty());
  }
  // Offsets into the CDR (after the 4-byte header): stamp 8, frame_id "lidar" (4 + 6),
  // pad to 20, height 20, width 24, field count 28, field "x" at 32.
  auto patched = [&](std::size_t at, std::uint32_t v) {
    std::string b = cdr;
    std::memcpy(b.data() + 4 + at, &v, 4);
    return ta::bag::decodePointCloud2(b);
  };
  const auto width = patched(24, 1000000);
  REQUIRE_FALSE(width.ok());
  CHECK(width.error().where == "PointCloud2.data");
  const auto fields = patched(28, 0x7fffffff);
  REQUIRE_FALSE(fields.ok());
  CHECK(fields.error().where == "PointCloud2.fields");
  const auto name = patched(32, 0xfffffff0u);
  REQUIRE_FALSE(name.ok());
  CHECK(name.error().where == "PointCloud2.fields.name");
  // x's offset (after its 2-byte name and padding: 32 + 4 + 2 -> 40).
  const auto offset = patched(40, 11);
  REQUIRE_FALSE(offset.ok());
  CHECK_THAT(offset.error().message(),
             Catch::Contains("fields[0].offset") && Catch::Contains("point_step"));
  std::string wrong_kind = cdr;
  wrong_kind[1] = 0x07;  // XCDR2
  CHECK(ta::bag::decodePointCloud2(wrong_kind).error().code == ta::ErrorCode::kUnsupported);
  std::string int16 = cdr;
  int16[4 + 44] = 3;  // x's datatype: INT16
  const auto type = ta::bag::decodePointCloud2(int16);
  REQUIRE_FALSE(type.ok());
  CHECK(type.error().code == ta::ErrorCode::kUnsupported);
  CHECK(type.error().where == "PointCloud2.fields[0].datatype");
}

TEST_CASE("a PointCloud2 of width 0 and four billion rows decodes at once to no points") {
  ta::test::TempDir dir;
  const auto cdr =
      cdrOf(dir, nlohmann::json::array({ta::test::cloudMessage("/points", 1, "lidar", somePoints(3),
                                                               {}, dir.path() / "p.bin")}));
  std::string b = cdr[0];
  const std::uint32_t height = 0xffffffffu, width = 0;
  // height at CDR offset 20, width at 24 (after the 4-byte header).
  std::memcpy(b.data() + 4 + 20, &height, 4);
  std::memcpy(b.data() + 4 + 24, &width, 4);
  const auto m = ta::bag::decodePointCloud2(b);
  REQUIRE(m.ok());
  CHECK(m->cloud.size() == 0);
  CHECK(m->height == height);
}

TEST_CASE(
    "a PointCloud2's packed rgb or rgba (FLOAT32 or UINT32, either byte order) decodes to 8-bit "
    "colour, alpha dropped, and another colour type is refused naming the field") {
  ta::test::TempDir dir;
  const auto points = somePoints(12);
  struct Case {
    const char* name;
    ta::test::CloudLayout layout;
  };
  std::vector<Case> cases;
  ta::test::CloudLayout rgb_float;
  rgb_float.rgb_name = "rgb";
  rgb_float.rgb_type = 7;
  rgb_float.point_step = 16;
  cases.push_back({"rgb FLOAT32, little-endian", rgb_float});
  ta::test::CloudLayout rgba_big = rgb_float;
  rgba_big.rgb_name = "rgba";
  rgba_big.rgb_type = 6;
  rgba_big.is_bigendian = true;
  rgba_big.big_endian_cdr = true;
  cases.push_back({"rgba UINT32, big-endian", rgba_big});
  ta::test::CloudLayout with_intensity = rgb_float;
  with_intensity.intensity = true;
  with_intensity.intensity_offset = 16;
  with_intensity.point_step = 20;
  cases.push_back({"rgb FLOAT32 beside an intensity", with_intensity});
  nlohmann::json messages = nlohmann::json::array();
  for (std::size_t i = 0; i < cases.size(); ++i) {
    messages.push_back(ta::test::cloudMessage("/points", 1 + std::int64_t(i), "lidar", points,
                                              cases[i].layout,
                                              dir.path() / ("p" + std::to_string(i) + ".bin")));
  }
  const auto cdr = cdrOf(dir, messages);
  for (std::size_t i = 0; i < cases.size(); ++i) {
    CAPTURE(cases[i].name);
    const auto m = ta::bag::decodePointCloud2(cdr[i]);
    INFO((m.ok() ? "" : m.error().message()));
    REQUIRE(m.ok());
    REQUIRE(m->cloud.colour.size() == points.size());
    CHECK(m->cloud.colour_bits == 8);
    std::size_t wrong = 0;
    for (std::size_t k = 0; k < points.size(); ++k) {
      const std::uint32_t packed = ta::test::bagPackedRgb(k, false);
      const ta::Rgb want{static_cast<std::uint16_t>(packed >> 16),
                         static_cast<std::uint16_t>((packed >> 8) & 0xff),
                         static_cast<std::uint16_t>(packed & 0xff)};
      wrong += m->cloud.colour[k] != want;
      wrong += !sameBits(m->cloud.points_s[k].x(), points[k].x());
    }
    CHECK(wrong == 0);
    CHECK(m->cloud.hasIntensity() == cases[i].layout.intensity);
  }

  // A colour of uint8 (datatype 2) is not a packed colour.
  ta::test::CloudLayout bytes = rgb_float;
  bytes.rgb_type = 2;
  const auto bad = cdrOf(dir, nlohmann::json::array({ta::test::cloudMessage(
                                  "/points", 9, "lidar", points, bytes, dir.path() / "b.bin")}));
  const auto refused = ta::bag::decodePointCloud2(bad[0]);
  REQUIRE_FALSE(refused.ok());
  CHECK(refused.error().code == ta::ErrorCode::kUnsupported);
  CHECK(refused.error().where == "PointCloud2.fields[3].datatype");
  CHECK_THAT(refused.error().detail, Catch::Contains("'rgb' of type 2"));
}
