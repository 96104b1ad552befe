#include "ta/formats/xyz.hpp"

#include <bit>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <limits>
#include <numbers>
#include <random>
#include <string>

#include "support/same_bits.hpp"
#include "ta/formats/files.hpp"
#include "ta/formats/ply.hpp"

namespace {

using ta::PointCloud;

using ta::test::sameBits;

ta::Error xyzError(const std::string& text) {
  auto r = ta::formats::readXyz(text);
  REQUIRE_FALSE(r.ok());
  CHECK(r.error().code == ta::ErrorCode::kInvalid);
  return std::move(r).takeError();
}

ta::Error gtError(const std::string& text) {
  auto r = ta::formats::readCsaPose(text);
  REQUIRE_FALSE(r.ok());
  CHECK(r.error().code == ta::ErrorCode::kInvalid);
  return std::move(r).takeError();
}

// A fresh directory under the system temp dir, removed at scope exit.
struct TempDir {
  std::filesystem::path path;
  TempDir() {
    std::random_device rd;
    path = std::filesystem::temp_directory_path() /
           ("ta_point_io_test_" + std::to_string(rd()) + std::to_string(rd()));
    std::filesystem::create_directories(path);
  }
  ~TempDir() {
    std::error_code ec;
    std::filesystem::remove_all(path, ec);
  }
};

}  // namespace

TEST_CASE("XYZ round trips keep every float bit-exact with and without intensity") {
  const bool with_intensity = GENERATE(false, true);
  CAPTURE(with_intensity);
  PointCloud in;
  std::mt19937 rng(42);
  std::uniform_int_distribution<std::uint32_t> bits;
  for (int i = 0; i < 2000; ++i) {
    // Random finite bit patterns cover every exponent and denormals.
    float v[4];
    for (float& f : v) {
      do {
        f = std::bit_cast<float>(bits(rng));
      } while (!std::isfinite(f));
    }
    in.points_s.emplace_back(v[0], v[1], v[2]);
    if (with_intensity) in.intensity.push_back(v[3]);
  }
  in.points_s.emplace_back(0.1f, -0.0f, std::numeric_limits<float>::max());
  if (with_intensity) in.intensity.push_back(std::numeric_limits<float>::denorm_min());

  const std::string text = ta::formats::writeXyz(in);
  const auto out = ta::formats::readXyz(text);
  REQUIRE(out.ok());
  REQUIRE(out->size() == in.size());
  REQUIRE(out->hasIntensity() == with_intensity);
  for (std::size_t i = 0; i < in.size(); ++i) {
    for (int k = 0; k < 3; ++k) CHECK(sameBits(out->points_s[i][k], in.points_s[i][k]));
    if (with_intensity) CHECK(sameBits(out->intensity[i], in.intensity[i]));
  }
  CHECK(text == ta::formats::writeXyz(in));
}

TEST_CASE("writeXyz writes one shortest-form point per line") {
  PointCloud cloud;
  cloud.points_s.emplace_back(1.0f, -2.5f, 0.1f);
  cloud.points_s.emplace_back(3.0f, 4.0f, 5.0f);
  CHECK(ta::formats::writeXyz(cloud) == "1 -2.5 0.1\n3 4 5\n");
  cloud.intensity = {0.5f, 7.0f};
  CHECK(ta::formats::writeXyz(cloud) == "1 -2.5 0.1 0.5\n3 4 5 7\n");
}

TEST_CASE("XYZ accepts commas, mixed separators and CRLF") {
  const auto cloud = ta::formats::readXyz("1,2,3\r\n4, 5 ,6\r\n\t7\t8 9\r\n+10,-11 ,  12e0\n");
  REQUIRE(cloud.ok());
  REQUIRE(cloud->size() == 4);
  CHECK(cloud->points_s[1] == Eigen::Vector3f(4, 5, 6));
  CHECK(cloud->points_s[2] == Eigen::Vector3f(7, 8, 9));
  CHECK(cloud->points_s[3] == Eigen::Vector3f(10, -11, 12));
  CHECK_FALSE(cloud->hasIntensity());
}

TEST_CASE("XYZ skips comments, blank lines and a header line of names") {
  const auto cloud = ta::formats::readXyz(
      "# CSA scan 12\n"
      "\n"
      "X Y Z intensity\n"
      "1 2 3 0.5  # first\n"
      "   \n"
      "# a note\n"
      "4 5 6 0.25\n");
  REQUIRE(cloud.ok());
  REQUIRE(cloud->size() == 2);
  REQUIRE(cloud->hasIntensity());
  CHECK(cloud->points_s[0] == Eigen::Vector3f(1, 2, 3));
  CHECK(cloud->intensity[1] == 0.25f);

  const auto csv = ta::formats::readXyz("x,y,z\n1,2,3\n");
  REQUIRE(csv.ok());
  CHECK(csv->size() == 1);
}

TEST_CASE("XYZ ignores columns past the fourth") {
  const auto cloud = ta::formats::readXyz("1 2 3 4 5 6 label\n7 8 9 10 rock\n");
  REQUIRE(cloud.ok());
  REQUIRE(cloud->size() == 2);
  CHECK(cloud->intensity[1] == 10.0f);
}

TEST_CASE("XYZ passes nan and inf in the data through for the crop stage") {
  const auto cloud = ta::formats::readXyz("nan 1 2\ninf -inf 3\nNaN INF -Infinity\n");
  REQUIRE(cloud.ok());
  REQUIRE(cloud->size() == 3);
  CHECK(std::isnan(cloud->points_s[0].x()));
  CHECK(cloud->points_s[1].y() == -std::numeric_limits<float>::infinity());
  CHECK(std::isinf(cloud->points_s[2].z()));
}

TEST_CASE("XYZ rejects a non-number token naming the line") {
  const ta::Error e = xyzError("1 2 3\n4 5 6\n# note\n7 eight 9\n");
  CHECK(e.where == "xyz: line 4");
  CHECK(e.detail == "'eight' is not a number");
  // A header that mixes names and numbers is data with a bad token.
  CHECK(xyzError("x 2 3\n").where == "xyz: line 1");
  // Only the first line may be a header.
  CHECK(xyzError("x y z\n1 2 3\nx y z\n").where == "xyz: line 3");
}

TEST_CASE("XYZ rejects a line with fewer than three numbers naming the line") {
  const ta::Error e = xyzError("1 2 3\n\n4 5\n");
  CHECK(e.where == "xyz: line 3");
  CHECK(e.detail == "line has 2 numbers, need x y z");
  CHECK(xyzError("1,2,3\n7  # z is missing\n").detail == "line has 1 number, need x y z");
}

TEST_CASE("XYZ rejects an intensity column that comes and goes") {
  const ta::Error missing = xyzError("1 2 3 0.5\n4 5 6 0.5\n7 8 9\n");
  CHECK(missing.where == "xyz: line 3");
  CHECK(missing.detail == "no intensity column, but line 1 has one");
  const ta::Error extra = xyzError("# c\n1 2 3\n4 5 6 0.5\n");
  CHECK(extra.where == "xyz: line 3");
  CHECK(extra.detail == "intensity column, but line 2 has none");
}

TEST_CASE("XYZ text without a point is an error") {
  for (const char* text : {"", "\n\n", "# only a comment\n", "x y z\n", "x,y,z\n# nothing\n"}) {
    CAPTURE(text);
    const ta::Error e = xyzError(text);
    CHECK(e.where == "xyz");
    CHECK(e.detail == "no points");
  }
}

// ---------------------------------------------------------------------------
// CSA .gt poses

TEST_CASE("a CSA .gt matrix becomes a pose with its rotation and translation") {
  // 90 degrees about z, then a translation.
  const auto pose = ta::formats::readCsaPose(
      "# T_WS of scan 3\n"
      "0 -1 0 10.5\n"
      "1  0 0 -2\n"
      "0  0 1 0.25  # z\n"
      "0  0 0 1\n");
  REQUIRE(pose.ok());
  CHECK(pose->translation_m.isApprox(Eigen::Vector3d(10.5, -2, 0.25)));
  const Eigen::Quaterniond expected(
      Eigen::AngleAxisd(std::numbers::pi / 2, Eigen::Vector3d::UnitZ()));
  CHECK(pose->rotation.angularDistance(expected) < 1e-12);
  CHECK(std::abs(pose->rotation.norm() - 1.0) < 1e-12);
  CHECK(pose->apply(Eigen::Vector3d(1, 0, 0)).isApprox(Eigen::Vector3d(10.5, -1, 0.25)));
  CHECK(ta::validatePose(*pose).ok());

  // Commas, one line, and a rotation that is orthonormal only to 1e-5.
  const Eigen::Matrix3d R =
      Eigen::AngleAxisd(0.3, Eigen::Vector3d(1, 2, 3).normalized()).toRotationMatrix();
  std::string text;
  for (int r = 0; r < 3; ++r) {
    for (int c = 0; c < 3; ++c) text += std::to_string(R(r, c) + (r == c ? 4e-6 : 0.0)) + ",";
    text += std::to_string(r + 1) + ",";
  }
  text += "0,0,0,1";
  const auto noisy = ta::formats::readCsaPose(text);
  REQUIRE(noisy.ok());
  CHECK(noisy->rotation.angularDistance(Eigen::Quaterniond(R)) < 1e-4);
  CHECK(std::abs(noisy->rotation.norm() - 1.0) < 1e-12);
  CHECK(noisy->translation_m == Eigen::Vector3d(1, 2, 3));
}

TEST_CASE("a CSA .gt matrix with a bad last row is rejected") {
  const ta::Error e = gtError("1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0.1 1\n");
  CHECK(e.where == "gt: line 4");
  CHECK_THAT(e.detail, Catch::StartsWith("last row is 0 0 0.1 1"));
  CHECK(gtError("1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 2\n").where == "gt: line 4");
}

TEST_CASE("a CSA .gt matrix whose rotation is not orthonormal is rejected") {
  CHECK_THAT(gtError("1 0 0 0\n0 1.001 0 0\n0 0 1 0\n0 0 0 1\n").detail,
             Catch::StartsWith("rotation is not orthonormal"));
  CHECK_THAT(gtError("1 0.5 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n").detail,
             Catch::StartsWith("rotation is not orthonormal"));
  CHECK_THAT(gtError("1 0 0 0\n0 1 0 0\n0 0 -1 0\n0 0 0 1\n").detail,
             Catch::StartsWith("rotation is a reflection"));
}

// Found by fuzz_csa_pose (fuzz/corpus/fuzz_csa_pose/translation_past_site_bound.gt):
// a translation of 1e55 m was read as a pose that every later stage refuses.
TEST_CASE("a CSA .gt translation beyond the site's bound is rejected naming its line") {
  const ta::Error e = gtError("1 0 0 0\n0 1 0 0\n0 0 1 1.1e55\n0 0 0 1\n");
  CHECK(e.code == ta::ErrorCode::kInvalid);
  CHECK(e.where == "gt: line 3");
  CHECK_THAT(e.detail, Catch::Contains("beyond the site's bound"));
  CHECK(gtError("1 0 0 -1.0000001e7\n0 1 0 0\n0 0 1 0\n0 0 0 1\n").where == "gt: line 1");
  CHECK(ta::formats::readCsaPose("1 0 0 1e7\n0 1 0 -1e7\n0 0 1 0\n0 0 0 1\n").ok());
}

TEST_CASE("a CSA .gt file with the wrong count of numbers or a bad token is rejected") {
  CHECK(gtError("1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0\n").detail ==
        "found 15 numbers; expected 16 (a 4x4 matrix)");
  CHECK(gtError("").detail == "found 0 numbers; expected 16 (a 4x4 matrix)");
  const ta::Error extra = gtError("1 0 0 0\n0 1 0 0\n0 0 1 0\n0 0 0 1\n7\n");
  CHECK(extra.where == "gt: line 5");
  CHECK_THAT(extra.detail, Catch::StartsWith("more than 16 numbers"));
  const ta::Error bad = gtError("1 0 0 0\n0 one 0 0\n0 0 1 0\n0 0 0 1\n");
  CHECK(bad.where == "gt: line 2");
  CHECK(bad.detail == "'one' is not a number");
  CHECK_THAT(gtError("1 0 0 nan\n0 1 0 0\n0 0 1 0\n0 0 0 1\n").detail,
             Catch::StartsWith("non-finite"));
}

// ---------------------------------------------------------------------------
// Files

TEST_CASE("pointFormatFromPath picks the format from a case-insensitive extension") {
  CHECK(ta::formats::pointFormatFromPath("scan.ply").value() == ta::formats::PointFormat::kPly);
  CHECK(ta::formats::pointFormatFromPath("/data/SCAN.PLY").value() ==
        ta::formats::PointFormat::kPly);
  CHECK(ta::formats::pointFormatFromPath("a/b/scan12.xyz").value() ==
        ta::formats::PointFormat::kXyz);
  CHECK(ta::formats::pointFormatFromPath("scan.Csv").value() == ta::formats::PointFormat::kXyz);
  CHECK(ta::formats::pointFormatFromPath("scan.txt").value() == ta::formats::PointFormat::kXyz);
  CHECK(ta::formats::pointFormatFromPath("scan.PCD").value() == ta::formats::PointFormat::kPcd);
  CHECK(ta::formats::pointFormatFromPath("scan.las").value() == ta::formats::PointFormat::kLas);
  CHECK(ta::formats::pointFormatFromPath("scan.laz").value() == ta::formats::PointFormat::kLaz);
  CHECK(ta::formats::pointFormatFromPath("scan.e57").value() == ta::formats::PointFormat::kE57);
  const auto obj = ta::formats::pointFormatFromPath("scan.obj");
  REQUIRE_FALSE(obj.ok());
  CHECK(obj.error().code == ta::ErrorCode::kUnsupported);
  CHECK_THAT(obj.error().detail, Catch::Contains("'.obj'"));
  const auto none = ta::formats::pointFormatFromPath("README");
  REQUIRE_FALSE(none.ok());
  CHECK(none.error().code == ta::ErrorCode::kUnsupported);
}

TEST_CASE("readFileBytes reports a missing file, a directory and a file over the limit") {
  const TempDir dir;
  const auto missing = ta::formats::readFileBytes(dir.path / "nope.ply");
  REQUIRE_FALSE(missing.ok());
  CHECK(missing.error().code == ta::ErrorCode::kIo);
  CHECK(missing.error().where == (dir.path / "nope.ply").string());
  CHECK(missing.error().detail == "cannot open: No such file or directory");

  const auto directory = ta::formats::readFileBytes(dir.path);
  REQUIRE_FALSE(directory.ok());
  CHECK(directory.error().code == ta::ErrorCode::kIo);

  REQUIRE(ta::formats::writeFileBytes(dir.path / "ten.txt", "0123456789").ok());
  const auto big = ta::formats::readFileBytes(dir.path / "ten.txt", 9);
  REQUIRE_FALSE(big.ok());
  CHECK(big.error().code == ta::ErrorCode::kTooLarge);
  REQUIRE(ta::formats::readFileBytes(dir.path / "ten.txt", 10).ok());
}

TEST_CASE("writeFileBytes replaces a file atomically and leaves no temporary behind") {
  const TempDir dir;
  const auto path = dir.path / "scan.ply";
  std::string binary = "first";
  binary += '\0';
  binary += "\xff\n";
  REQUIRE(ta::formats::writeFileBytes(path, binary).ok());
  CHECK(ta::formats::readFileBytes(path).value() == binary);
  REQUIRE(ta::formats::writeFileBytes(path, "second").ok());
  CHECK(ta::formats::readFileBytes(path).value() == "second");
  REQUIRE(ta::formats::writeFileBytes(path, "").ok());
  CHECK(ta::formats::readFileBytes(path).value().empty());
  std::size_t entries = 0;
  for (const auto& entry : std::filesystem::directory_iterator(dir.path)) {
    (void)entry;
    ++entries;
  }
  CHECK(entries == 1);

  const auto no_dir = ta::formats::writeFileBytes(dir.path / "missing" / "scan.ply", "x");
  REQUIRE_FALSE(no_dir.ok());
  CHECK(no_dir.error().code == ta::ErrorCode::kIo);
  CHECK_THAT(no_dir.error().detail, Catch::Contains("No such file or directory"));
}

TEST_CASE("readPointFile reads PLY and XYZ files by extension and names the file in errors") {
  const TempDir dir;
  PointCloud cloud;
  cloud.points_s.emplace_back(1.5f, 2.5f, 3.5f);
  cloud.intensity.push_back(0.5f);
  REQUIRE(ta::formats::writeFileBytes(
              dir.path / "a.PLY",
              ta::formats::writePly(cloud, ta::formats::PlyEncoding::kBinaryBigEndian))
              .ok());
  REQUIRE(ta::formats::writeFileBytes(dir.path / "a.xyz", ta::formats::writeXyz(cloud)).ok());
  for (const char* name : {"a.PLY", "a.xyz"}) {
    CAPTURE(name);
    const auto read = ta::formats::readPointFile(dir.path / name);
    REQUIRE(read.ok());
    REQUIRE(read->size() == 1);
    CHECK(read->points_s[0] == cloud.points_s[0]);
    CHECK(read->intensity == cloud.intensity);
  }
  REQUIRE(ta::formats::writeFileBytes(dir.path / "bad.csv", "1 2 3\n4 x 6\n").ok());
  const auto bad = ta::formats::readPointFile(dir.path / "bad.csv");
  REQUIRE_FALSE(bad.ok());
  CHECK(bad.error().where == (dir.path / "bad.csv").string() + ": xyz: line 2");
  REQUIRE(ta::formats::writeFileBytes(dir.path / "a.las", "1 2 3\n").ok());
  CHECK(ta::formats::readPointFile(dir.path / "a.las").error().code == ta::ErrorCode::kInvalid);
  REQUIRE(ta::formats::writeFileBytes(dir.path / "a.obj", "1 2 3\n").ok());
  CHECK(ta::formats::readPointFile(dir.path / "a.obj").error().code == ta::ErrorCode::kUnsupported);
  CHECK(ta::formats::readPointFile(dir.path / "gone.ply").error().code == ta::ErrorCode::kIo);
}
