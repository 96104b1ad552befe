#include <catch2/catch.hpp>
#include <string>
#include <vector>

#include "support/point_writers.hpp"
#include "support/temp_dir.hpp"
#include "ta/formats/files.hpp"
#include "ta/formats/ply.hpp"
#include "ta/formats/xyz.hpp"

namespace {

using ta::ErrorCode;
using ta::formats::PointFormat;

ta::PointCloud twoPoints() {
  ta::PointCloud cloud;
  cloud.points_s = {{1, 2, 3}, {4, 5, 6}};
  return cloud;
}

std::vector<Eigen::Vector3d> twoPointsD() {
  return {{1, 2, 3}, {4, 5, 6}};
}

void put(const std::filesystem::path& path, const std::string& bytes) {
  REQUIRE(ta::formats::writeFileBytes(path, bytes).ok());
}

}  // namespace

TEST_CASE("point formats are recognised by their first bytes") {
  using ta::formats::pointFormatFromMagic;
  CHECK(pointFormatFromMagic("ply\r\nformat ascii 1.0\n") == PointFormat::kPly);
  CHECK(pointFormatFromMagic("# .PCD v0.7\nVERSION 0.7\n") == PointFormat::kPcd);
  CHECK(pointFormatFromMagic(std::string_view("ASTM-E57\0\0", 10)) == PointFormat::kE57);
  ta::test::LasLayout layout;
  std::string las = ta::test::writeLas(twoPointsD(), {}, layout);
  CHECK(pointFormatFromMagic(las) == PointFormat::kLas);
  las[ta::test::kLasPointFormatAt] = static_cast<char>(0x80);
  CHECK(pointFormatFromMagic(las) == PointFormat::kLaz);
  CHECK_FALSE(pointFormatFromMagic("1 2 3\n").has_value());
}

TEST_CASE("a point file's bytes say its format whatever its name") {
  const ta::test::TempDir dir;
  ta::test::PcdLayout pcd;
  put(dir.path() / "scan.ply", ta::test::writePcd(twoPointsD(), {}, pcd));
  put(dir.path() / "scan.txt",
      ta::formats::writePly(twoPoints(), ta::formats::PlyEncoding::kBinaryLittleEndian));
  put(dir.path() / "scan.dat", ta::test::writeLas(twoPointsD(), {}, ta::test::LasLayout{}));
  const auto as_pcd = ta::formats::readPointFile(dir.path() / "scan.ply", std::nullopt);
  REQUIRE(as_pcd.ok());
  CHECK(as_pcd->format == PointFormat::kPcd);
  CHECK(as_pcd->T_WS.has_value());
  const auto as_ply = ta::formats::readPointFile(dir.path() / "scan.txt", std::nullopt);
  REQUIRE(as_ply.ok());
  CHECK(as_ply->format == PointFormat::kPly);
  CHECK(as_ply->cloud.points_s[1].z() == 6.0f);
  const auto as_las = ta::formats::readPointFile(dir.path() / "scan.dat", ta::Pose::identity());
  REQUIRE(as_las.ok());
  CHECK(as_las->format == PointFormat::kLas);
  CHECK(as_las->cloud.points_s[1].y() == Approx(5.0f).margin(1e-4));
  CHECK_FALSE(as_las->T_WS.has_value());
}

TEST_CASE("a LAS file without a pose is refused, naming the file and the sidecar") {
  const ta::test::TempDir dir;
  put(dir.path() / "scan.las", ta::test::writeLas(twoPointsD(), {}, ta::test::LasLayout{}));
  const auto read = ta::formats::readPointFile(dir.path() / "scan.las", std::nullopt);
  REQUIRE_FALSE(read.ok());
  CHECK(read.error().code == ErrorCode::kInvalid);
  CHECK(read.error().where == (dir.path() / "scan.las").string() + ": las");
  CHECK_THAT(read.error().detail, Catch::Contains("sidecar"));
}

TEST_CASE("LAZ and E57 files are refused as unsupported, naming the format and a conversion") {
  const ta::test::TempDir dir;
  std::string laz = ta::test::writeLas(twoPointsD(), {}, ta::test::LasLayout{});
  laz[ta::test::kLasPointFormatAt] = static_cast<char>(0x83);
  put(dir.path() / "scan.laz", laz);
  put(dir.path() / "scan.e57", std::string("ASTM-E57\0\0\0\0", 12));
  const auto l = ta::formats::readPointFile(dir.path() / "scan.laz", ta::Pose::identity());
  REQUIRE_FALSE(l.ok());
  CHECK(l.error().code == ErrorCode::kUnsupported);
  CHECK(l.error().where == (dir.path() / "scan.laz").string() + ": laz");
  CHECK_THAT(l.error().detail, Catch::Contains("LAZ") && Catch::Contains("pdal translate"));
  const auto e = ta::formats::readPointFile(dir.path() / "scan.e57", ta::Pose::identity());
  REQUIRE_FALSE(e.ok());
  CHECK(e.error().code == ErrorCode::kUnsupported);
  CHECK_THAT(e.error().detail, Catch::Contains("E57") && Catch::Contains("convert it"));
}

TEST_CASE(
    "a file named for a format with magic but without its header is refused, naming the file") {
  const ta::test::TempDir dir;
  put(dir.path() / "scan.pcd", "1 2 3\n");
  const auto read = ta::formats::readPointFile(dir.path() / "scan.pcd", std::nullopt);
  REQUIRE_FALSE(read.ok());
  CHECK(read.error().code == ErrorCode::kInvalid);
  CHECK(read.error().where == (dir.path() / "scan.pcd").string());
  CHECK_THAT(read.error().detail, Catch::Contains("named as PCD"));
}

TEST_CASE("a malformed PCD file's error names the file and the line") {
  const ta::test::TempDir dir;
  put(dir.path() / "bad.pcd", "VERSION 0.7\nFIELDS x y z\nSIZE 4 4\n");
  const auto read = ta::formats::readPointFile(dir.path() / "bad.pcd", std::nullopt);
  REQUIRE_FALSE(read.ok());
  CHECK(read.error().where == (dir.path() / "bad.pcd").string() + ": pcd: line 3");
}
