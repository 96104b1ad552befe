#include "ta/formats/pcd.hpp"

#include <Eigen/Geometry>
#include <algorithm>
#include <catch2/catch.hpp>
#include <cmath>
#include <cstdint>
#include <filesystem>
#include <string>
#include <vector>

#include "sim/site_fixture.hpp"
#include "support/point_writers.hpp"
#include "support/same_bits.hpp"
#include "ta/formats/files.hpp"
#include "ta/formats/lzf.hpp"
#include "ta/formats/ply.hpp"

namespace {

using ta::Pose;
using ta::formats::readPcd;
using ta::test::PcdData;
using ta::test::PcdLayout;
using ta::test::writePcd;

constexpr PcdData kPcdEncodings[] = {PcdData::kAscii, PcdData::kBinary, PcdData::kBinaryCompressed};

const char* pcdEncodingName(PcdData d) {
  switch (d) {
    case PcdData::kAscii:
      return "ascii";
    case PcdData::kBinary:
      return "binary";
    case PcdData::kBinaryCompressed:
      return "binary_compressed";
  }
  return "?";
}

// A small simulator scan, made once: its points in S and its pose.
const ta::Scan& pcdSimScan() {
  static const ta::Scan scan = ta::test::simulatedScan(4.0, 8.0, 20.0, 0.0, 1500);
  return scan;
}

std::vector<Eigen::Vector3d> pcdInFrame(const ta::PointCloud& cloud, const Pose& T_FS) {
  std::vector<Eigen::Vector3d> out;
  for (const auto& p : cloud.points_s) out.push_back(T_FS.apply(p.cast<double>()));
  return out;
}

// A binary PCD header with the given lines between FIELDS and DATA.
std::string pcdHeader(const std::string& lines, const std::string& data = "binary") {
  return "VERSION 0.7\n" + lines + "DATA " + data + "\n";
}
const std::string kPcdXyzFields = "FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\n";

ta::Error pcdRejected(const std::string& bytes) {
  const auto read = readPcd(bytes);
  REQUIRE_FALSE(read.ok());
  CHECK(read.error().code == ta::ErrorCode::kInvalid);
  return read.error();
}

}  // namespace

TEST_CASE("a simulator scan written as PCD in each encoding reads back bit for bit") {
  const ta::Scan& scan = pcdSimScan();
  // The simulator gives no intensity; a ramp stands in for one.
  std::vector<float> intensity;
  for (std::size_t i = 0; i < scan.cloud.size(); ++i)
    intensity.push_back(0.001f * static_cast<float>(i));
  for (const PcdData data : kPcdEncodings) {
    CAPTURE(pcdEncodingName(data));
    PcdLayout layout;
    layout.data = data;
    layout.fields.push_back({"intensity"});
    const auto read =
        readPcd(writePcd(pcdInFrame(scan.cloud, Pose::identity()), intensity, layout));
    REQUIRE(read.ok());
    REQUIRE(read->cloud.size() == scan.cloud.size());
    REQUIRE(read->cloud.intensity.size() == scan.cloud.size());
    std::size_t differing = 0;
    for (std::size_t i = 0; i < scan.cloud.size(); ++i) {
      for (int k = 0; k < 3; ++k) {
        if (!ta::test::sameBits(read->cloud.points_s[i][k], scan.cloud.points_s[i][k])) ++differing;
      }
      if (!ta::test::sameBits(read->cloud.intensity[i], intensity[i])) ++differing;
    }
    CHECK(differing == 0);
    CHECK(read->viewpoint.translation_m == Eigen::Vector3d::Zero());
  }
}

TEST_CASE(
    "PCD points are taken into the sensor frame by VIEWPOINT's inverse, VIEWPOINT is the pose") {
  const ta::Scan& scan = pcdSimScan();
  // The scan's own pose as VIEWPOINT: the file holds the points in W.
  const Pose& T_WS = scan.meta.T_WS;
  REQUIRE(T_WS.translation_m.norm() > 1.0);
  for (const PcdData data : kPcdEncodings) {
    CAPTURE(pcdEncodingName(data));
    PcdLayout layout;
    layout.data = data;
    layout.viewpoint = T_WS;
    layout.fields = {{"x", 'F', 8}, {"y", 'F', 8}, {"z", 'F', 8}};
    const auto read = readPcd(writePcd(pcdInFrame(scan.cloud, T_WS), {}, layout));
    REQUIRE(read.ok());
    CHECK_FALSE(read->cloud.hasIntensity());
    CHECK(read->viewpoint.translation_m.isApprox(T_WS.translation_m, 1e-15));
    CHECK(read->viewpoint.rotation.isApprox(T_WS.rotation, 1e-12));
    double worst = 0;
    for (std::size_t i = 0; i < scan.cloud.size(); ++i) {
      worst = std::max(worst, double((read->cloud.points_s[i] - scan.cloud.points_s[i]).norm()));
    }
    // Double precision until the last step: within a float's rounding of a 50 m range.
    CHECK(worst < 1e-5);
  }
}

TEST_CASE(
    "PCD x, y and z of any type and size, among COUNT layouts and skipped fields, read alike") {
  // Integer-valued points, so every type holds them exactly.
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 40; ++i) points.emplace_back(i % 7, 3 + i % 5, -(i % 11) + 20);
  const std::vector<std::vector<ta::test::PcdFieldSpec>> layouts = {
      {{"_", 'U', 1, 3}, {"x", 'I', 1}, {"y", 'U', 2}, {"z", 'F', 8}, {"normal", 'F', 4, 3}},
      {{"x", 'I', 2}, {"rgb", 'U', 4}, {"y", 'I', 4}, {"z", 'U', 8}, {"intensity", 'U', 1}},
      {{"z", 'I', 8}, {"y", 'U', 1}, {"x", 'F', 4, 2}, {"_", 'I', 2, 5}},
  };
  for (std::size_t l = 0; l < layouts.size(); ++l) {
    for (const PcdData data : kPcdEncodings) {
      CAPTURE(l, pcdEncodingName(data));
      PcdLayout layout;
      layout.data = data;
      layout.fields = layouts[l];
      const auto read = readPcd(writePcd(points, {}, layout));
      REQUIRE(read.ok());
      REQUIRE(read->cloud.size() == points.size());
      for (std::size_t i = 0; i < points.size(); ++i)
        REQUIRE(read->cloud.points_s[i] == points[i].cast<float>());
      CHECK(read->cloud.hasIntensity() == (l == 1));
    }
  }
}

TEST_CASE(
    "PCD 0.6 without VIEWPOINT reads with the identity, and organised clouds keep their shape") {
  std::vector<Eigen::Vector3d> points;
  for (int i = 0; i < 12; ++i) points.emplace_back(i, 2 * i, std::nan(""));
  PcdLayout layout;
  layout.version = "0.6";
  layout.height = 3;
  layout.data = PcdData::kAscii;
  const std::string bytes = writePcd(points, {}, layout);
  REQUIRE(bytes.find("VIEWPOINT") == std::string::npos);
  const auto read = readPcd(bytes);
  REQUIRE(read.ok());
  REQUIRE(read->cloud.size() == 12);
  CHECK(read->cloud.points_s[5].x() == 5.0f);
  CHECK(std::isnan(read->cloud.points_s[5].z()));
  CHECK(read->viewpoint.rotation.w() == 1.0);
}

TEST_CASE("PCD files written by PCL's own writer read as the scan they were made from") {
  // tests/meshing/pcl_fixtures/make_fixtures.sh made them with pcl-tools 1.13.
  const std::filesystem::path dir = TA_PCL_FIXTURES;
  const auto ply = ta::formats::readPly(ta::formats::readFileBytes(dir / "scan.ply").value());
  REQUIRE(ply.ok());
  REQUIRE(ply->size() == 173);
  for (const char* set : {"sensor", "site"}) {
    for (int mode = 0; mode < 3; ++mode) {
      const std::string name = std::string(set) + "_" + std::to_string(mode) + ".pcd";
      CAPTURE(name);
      const auto read = readPcd(ta::formats::readFileBytes(dir / name).value());
      REQUIRE(read.ok());
      REQUIRE(read->cloud.size() == ply->size());
      const bool site = std::string(set) == "site";
      // PCL's ascii keeps 7 digits and its VIEWPOINT 6; its binary keeps every bit.
      double worst = 0;
      for (std::size_t i = 0; i < ply->size(); ++i) {
        const Eigen::Vector3f d = read->cloud.points_s[i] - ply->points_s[i];
        worst = std::max(worst, double(d.norm()) / std::max(1.0, double(ply->points_s[i].norm())));
      }
      if (!site && mode > 0) {
        CHECK(worst == 0);
      } else {
        CHECK(worst < (site ? 1e-5 : 1e-6));
      }
      CHECK(read->cloud.hasIntensity() == site);
      if (site) {
        CHECK(read->cloud.intensity[3] == 1.5f);
        CHECK(read->viewpoint.translation_m.x() == Approx(3.99964).margin(1e-9));
      }
    }
  }
}

TEST_CASE("decompressLzf undoes runs, repeats and overlapping references") {
  std::string raw;
  for (int i = 0; i < 3000; ++i) raw += static_cast<char>(i % 3 == 0 ? 'a' : i % 251);
  raw += std::string(600, 'z');
  const std::string packed = ta::test::compressLzf(raw);
  CHECK(packed.size() < raw.size());
  const auto back = ta::formats::decompressLzf(packed, raw.size(), "lzf");
  REQUIRE(back.ok());
  CHECK(*back == raw);
  // A literal 'a' then a 9-byte reference one back: "aaaaaaaaaa".
  const std::string overlap = {'\x00', 'a', '\xe0', '\x00', '\x00'};
  const auto run = ta::formats::decompressLzf(overlap, 10, "lzf");
  REQUIRE(run.ok());
  CHECK(*run == std::string(10, 'a'));
}

TEST_CASE("decompressLzf refuses a literal run past the end of its input") {
  const auto r = ta::formats::decompressLzf(std::string("\x05"
                                                        "abc",
                                                        4),
                                            6, "lzf", 100);
  REQUIRE_FALSE(r.ok());
  CHECK(r.error().where == "lzf: byte 100");
  CHECK_THAT(r.error().detail, Catch::Contains("past the end"));
}

TEST_CASE("decompressLzf refuses a back reference before the start of its output") {
  const auto r = ta::formats::decompressLzf(std::string("\x00"
                                                        "a"
                                                        "\x20\x05",
                                                        4),
                                            4, "lzf");
  REQUIRE_FALSE(r.ok());
  CHECK(r.error().where == "lzf: byte 2");
  CHECK_THAT(r.error().detail, Catch::Contains("before the start"));
}

TEST_CASE("decompressLzf refuses a back reference cut off by the end of its input") {
  const auto r = ta::formats::decompressLzf(std::string("\x00"
                                                        "a"
                                                        "\xe0",
                                                        3),
                                            20, "lzf");
  REQUIRE_FALSE(r.ok());
  CHECK_THAT(r.error().detail, Catch::Contains("cut off"));
}

TEST_CASE("decompressLzf refuses output longer or shorter than declared") {
  const std::string packed = ta::test::compressLzf(std::string(100, 'q'));
  const auto longer = ta::formats::decompressLzf(packed, 99, "lzf");
  REQUIRE_FALSE(longer.ok());
  CHECK_THAT(longer.error().detail, Catch::Contains("more than the 99 bytes"));
  const auto shorter = ta::formats::decompressLzf(packed, 101, "lzf");
  REQUIRE_FALSE(shorter.ok());
  CHECK_THAT(shorter.error().detail, Catch::Contains("decompresses to 100 bytes"));
}

TEST_CASE("readPcd refuses empty input") {
  CHECK(pcdRejected("").where == "pcd: line 1");
}

TEST_CASE("readPcd refuses an unknown header keyword, naming its line") {
  const auto e = pcdRejected(pcdHeader(kPcdXyzFields + "COLOUR red\nWIDTH 0\nHEIGHT 1\n"));
  CHECK(e.where == "pcd: line 6");
  CHECK_THAT(e.detail, Catch::Contains("'COLOUR'"));
}

TEST_CASE("readPcd refuses versions other than 0.6 and 0.7") {
  const auto e = pcdRejected("VERSION 0.5\n" + kPcdXyzFields + "WIDTH 0\nHEIGHT 1\nDATA ascii\n");
  CHECK(e.where == "pcd: line 1");
  CHECK_THAT(e.detail, Catch::Contains("unsupported version"));
}

TEST_CASE("readPcd refuses a SIZE line with a value per field missing") {
  const auto e = pcdRejected(pcdHeader("FIELDS x y z\nSIZE 4 4\nTYPE F F F\nWIDTH 0\nHEIGHT 1\n"));
  CHECK(e.where == "pcd: line 3");
  CHECK_THAT(e.detail, Catch::Contains("SIZE has 2 values for 3 fields"));
}

TEST_CASE("readPcd refuses a TYPE other than F, I or U") {
  const auto e =
      pcdRejected(pcdHeader("FIELDS x y z\nSIZE 4 4 4\nTYPE F D F\nWIDTH 0\nHEIGHT 1\n"));
  CHECK(e.where == "pcd: line 4");
  CHECK_THAT(e.detail, Catch::Contains("'D'"));
}

TEST_CASE("readPcd refuses a float field of size 2") {
  const auto e =
      pcdRejected(pcdHeader("FIELDS x y z\nSIZE 4 2 4\nTYPE F F F\nWIDTH 0\nHEIGHT 1\n"));
  CHECK(e.where == "pcd: line 7");
  CHECK_THAT(e.detail, Catch::Contains("field 'y' has TYPE F of SIZE 2"));
}

TEST_CASE("readPcd refuses a COUNT of zero") {
  const auto e = pcdRejected(
      pcdHeader("FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 0 1\nWIDTH 0\nHEIGHT 1\n"));
  CHECK(e.where == "pcd: line 5");
  CHECK_THAT(e.detail, Catch::Contains("COUNT '0' of field 'y'"));
}

TEST_CASE("readPcd refuses a cloud without a z field") {
  const auto e =
      pcdRejected(pcdHeader("FIELDS x y w\nSIZE 4 4 4\nTYPE F F F\nWIDTH 0\nHEIGHT 1\n"));
  CHECK_THAT(e.detail, Catch::Contains("no field named 'z'"));
}

TEST_CASE("readPcd refuses two fields named x") {
  const auto e =
      pcdRejected(pcdHeader("FIELDS x y x z\nSIZE 4 4 4 4\nTYPE F F F F\nWIDTH 0\nHEIGHT 1\n"));
  CHECK_THAT(e.detail, Catch::Contains("two fields named 'x'"));
}

TEST_CASE("readPcd refuses POINTS that is not WIDTH x HEIGHT") {
  const auto e = pcdRejected(pcdHeader(kPcdXyzFields + "WIDTH 4\nHEIGHT 2\nPOINTS 9\n"));
  CHECK_THAT(e.detail, Catch::Contains("POINTS 9 is not WIDTH x HEIGHT = 8"));
}

TEST_CASE("readPcd refuses a VIEWPOINT of six numbers") {
  const auto e =
      pcdRejected(pcdHeader(kPcdXyzFields + "WIDTH 0\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0\n"));
  CHECK(e.where == "pcd: line 8");
  CHECK_THAT(e.detail, Catch::Contains("VIEWPOINT takes 7 numbers"));
}

TEST_CASE("readPcd refuses a VIEWPOINT whose quaternion is not unit") {
  const auto e =
      pcdRejected(pcdHeader(kPcdXyzFields + "WIDTH 0\nHEIGHT 1\nVIEWPOINT 0 0 0 2 0 0 0\n"));
  CHECK(e.where == "pcd: line 8: VIEWPOINT.q");
}

TEST_CASE("readPcd refuses a header without DATA") {
  const auto e = pcdRejected("VERSION 0.7\n" + kPcdXyzFields + "WIDTH 0\nHEIGHT 1\n");
  CHECK_THAT(e.detail, Catch::Contains("missing DATA"));
}

TEST_CASE("readPcd refuses an unknown DATA encoding") {
  const auto e = pcdRejected(pcdHeader(kPcdXyzFields + "WIDTH 0\nHEIGHT 1\n", "binary_lz4"));
  CHECK_THAT(e.detail, Catch::Contains("'binary_lz4' is not ascii, binary or binary_compressed"));
}

TEST_CASE("readPcd refuses a header without WIDTH") {
  const auto e = pcdRejected(pcdHeader(kPcdXyzFields + "HEIGHT 1\n"));
  CHECK_THAT(e.detail, Catch::Contains("missing WIDTH"));
}

TEST_CASE("readPcd refuses ascii data with fewer points than declared") {
  const auto e = pcdRejected(pcdHeader(kPcdXyzFields + "WIDTH 3\nHEIGHT 1\n", "ascii") +
                             "1 2 3\n4 5 6\n" + std::string(10, '\n'));
  CHECK_THAT(e.detail, Catch::Contains("data ends after 2"));
}

TEST_CASE("readPcd refuses an ascii line with too few values, naming the line") {
  const auto e =
      pcdRejected(pcdHeader(kPcdXyzFields + "WIDTH 2\nHEIGHT 1\n", "ascii") + "1 2 3\n4      5\n");
  CHECK(e.where == "pcd: line 10");
  CHECK_THAT(e.detail, Catch::Contains("too few values: 2 of 3"));
}

TEST_CASE("readPcd refuses an ascii line with too many values") {
  const auto e =
      pcdRejected(pcdHeader(kPcdXyzFields + "WIDTH 1\nHEIGHT 1\n", "ascii") + "1 2 3 4\n");
  CHECK(e.where == "pcd: line 9");
  CHECK_THAT(e.detail, Catch::Contains("too many values"));
}

TEST_CASE("readPcd refuses an ascii value that is not a number") {
  const auto e =
      pcdRejected(pcdHeader(kPcdXyzFields + "WIDTH 1\nHEIGHT 1\n", "ascii") + "1 two 3\n");
  CHECK_THAT(e.detail, Catch::Contains("'two' is not a number"));
}

TEST_CASE("readPcd refuses a huge ascii cloud before allocating it") {
  const auto e = pcdRejected(
      pcdHeader(kPcdXyzFields + "WIDTH 4000000000\nHEIGHT 4000000000\n", "ascii") + "1 2 3\n");
  CHECK_THAT(e.detail, Catch::Contains("truncated"));
}

TEST_CASE("readPcd refuses binary data shorter than declared, naming the byte") {
  const std::string h = pcdHeader(kPcdXyzFields + "WIDTH 3\nHEIGHT 1\n");
  const auto e = pcdRejected(h + std::string(30, '\0'));
  CHECK(e.where == "pcd: byte " + std::to_string(h.size() + 24));
  CHECK_THAT(e.detail, Catch::Contains("data ends after 2"));
}

TEST_CASE("readPcd refuses binary_compressed data without its sizes") {
  const std::string h = pcdHeader(kPcdXyzFields + "WIDTH 1\nHEIGHT 1\n", "binary_compressed");
  const auto e = pcdRejected(h + "\x01\x00");
  CHECK(e.where == "pcd: byte " + std::to_string(h.size()));
}

TEST_CASE("readPcd refuses a binary_compressed size that is not the points' bytes") {
  std::string body;
  ta::test::appendLeBytes(body, std::uint32_t{4});
  ta::test::appendLeBytes(body, std::uint32_t{13});
  const auto e = pcdRejected(pcdHeader(kPcdXyzFields + "WIDTH 1\nHEIGHT 1\n", "binary_compressed") +
                             body + "abcd");
  CHECK_THAT(e.detail, Catch::Contains("uncompressed size 13 is not 1 points x 12 bytes"));
}

TEST_CASE("readPcd refuses a compressed size past the end of the file") {
  std::string body;
  ta::test::appendLeBytes(body, std::uint32_t{400});
  ta::test::appendLeBytes(body, std::uint32_t{12});
  const auto e = pcdRejected(pcdHeader(kPcdXyzFields + "WIDTH 1\nHEIGHT 1\n", "binary_compressed") +
                             body + "abcd");
  CHECK_THAT(e.detail, Catch::Contains("compressed size 400, only 4 bytes follow"));
}

TEST_CASE("readPcd refuses an uncompressed size LZF cannot reach") {
  std::string body;
  ta::test::appendLeBytes(body, std::uint32_t{2});
  ta::test::appendLeBytes(body, std::uint32_t{1200000});
  const auto e = pcdRejected(
      pcdHeader(kPcdXyzFields + "WIDTH 100000\nHEIGHT 1\n", "binary_compressed") + body + "ab");
  CHECK_THAT(e.detail, Catch::Contains("more than LZF can make"));
}

TEST_CASE("readPcd refuses corrupt LZF data, naming the file's byte") {
  const std::string h = pcdHeader(kPcdXyzFields + "WIDTH 1\nHEIGHT 1\n", "binary_compressed");
  std::string body;
  ta::test::appendLeBytes(body, std::uint32_t{4});
  ta::test::appendLeBytes(body, std::uint32_t{12});
  const auto e = pcdRejected(h + body +
                             std::string("\x00"
                                         "a"
                                         "\x20\x09",
                                         4));
  CHECK(e.where == "pcd: byte " + std::to_string(h.size() + 8 + 2));
  CHECK_THAT(e.detail, Catch::Contains("before the start of the output"));
}

TEST_CASE("looksLikePcd takes comment lines, then VERSION or FIELDS") {
  CHECK(ta::formats::looksLikePcd("# .PCD v0.7\nVERSION 0.7\n"));
  CHECK(ta::formats::looksLikePcd("FIELDS x y z\n"));
  CHECK_FALSE(ta::formats::looksLikePcd("1 2 3\n"));
  CHECK_FALSE(ta::formats::looksLikePcd("ply\n"));
}

TEST_CASE(
    "a PCD colour packed as rgb (F 4 or U 4) or rgba reads back at 8 bits in each encoding, alpha "
    "dropped") {
  const ta::Scan& scan = pcdSimScan();
  std::vector<std::uint32_t> packed;
  for (std::size_t i = 0; i < scan.cloud.size(); ++i) {
    // Opaque colours whose float bits are NaN among them (alpha 0xff).
    packed.push_back((i % 3 == 0 ? 0xff000000u : 0u) | ((i * 37) % 256) << 16 |
                     ((i * 91) % 256) << 8 | (i * 13) % 256);
  }
  for (const PcdData data : kPcdEncodings) {
    for (const auto& field :
         {ta::test::PcdFieldSpec{"rgb", 'F'}, ta::test::PcdFieldSpec{"rgb", 'U'},
          ta::test::PcdFieldSpec{"rgba", 'U'}}) {
      CAPTURE(pcdEncodingName(data), field.name, field.type);
      PcdLayout layout;
      layout.data = data;
      layout.fields.push_back(field);
      layout.fields.push_back({"intensity"});
      const auto read =
          readPcd(writePcd(pcdInFrame(scan.cloud, Pose::identity()), {}, layout, packed));
      REQUIRE(read.ok());
      REQUIRE(read->cloud.colour.size() == scan.cloud.size());
      CHECK(read->cloud.colour_bits == 8);
      std::size_t wrong = 0;
      for (std::size_t i = 0; i < scan.cloud.size(); ++i) {
        const ta::Rgb want{static_cast<std::uint16_t>((packed[i] >> 16) & 0xff),
                           static_cast<std::uint16_t>((packed[i] >> 8) & 0xff),
                           static_cast<std::uint16_t>(packed[i] & 0xff)};
        wrong += read->cloud.colour[i] != want;
        wrong += !ta::test::sameBits(read->cloud.points_s[i].x(), scan.cloud.points_s[i].x());
      }
      CHECK(wrong == 0);
      CHECK(read->cloud.intensity.size() == scan.cloud.size());
    }
  }
}

TEST_CASE("PCD colour fields written by PCL read as the PLY colours PCL packed") {
  // tests/meshing/pcl_fixtures/make_fixtures.sh: colour.ply through pcl_ply2pcd
  // (rgb, F 4) and pcl_convert_pcd_ascii_binary; with alpha, rgba (U 4).
  const std::filesystem::path dir = TA_PCL_FIXTURES;
  const auto ply = ta::formats::readPly(ta::formats::readFileBytes(dir / "colour.ply").value());
  REQUIRE(ply.ok());
  REQUIRE(ply->size() == 40);
  REQUIRE(ply->colour_bits == 8);
  for (const char* name : {"colour_float.pcd", "colour_0.pcd", "colour_1.pcd", "colour_2.pcd",
                           "colour_alpha_0.pcd", "colour_alpha_1.pcd", "colour_alpha_2.pcd"}) {
    CAPTURE(name);
    const auto read = readPcd(ta::formats::readFileBytes(dir / name).value());
    REQUIRE(read.ok());
    CHECK(read->cloud.colour_bits == 8);
    CHECK(read->cloud.colour == ply->colour);
    REQUIRE(read->cloud.size() == ply->size());
    double worst = 0;  // PCL's ascii keeps 7 digits
    for (std::size_t i = 0; i < ply->size(); ++i)
      worst = std::max(worst, double((read->cloud.points_s[i] - ply->points_s[i]).norm()));
    CHECK(worst < 1e-5);
  }
}

TEST_CASE("readPcd refuses a colour field of another type, naming its line") {
  const ta::Error wide =
      pcdRejected(pcdHeader("FIELDS x y z rgb\nSIZE 4 4 4 8\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH "
                            "1\nHEIGHT 1\nPOINTS 1\n"));
  CHECK(wide.where == "pcd: line 9");
  CHECK(wide.detail == "colour field 'rgb' has TYPE F of SIZE 8 (a packed colour is F 4 or U 4)");
  const ta::Error signed_rgba =
      pcdRejected(pcdHeader("FIELDS x y z rgba\nSIZE 4 4 4 4\nTYPE F F F I\nCOUNT 1 1 1 1\nWIDTH "
                            "1\nHEIGHT 1\nPOINTS 1\n"));
  CHECK_THAT(signed_rgba.detail, Catch::Contains("'rgba' has TYPE I"));
  const ta::Error two =
      pcdRejected(pcdHeader("FIELDS x y z rgb rgba\nSIZE 4 4 4 4 4\nTYPE F F F F U\nCOUNT 1 1 1 1 "
                            "1\nWIDTH 1\nHEIGHT 1\nPOINTS "
                            "1\n"));
  CHECK(two.detail == "two colour fields (rgb, rgba)");
  const ta::Error text = pcdRejected(pcdHeader("FIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F "
                                               "U\nCOUNT 1 1 1 1\nWIDTH 1\nHEIGHT 1\nPOINTS 1\n",
                                               "ascii") +
                                     "1 2 3 red\n");
  CHECK(text.where == "pcd: line 10");
  CHECK(text.detail == "colour 'red' is neither a packed uint32 nor a float");
}
