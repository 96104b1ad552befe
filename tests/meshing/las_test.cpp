#include "ta/formats/las.hpp"

#include <Eigen/Geometry>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <string>
#include <vector>

#include "sim/site_fixture.hpp"
#include "support/point_writers.hpp"

namespace {

using ta::Pose;
using ta::formats::readLas;
using ta::test::LasLayout;
using ta::test::writeLas;

const ta::Scan& lasSimScan() {
  static const ta::Scan scan = ta::test::simulatedScan(24.0, 15.0, 0.0, 0.0, 1500);
  return scan;
}

std::vector<Eigen::Vector3d> lasInSite(const ta::Scan& scan) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : scan.cloud.points_s) out.push_back(scan.meta.T_WS.apply(p.cast<double>()));
  return out;
}

// A valid LAS 1.4 file of three points, for the rejection tests to spoil.
std::string lasOfThreePoints(int minor = 4, int format = 6) {
  LasLayout layout;
  layout.minor = minor;
  layout.format = format;
  return writeLas({{1, 2, 3}, {4, 5, 6}, {7, 8, 9}}, {}, layout);
}

ta::Error lasRejected(const std::string& bytes, ta::ErrorCode code = ta::ErrorCode::kInvalid) {
  const auto read = readLas(bytes, Pose::identity());
  REQUIRE_FALSE(read.ok());
  CHECK(read.error().code == code);
  return read.error();
}

}  // namespace

TEST_CASE(
    "a simulator scan written as LAS 1.2-1.4 in each point format reads back within its scale") {
  const ta::Scan& scan = lasSimScan();
  const std::vector<Eigen::Vector3d> points_w = lasInSite(scan);
  std::vector<std::uint16_t> intensity;
  for (std::size_t i = 0; i < points_w.size(); ++i)
    intensity.push_back(static_cast<std::uint16_t>(i * 37));
  for (int minor = 2; minor <= 4; ++minor) {
    for (int format = 0; format <= 10; ++format) {
      if ((format >= 6 && minor < 4) || ((format == 4 || format == 5) && minor < 3)) continue;
      CAPTURE(minor, format);
      LasLayout layout;
      layout.minor = minor;
      layout.format = format;
      layout.extra_bytes = format % 3;
      // Offsets near the site's coordinates, as survey files have them.
      layout.offset = scan.meta.T_WS.translation_m.array().round();
      const auto read = readLas(writeLas(points_w, intensity, layout), scan.meta.T_WS);
      REQUIRE(read.ok());
      REQUIRE(read->size() == scan.cloud.size());
      double worst = 0;
      for (std::size_t i = 0; i < scan.cloud.size(); ++i)
        worst = std::max(worst, (read->points_s[i] - scan.cloud.points_s[i]).cast<double>().norm());
      // Half a scale step per axis, and a float's rounding at 50 m.
      CHECK(worst <= 0.5e-4 * std::sqrt(3.0) + 1e-5);
      CHECK(read->intensity[7] == 7 * 37);
    }
  }
}

TEST_CASE("LAS scale and offset are applied before the pose's inverse") {
  LasLayout layout;
  layout.scale = {0.01, 0.02, 0.5};
  layout.offset = {500000, 4000000, 100};
  layout.with_vlr = false;
  Pose T_WS;
  T_WS.translation_m = {500010, 4000020, 101};
  T_WS.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(M_PI / 2, Eigen::Vector3d::UnitZ()));
  const auto read = readLas(writeLas({{500011, 4000020.04, 103.5}}, {}, layout), T_WS);
  REQUIRE(read.ok());
  REQUIRE(read->size() == 1);
  // W offset (1, 0.04, 2.5) seen from a sensor turned 90 degrees left.
  CHECK(read->points_s[0].x() == Approx(0.04).margin(1e-6));
  CHECK(read->points_s[0].y() == Approx(-1.0).margin(1e-6));
  CHECK(read->points_s[0].z() == Approx(2.5).margin(1e-6));
}

TEST_CASE("readLas refuses bytes that do not open with LASF") {
  CHECK(lasRejected("LASX" + lasOfThreePoints().substr(4)).where == "las: byte 0");
}

TEST_CASE("readLas refuses a file shorter than its header") {
  const auto e = lasRejected(lasOfThreePoints().substr(0, 200));
  CHECK_THAT(e.detail, Catch::Contains("shorter than a LAS header"));
}

TEST_CASE("readLas refuses LAS 1.1 as an unsupported version and 2.0 as none") {
  std::string old = lasOfThreePoints(2, 0);
  old[25] = 1;
  CHECK_THAT(lasRejected(old, ta::ErrorCode::kUnsupported).detail,
             Catch::Contains("LAS version 1.1"));
  old[24] = 2;
  old[25] = 0;
  CHECK_THAT(lasRejected(old).detail, Catch::Contains("LAS version 2.0 does not exist"));
}

TEST_CASE("readLas refuses LAZ's compressed point formats, naming a conversion") {
  std::string laz = lasOfThreePoints(2, 1);
  laz[ta::test::kLasPointFormatAt] = static_cast<char>(0x81);
  CHECK(ta::formats::isLaz(laz));
  const auto e = lasRejected(laz, ta::ErrorCode::kUnsupported);
  CHECK(e.where == "las: byte 104");
  CHECK_THAT(e.detail, Catch::Contains("convert it to LAS") && Catch::Contains("las2las"));
}

TEST_CASE("readLas refuses point format 11") {
  std::string las = lasOfThreePoints();
  las[ta::test::kLasPointFormatAt] = 11;
  CHECK_THAT(lasRejected(las).detail, Catch::Contains("point data format 11 (0-10 are defined)"));
}

TEST_CASE("readLas refuses point format 6 in a LAS 1.2 file") {
  std::string las = lasOfThreePoints(2, 0);
  las[ta::test::kLasPointFormatAt] = 6;
  CHECK_THAT(lasRejected(las).detail, Catch::Contains("does not exist in LAS 1.2"));
}

TEST_CASE("readLas refuses a 1.4 header size smaller than 375") {
  std::string las = lasOfThreePoints();
  ta::test::putLe<std::uint16_t>(las, 94, 227);
  const auto e = lasRejected(las);
  CHECK(e.where == "las: byte 94");
  CHECK_THAT(e.detail, Catch::Contains("less than LAS 1.4's 375"));
}

TEST_CASE("readLas refuses an offset to point data inside the header or past the file") {
  std::string las = lasOfThreePoints();
  ta::test::putLe<std::uint32_t>(las, ta::test::kLasOffsetToPointsAt, 100);
  CHECK(lasRejected(las).where == "las: byte 96");
  ta::test::putLe<std::uint32_t>(las, ta::test::kLasOffsetToPointsAt, 1u << 30);
  CHECK_THAT(lasRejected(las).detail, Catch::Contains("outside the file"));
}

TEST_CASE("readLas refuses a point record shorter than its format's") {
  std::string las = lasOfThreePoints(3, 5);
  ta::test::putLe<std::uint16_t>(las, ta::test::kLasRecordLengthAt, 62);
  CHECK_THAT(lasRejected(las).detail,
             Catch::Contains("point record length 62 is shorter than format 5's 63 bytes"));
}

TEST_CASE("readLas refuses a file with fewer points than declared, naming the byte") {
  const std::string las = lasOfThreePoints(2, 0);
  const auto e = lasRejected(las.substr(0, las.size() - 5));
  CHECK(e.where == "las: byte " + std::to_string(las.size() - 20));
  CHECK_THAT(e.detail, Catch::Contains("3 points declared, data ends after 2"));
}

TEST_CASE("readLas refuses a huge point count before allocating") {
  std::string las = lasOfThreePoints();
  ta::test::putLe<std::uint64_t>(las, 247, std::uint64_t{1} << 62);
  CHECK_THAT(lasRejected(las).detail, Catch::Contains("data ends after 3"));
}

TEST_CASE("readLas refuses a 1.4 legacy point count that differs from the point count") {
  std::string las = lasOfThreePoints(4, 1);
  ta::test::putLe<std::uint32_t>(las, ta::test::kLasLegacyCountAt, 2);
  const auto e = lasRejected(las);
  CHECK(e.where == "las: byte 107");
  CHECK_THAT(e.detail, Catch::Contains("legacy point count 2 differs from the point count 3"));
}

TEST_CASE("readLas refuses a zero scale factor") {
  std::string las = lasOfThreePoints();
  ta::test::putLe<double>(las, ta::test::kLasScaleAt + 8, 0.0);
  const auto e = lasRejected(las);
  CHECK(e.where == "las: byte 139");
  CHECK_THAT(e.detail, Catch::Contains("y scale factor is zero"));
}

TEST_CASE("readLas refuses an offset that is not finite") {
  std::string las = lasOfThreePoints();
  ta::test::putLe<double>(las, 171, std::nan(""));
  CHECK_THAT(lasRejected(las).detail, Catch::Contains("z offset is not finite"));
}

TEST_CASE(
    "LAS colour reads back at 16 bits in point formats 2, 3, 5, 7, 8 and 10, and the other formats "
    "have none") {
  const ta::Scan& scan = lasSimScan();
  const std::vector<Eigen::Vector3d> points_w = lasInSite(scan);
  std::vector<ta::Rgb> rgb;
  for (std::size_t i = 0; i < points_w.size(); ++i) {
    rgb.push_back({static_cast<std::uint16_t>(i * 257), static_cast<std::uint16_t>(65535 - i),
                   static_cast<std::uint16_t>((i * 7919) % 65536)});
  }
  for (int format = 0; format <= 10; ++format) {
    CAPTURE(format);
    LasLayout layout;
    layout.minor = 4;
    layout.format = format;
    layout.extra_bytes = 2;
    const auto read = readLas(writeLas(points_w, {}, layout, rgb), scan.meta.T_WS);
    REQUIRE(read.ok());
    const bool coloured =
        format == 2 || format == 3 || format == 5 || format == 7 || format == 8 || format == 10;
    CHECK(read->hasColour() == coloured);
    if (!coloured) continue;
    CHECK(read->colour_bits == 16);
    CHECK(read->colour == rgb);
  }
}
