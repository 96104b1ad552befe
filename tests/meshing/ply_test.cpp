#include "ta/formats/ply.hpp"

#include <algorithm>
#include <bit>
#include <catch2/catch.hpp>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>

#include "support/same_bits.hpp"

namespace {

using ta::PointCloud;
using ta::formats::PlyEncoding;

const char* formatName(PlyEncoding e) {
  switch (e) {
    case PlyEncoding::kAscii:
      return "ascii";
    case PlyEncoding::kBinaryLittleEndian:
      return "binary_little_endian";
    case PlyEncoding::kBinaryBigEndian:
      return "binary_big_endian";
  }
  return "?";
}

// Builds PLY bodies by hand so tests control every byte.
struct Body {
  PlyEncoding encoding;
  std::string bytes;

  template <typename T>
  void put(T v) {
    if (encoding == PlyEncoding::kAscii) {
      if (!bytes.empty() && bytes.back() != '\n') bytes += ' ';
      if constexpr (std::is_floating_point_v<T>) {
        char buf[64];
        const auto [ptr, ec] = std::to_chars(buf, buf + sizeof(buf), v);
        REQUIRE(ec == std::errc());
        bytes.append(buf, ptr);
      } else {
        bytes += std::to_string(static_cast<long long>(v));
      }
      return;
    }
    char b[sizeof(T)];
    std::memcpy(b, &v, sizeof(T));
    const bool big = encoding == PlyEncoding::kBinaryBigEndian;
    if (big != (std::endian::native == std::endian::big)) std::reverse(b, b + sizeof(T));
    bytes.append(b, sizeof(T));
  }
  // Ends one element: a newline in ascii, nothing in binary.
  void end() {
    if (encoding == PlyEncoding::kAscii) bytes += '\n';
  }
};

std::string header(PlyEncoding e, const std::string& elements) {
  return std::string("ply\nformat ") + formatName(e) + " 1.0\n" + elements + "end_header\n";
}

using ta::test::sameBits;

PointCloud trickyCloud(bool with_intensity) {
  PointCloud cloud;
  const float values[] = {0.1f,
                          -0.0f,
                          1.0f / 3.0f,
                          std::numeric_limits<float>::max(),
                          std::numeric_limits<float>::lowest(),
                          std::numeric_limits<float>::min(),
                          std::numeric_limits<float>::denorm_min(),
                          std::nextafter(1.0f, 2.0f),
                          123456.789f,
                          -49.99999f,
                          1e-7f,
                          16777217.0f};
  constexpr std::size_t n = std::size(values);
  for (std::size_t i = 0; i < n; ++i) {
    cloud.points_s.emplace_back(values[i], values[(i + 1) % n], values[(i + 5) % n]);
    if (with_intensity) cloud.intensity.push_back(values[(i + 7) % n]);
  }
  return cloud;
}

const PlyEncoding kAllEncodings[] = {PlyEncoding::kAscii, PlyEncoding::kBinaryLittleEndian,
                                     PlyEncoding::kBinaryBigEndian};

}  // namespace

TEST_CASE("PLY round trips keep every float bit-exact in all three encodings") {
  const PlyEncoding encoding = GENERATE(PlyEncoding::kAscii, PlyEncoding::kBinaryLittleEndian,
                                        PlyEncoding::kBinaryBigEndian);
  const bool with_intensity = GENERATE(false, true);
  CAPTURE(formatName(encoding), with_intensity);
  const PointCloud in = trickyCloud(with_intensity);
  const auto out = ta::formats::readPly(ta::formats::writePly(in, encoding));
  REQUIRE(out.ok());
  REQUIRE(out->size() == in.size());
  REQUIRE(out->hasIntensity() == with_intensity);
  for (std::size_t i = 0; i < in.size(); ++i) {
    for (int k = 0; k < 3; ++k) CHECK(sameBits(out->points_s[i][k], in.points_s[i][k]));
    if (with_intensity) CHECK(sameBits(out->intensity[i], in.intensity[i]));
  }
}

TEST_CASE("PLY round trips pass non-finite coordinates through for the crop stage to drop") {
  const PlyEncoding encoding = GENERATE(PlyEncoding::kAscii, PlyEncoding::kBinaryLittleEndian,
                                        PlyEncoding::kBinaryBigEndian);
  PointCloud in;
  in.points_s.emplace_back(std::numeric_limits<float>::quiet_NaN(),
                           std::numeric_limits<float>::infinity(),
                           -std::numeric_limits<float>::infinity());
  const auto out = ta::formats::readPly(ta::formats::writePly(in, encoding));
  REQUIRE(out.ok());
  REQUIRE(out->size() == 1);
  CHECK(std::isnan(out->points_s[0].x()));
  CHECK(out->points_s[0].y() == std::numeric_limits<float>::infinity());
  CHECK(out->points_s[0].z() == -std::numeric_limits<float>::infinity());
}

TEST_CASE("writePly writes the documented header and deterministic bytes") {
  PointCloud cloud;
  cloud.points_s.emplace_back(1.0f, -2.0f, 0.5f);
  cloud.intensity.push_back(0.25f);
  const std::string expected_header =
      "ply\nformat binary_big_endian 1.0\ncomment terrain-atlas\nelement vertex 1\n"
      "property float x\nproperty float y\nproperty float z\nproperty float "
      "intensity\nend_header\n";
  const std::string be = ta::formats::writePly(cloud, PlyEncoding::kBinaryBigEndian);
  REQUIRE(be.size() == expected_header.size() + 16);
  CHECK(be.substr(0, expected_header.size()) == expected_header);
  CHECK(be.substr(expected_header.size(), 4) == std::string("\x3f\x80\x00\x00", 4));
  CHECK(be == ta::formats::writePly(cloud, PlyEncoding::kBinaryBigEndian));

  const std::string le = ta::formats::writePly(cloud, PlyEncoding::kBinaryLittleEndian);
  CHECK(le.substr(le.size() - 16, 4) == std::string("\x00\x00\x80\x3f", 4));

  const std::string ascii = ta::formats::writePly(cloud, PlyEncoding::kAscii);
  CHECK(ascii.find("comment terrain-atlas\n") != std::string::npos);
  CHECK_THAT(ascii, Catch::EndsWith("end_header\n1 -2 0.5 0.25\n"));

  cloud.intensity.clear();
  CHECK(ta::formats::writePly(cloud, PlyEncoding::kAscii).find("intensity") == std::string::npos);
}

TEST_CASE("PLY with double-typed coordinates reads in every encoding") {
  for (const PlyEncoding encoding : kAllEncodings) {
    CAPTURE(formatName(encoding));
    Body body{encoding, {}};
    for (const double v : {1.5, -2.25, 1e10}) body.put(v);
    body.end();
    for (const double v : {0.1, 7.0, -1e-3}) body.put(v);
    body.end();
    const auto cloud = ta::formats::readPly(
        header(encoding,
               "element vertex 2\nproperty double x\nproperty float64 y\nproperty double z\n") +
        body.bytes);
    REQUIRE(cloud.ok());
    REQUIRE(cloud->size() == 2);
    CHECK(cloud->points_s[0] == Eigen::Vector3f(1.5f, -2.25f, 1e10f));
    CHECK(cloud->points_s[1] == Eigen::Vector3f(0.1f, 7.0f, -1e-3f));
    CHECK_FALSE(cloud->hasIntensity());
  }
}

TEST_CASE("every PLY scalar type name is accepted for coordinates and intensity") {
  for (const PlyEncoding encoding : kAllEncodings) {
    CAPTURE(formatName(encoding));
    Body body{encoding, {}};
    body.put(std::int8_t{-5});
    body.put(std::uint16_t{60000});
    body.put(std::int32_t{-70000});
    body.put(std::uint8_t{200});
    body.end();
    body.put(std::int8_t{127});
    body.put(std::uint16_t{0});
    body.put(std::int32_t{1});
    body.put(std::uint8_t{0});
    body.end();
    const std::string first = header(encoding,
                                     "element vertex 2\nproperty char x\nproperty ushort y\n"
                                     "property int z\nproperty uchar intensity\n") +
                              body.bytes;
    const auto a = ta::formats::readPly(first);
    REQUIRE(a.ok());
    CHECK(a->points_s[0] == Eigen::Vector3f(-5.0f, 60000.0f, -70000.0f));
    CHECK(a->intensity[0] == 200.0f);
    CHECK(a->points_s[1] == Eigen::Vector3f(127.0f, 0.0f, 1.0f));

    Body other{encoding, {}};
    other.put(std::int16_t{-300});
    other.put(std::uint32_t{4000000000u});
    other.put(std::uint8_t{9});
    other.put(1.25f);
    other.end();
    const auto b =
        ta::formats::readPly(header(encoding,
                                    "element vertex 1\nproperty int16 x\nproperty uint32 y\n"
                                    "property uint8 z\nproperty float32 intensity\n") +
                             other.bytes);
    REQUIRE(b.ok());
    CHECK(b->points_s[0] == Eigen::Vector3f(-300.0f, 4e9f, 9.0f));
    CHECK(b->intensity[0] == 1.25f);

    Body third{encoding, {}};
    third.put(std::int8_t{-1});
    third.put(std::int16_t{-300});
    third.put(std::uint32_t{70000});
    third.put(std::int32_t{-2});
    third.end();
    const auto c =
        ta::formats::readPly(header(encoding,
                                    "element vertex 1\nproperty int8 x\nproperty short y\n"
                                    "property uint z\nproperty int32 intensity\n") +
                             third.bytes);
    REQUIRE(c.ok());
    CHECK(c->points_s[0] == Eigen::Vector3f(-1.0f, -300.0f, 70000.0f));
    CHECK(c->intensity[0] == -2.0f);
  }
}

TEST_CASE("extra vertex properties are skipped in every encoding") {
  for (const PlyEncoding encoding : kAllEncodings) {
    CAPTURE(formatName(encoding));
    Body body{encoding, {}};
    for (int i = 0; i < 3; ++i) {
      body.put(static_cast<float>(i) + 0.5f);   // x
      body.put(0.0f);                           // nx
      body.put(-static_cast<float>(i));         // y
      body.put(std::uint8_t{255});              // red
      body.put(10.0f * static_cast<float>(i));  // z
      body.put(std::uint8_t{1});                // green
      body.put(std::uint8_t{2});                // blue
      body.put(0.75f);                          // intensity
      body.put(1.0);                            // ny (double)
      body.put(1.0f);                           // nz
      body.end();
    }
    const auto cloud =
        ta::formats::readPly(header(encoding,
                                    "element vertex 3\nproperty float x\nproperty float nx\n"
                                    "property float y\nproperty uchar red\nproperty float z\n"
                                    "property uchar green\nproperty uchar blue\n"
                                    "property float intensity\nproperty double ny\n"
                                    "property float nz\n") +
                             body.bytes);
    REQUIRE(cloud.ok());
    REQUIRE(cloud->size() == 3);
    for (int i = 0; i < 3; ++i) {
      const auto f = static_cast<float>(i);
      CHECK(cloud->points_s[static_cast<std::size_t>(i)] ==
            Eigen::Vector3f(f + 0.5f, -f, 10.0f * f));
      CHECK(cloud->intensity[static_cast<std::size_t>(i)] == 0.75f);
    }
  }
}

TEST_CASE("a face element before or after the vertex element is skipped in every encoding") {
  const PlyEncoding encoding = GENERATE(PlyEncoding::kAscii, PlyEncoding::kBinaryLittleEndian,
                                        PlyEncoding::kBinaryBigEndian);
  const bool face_first = GENERATE(true, false);
  CAPTURE(formatName(encoding), face_first);
  Body faces{encoding, {}};
  faces.put(std::uint8_t{3});
  for (const std::int32_t v : {0, 1, 2}) faces.put(v);
  faces.put(7.0f);  // a scalar after the list
  faces.end();
  faces.put(std::uint8_t{0});  // an empty list
  faces.put(8.0f);
  faces.end();
  faces.put(std::uint8_t{4});
  for (const std::int32_t v : {2, 1, 0, 1}) faces.put(v);
  faces.put(9.0f);
  faces.end();
  Body vertices{encoding, {}};
  for (int i = 0; i < 3; ++i) {
    vertices.put(static_cast<float>(i));
    vertices.put(static_cast<float>(i) * 2.0f);
    vertices.put(static_cast<float>(i) * 3.0f);
    vertices.end();
  }
  const std::string face_decl =
      "element face 3\nproperty list uchar int vertex_indices\nproperty float quality\n";
  const std::string vertex_decl =
      "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n";
  const std::string bytes =
      face_first ? header(encoding, "comment faces first\n" + face_decl + vertex_decl) +
                       faces.bytes + vertices.bytes
                 : header(encoding, "obj_info faces last\n" + vertex_decl + face_decl) +
                       vertices.bytes + faces.bytes;
  const auto cloud = ta::formats::readPly(bytes);
  REQUIRE(cloud.ok());
  REQUIRE(cloud->size() == 3);
  CHECK(cloud->points_s[2] == Eigen::Vector3f(2.0f, 4.0f, 6.0f));

  // Losing the last face is caught even though the vertices are complete.
  if (!face_first) {
    const std::size_t cut = encoding == PlyEncoding::kAscii
                                ? bytes.rfind('\n', bytes.size() - 2) + 1
                                : bytes.size() - 3;
    const auto broken = ta::formats::readPly(bytes.substr(0, cut));
    REQUIRE_FALSE(broken.ok());
    CHECK_THAT(broken.error().detail, Catch::Contains("expected 3 'face' elements"));
  }
}

TEST_CASE("CRLF line endings in the PLY header and ascii body are accepted") {
  const auto ascii = ta::formats::readPly(
      "ply\r\nformat ascii 1.0\r\ncomment made on Windows\r\nelement vertex 2\r\nproperty float "
      "x\r\n"
      "property float y\r\nproperty float z\r\nend_header\r\n1 2 3\r\n4 5 6\r\n");
  REQUIRE(ascii.ok());
  REQUIRE(ascii->size() == 2);
  CHECK(ascii->points_s[1] == Eigen::Vector3f(4, 5, 6));

  Body body{PlyEncoding::kBinaryLittleEndian, {}};
  // 0x0d 0x0a bytes inside the data must not confuse the reader.
  body.put(std::bit_cast<float>(0x0a0d0a0du));
  body.put(1.0f);
  body.put(2.0f);
  const auto binary = ta::formats::readPly(
      "ply\r\nformat binary_little_endian 1.0\r\nelement vertex 1\r\nproperty float x\r\n"
      "property float y\r\nproperty float z\r\nend_header\r\n" +
      body.bytes);
  REQUIRE(binary.ok());
  REQUIRE(binary->size() == 1);
  CHECK(sameBits(binary->points_s[0].x(), std::bit_cast<float>(0x0a0d0a0du)));
  CHECK(binary->points_s[0].z() == 2.0f);
}

TEST_CASE("scalar_intensity is read as intensity") {
  const auto cloud =
      ta::formats::readPly(header(PlyEncoding::kAscii,
                                  "element vertex 1\nproperty float x\nproperty float y\n"
                                  "property float z\nproperty float scalar_intensity\n") +
                           "1 2 3 0.5\n");
  REQUIRE(cloud.ok());
  REQUIRE(cloud->hasIntensity());
  CHECK(cloud->intensity[0] == 0.5f);
}

TEST_CASE("a PLY declaring zero vertices reads as an empty cloud") {
  for (const PlyEncoding encoding : kAllEncodings) {
    const auto cloud = ta::formats::readPly(ta::formats::writePly(PointCloud{}, encoding));
    REQUIRE(cloud.ok());
    CHECK(cloud->size() == 0);
  }
}

TEST_CASE("ascii PLY ignores blank lines and lines after the last element") {
  const auto cloud =
      ta::formats::readPly(header(PlyEncoding::kAscii,
                                  "element vertex 2\nproperty float x\nproperty float y\n"
                                  "property float z\n") +
                           "\n1 2 3\n   \n4 5 6\nthis is ignored\n");
  REQUIRE(cloud.ok());
  CHECK(cloud->size() == 2);
}

// ---------------------------------------------------------------------------
// Rejections

namespace {

ta::Error plyError(const std::string& bytes) {
  auto r = ta::formats::readPly(bytes);
  REQUIRE_FALSE(r.ok());
  CHECK(r.error().code == ta::ErrorCode::kInvalid);
  return std::move(r).takeError();
}

const std::string kXyzDecl =
    "element vertex 1\nproperty float x\nproperty float y\nproperty float z\n";

}  // namespace

TEST_CASE("an empty PLY input is rejected") {
  const ta::Error e = plyError("");
  CHECK(e.where == "ply: line 1");
  CHECK(e.detail == "empty input");
}

TEST_CASE("input that does not start with ply is rejected") {
  for (const char* bytes :
       {"plyx\nformat ascii 1.0\n", "hello world", "\x89PNG\r\n", "ply extra\n"}) {
    const ta::Error e = plyError(bytes);
    CHECK(e.where == "ply: line 1");
    CHECK_THAT(e.detail, Catch::Contains("not a PLY file"));
  }
}

TEST_CASE("an unknown PLY format is rejected naming it") {
  const ta::Error e =
      plyError("ply\nformat binary_middle_endian 1.0\n" + kXyzDecl + "end_header\n");
  CHECK(e.where == "ply: line 2");
  CHECK(e.detail == "unknown format 'binary_middle_endian'");
  CHECK_THAT(plyError("ply\nformat ascii 2.0\n" + kXyzDecl + "end_header\n").detail,
             Catch::Contains("version '2.0'"));
  CHECK(plyError("ply\n" + kXyzDecl + "end_header\n1 2 3\n").detail == "missing format line");
}

TEST_CASE("a PLY header without end_header is rejected") {
  const ta::Error e = plyError("ply\nformat ascii 1.0\n" + kXyzDecl + "1 2 3\n");
  CHECK(e.detail == "missing end_header before data line '1 2 3'");
  CHECK(e.where == "ply: line 7");
  CHECK(plyError("ply\nformat ascii 1.0\n" + kXyzDecl).detail == "missing end_header");
}

TEST_CASE("a truncated binary PLY body is rejected naming the byte offset") {
  const PlyEncoding encoding =
      GENERATE(PlyEncoding::kBinaryLittleEndian, PlyEncoding::kBinaryBigEndian);
  PointCloud cloud;
  for (int i = 0; i < 1000; ++i) cloud.points_s.emplace_back(1.0f, 2.0f, static_cast<float>(i));
  const std::string full = ta::formats::writePly(cloud, encoding);
  const std::size_t body_start = full.size() - 1000 * 12;
  const ta::Error e = plyError(full.substr(0, body_start + 612 * 12 + 5));
  CHECK(e.where == "ply: byte " + std::to_string(body_start + 612 * 12));
  CHECK(e.detail == "truncated: expected 1000 vertices, data ends after 612");
  CHECK(plyError(full.substr(0, body_start)).where == "ply: byte " + std::to_string(body_start));
}

TEST_CASE("a binary list running past the end of the data is rejected") {
  Body body{PlyEncoding::kBinaryLittleEndian, {}};
  body.put(std::uint32_t{0xffffffffu});  // a list claiming 4 billion items
  body.put(std::int32_t{1});
  const ta::Error e =
      plyError(header(PlyEncoding::kBinaryLittleEndian,
                      "element face 1\nproperty list uint int vertex_indices\n" + kXyzDecl) +
               body.bytes);
  CHECK(e.detail == "truncated: expected 1 'face' elements, data ends after 0");

  Body negative{PlyEncoding::kBinaryLittleEndian, {}};
  negative.put(std::int8_t{-1});
  for (int i = 0; i < 3; ++i) negative.put(1.0f);
  const ta::Error n =
      plyError(header(PlyEncoding::kBinaryLittleEndian,
                      "element face 1\nproperty list char int vertex_indices\n" + kXyzDecl) +
               negative.bytes);
  CHECK_THAT(n.detail, Catch::Contains("negative list count"));
}

TEST_CASE("an ascii PLY with fewer lines than declared is rejected naming the line") {
  // Long numbers so the byte budget passes and the line count is what fails.
  const std::string bytes =
      header(PlyEncoding::kAscii,
             "element vertex 5\nproperty float x\nproperty float y\nproperty float z\n") +
      "1.000000 2.000000 3.000000\n4.000000 5.000000 6.000000\n"
      "7.000000 8.000000 9.000000\n";
  const ta::Error e = plyError(bytes);
  CHECK(e.where == "ply: line 11");
  CHECK(e.detail == "truncated: expected 5 vertices, data ends after 3");

  // Too few bytes for the count at all: rejected before reading a line.
  const ta::Error early = plyError(header(PlyEncoding::kAscii,
                                          "element vertex 50\nproperty float x\nproperty float y\n"
                                          "property float z\n") +
                                   "1 2 3\n");
  CHECK(early.where == "ply: line 8");
  CHECK_THAT(early.detail, Catch::StartsWith("truncated: expected 50 vertices"));
}

TEST_CASE("an ascii PLY line with too few or too many values is rejected naming the line") {
  const std::string decl =
      "element vertex 3\nproperty float x\nproperty float y\nproperty float z\n";
  const ta::Error few = plyError(header(PlyEncoding::kAscii, decl) + "10 20 30\n40 50\n70 80 90\n");
  CHECK(few.where == "ply: line 9");
  CHECK_THAT(few.detail, Catch::Contains("too few values"));
  const ta::Error many = plyError(header(PlyEncoding::kAscii, decl) + "1 2 3\n4 5 6\n7 8 9 10\n");
  CHECK(many.where == "ply: line 10");
  CHECK_THAT(many.detail, Catch::Contains("too many values"));
  const ta::Error bad = plyError(header(PlyEncoding::kAscii, decl) + "1 2 3\n4 five 6\n7 8 9\n");
  CHECK(bad.where == "ply: line 9");
  CHECK(bad.detail == "value 'five' is not a number");
  const ta::Error list =
      plyError(header(PlyEncoding::kAscii, "element face 1\nproperty list uchar int i\n" + decl) +
               "4 0 1 2\n1 2 3\n4 5 6\n7 8 9\n");
  CHECK(list.where == "ply: line 10");
  CHECK_THAT(list.detail, Catch::Contains("too few values"));
}

TEST_CASE("an unknown PLY property type is rejected naming it") {
  const ta::Error e =
      plyError("ply\nformat ascii 1.0\nelement vertex 1\nproperty float128 x\nend_header\n1\n");
  CHECK(e.where == "ply: line 4");
  CHECK(e.detail == "property type 'float128' unknown");
  CHECK(plyError("ply\nformat ascii 1.0\nelement face 1\nproperty list float int i\nend_header\n")
            .detail == "list count type 'float' is not an integer type");
  CHECK(plyError("ply\nformat ascii 1.0\nelement face 1\nproperty list uchar quad i\nend_header\n")
            .detail == "property type 'quad' unknown");
}

TEST_CASE("NaN, negative and non-integer element counts in a PLY header are rejected") {
  const auto count_error = [](const std::string& count) {
    return plyError("ply\nformat ascii 1.0\nelement vertex " + count +
                    "\nproperty float x\nproperty float y\nproperty float z\nend_header\n1 2 3\n");
  };
  CHECK(count_error("nan").detail == "count is not a number: 'nan'");
  CHECK(count_error("nan").where == "ply: line 3");
  CHECK(count_error("inf").detail == "count is not a number: 'inf'");
  CHECK(count_error("1e3").detail == "count is not a number: '1e3'");
  CHECK(count_error("1.5").detail == "count is not a number: '1.5'");
  CHECK(count_error("-5").detail == "count is negative: '-5'");
  CHECK(count_error("99999999999999999999999").detail ==
        "count is too large: '99999999999999999999999'");
}

TEST_CASE("an absurd PLY element count is rejected before anything is allocated") {
  for (const PlyEncoding encoding : kAllEncodings) {
    CAPTURE(formatName(encoding));
    for (const char* count : {"1000000000000000", "99999999999999", "18446744073709551615"}) {
      CAPTURE(count);
      const ta::Error e = plyError(header(encoding, std::string("element vertex ") + count +
                                                        "\nproperty float x\nproperty float y\n"
                                                        "property float z\n") +
                                   "1 2 3\n");
      CHECK_THAT(e.detail, Catch::StartsWith("truncated: expected"));
      // The same for an element we only skip.
      const ta::Error skip =
          plyError(header(encoding, std::string("element face ") + count +
                                        "\nproperty list uchar int i\n" + kXyzDecl) +
                   "1 2 3\n");
      CHECK_THAT(skip.detail, Catch::StartsWith("truncated: expected"));
    }
  }
}

TEST_CASE("a PLY vertex element without z is rejected") {
  const ta::Error e = plyError(
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nend_header\n1 "
      "2\n");
  CHECK(e.where == "ply: line 3");
  CHECK(e.detail == "vertex element has no 'z' property");
  CHECK(plyError("ply\nformat ascii 1.0\nelement face 0\nproperty list uchar int i\nend_header\n")
            .detail == "no vertex element");
  CHECK(
      plyError(
          "ply\nformat ascii 1.0\nelement vertex 1\nproperty list uchar float x\nproperty float y\n"
          "property float z\nend_header\n1 1 2 3\n")
          .detail == "vertex property 'x' is a list");
}

TEST_CASE("malformed PLY header lines are rejected naming the line") {
  CHECK(plyError("ply\nformat ascii 1.0\nproperty float x\nend_header\n").detail ==
        "property before any element");
  CHECK(plyError("ply\nformat ascii 1.0\nelement vertex\nend_header\n").detail ==
        "element line needs a name and a count");
  const ta::Error unknown =
      plyError("ply\nformat ascii 1.0\n" + kXyzDecl + "texture foo.png\nend_header\n");
  CHECK(unknown.where == "ply: line 7");
  CHECK(unknown.detail == "unknown header keyword 'texture'");
  CHECK(plyError("ply\nformat ascii 1.0\n" + kXyzDecl + kXyzDecl + "end_header\n").detail ==
        "second vertex element");
  // Binary garbage after "ply" stays a clean, short error.
  std::string garbage = "ply\n";
  for (int i = 0; i < 4096; ++i) garbage += static_cast<char>((i * 131) & 0xff);
  const ta::Error g = plyError(garbage);
  CHECK(g.detail.size() < 200);
}

TEST_CASE(
    "PLY colour round trips at 8 bits (uchar) and 16 bits (ushort) in all three encodings, "
    "with and without intensity, in point clouds and meshes") {
  const PlyEncoding encoding = GENERATE(PlyEncoding::kAscii, PlyEncoding::kBinaryLittleEndian,
                                        PlyEncoding::kBinaryBigEndian);
  const int bits = GENERATE(8, 16);
  const bool with_intensity = GENERATE(false, true);
  CAPTURE(formatName(encoding), bits, with_intensity);
  PointCloud in = trickyCloud(with_intensity);
  const unsigned top = (1u << bits) - 1;
  in.colour_bits = bits;
  for (std::size_t i = 0; i < in.size(); ++i) {
    in.colour.push_back({static_cast<std::uint16_t>(i == 0 ? top : i),
                         static_cast<std::uint16_t>((i * 97) % (top + 1)),
                         static_cast<std::uint16_t>(top - i)});
  }
  const std::string ply = ta::formats::writePly(in, encoding);
  const std::string type = bits == 8 ? "uchar" : "ushort";
  CHECK(ply.find("property " + type + " red\nproperty " + type + " green\nproperty " + type +
                 " blue\n") != std::string::npos);
  const auto out = ta::formats::readPly(ply);
  REQUIRE(out.ok());
  CHECK(out->colour_bits == bits);
  CHECK(out->colour == in.colour);
  CHECK(out->hasIntensity() == with_intensity);
  for (std::size_t i = 0; i < in.size(); ++i) {
    for (int k = 0; k < 3; ++k) CHECK(sameBits(out->points_s[i][k], in.points_s[i][k]));
  }

  ta::Mesh mesh;
  mesh.vertices_s = in.points_s;
  mesh.triangles = {{0, 1, 2}, {2, 3, 4}};
  mesh.colour = in.colour;
  mesh.colour_bits = bits;
  const auto mesh_back = ta::formats::readPly(ta::formats::writeMeshPly(mesh));
  REQUIRE(mesh_back.ok());
  CHECK(mesh_back->colour == in.colour);
  CHECK(mesh_back->colour_bits == bits);
}

TEST_CASE("PLY colour of another type, with a channel missing or out of range is refused") {
  const std::string head =
      "ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty "
      "float z\n";
  const ta::Error floats =
      plyError(head +
               "property float red\nproperty float green\nproperty float blue\nend_header\n1 2 3 "
               "0.5 0.5 0.5\n");
  CHECK(floats.where == "ply: line 3");
  CHECK_THAT(floats.detail,
             Catch::Contains("all be uchar or all ushort") && Catch::Contains("'red'"));
  const ta::Error mixed =
      plyError(head +
               "property uchar red\nproperty ushort green\nproperty uchar blue\nend_header\n1 2 3 "
               "1 2 3\n");
  CHECK(mixed.where == "ply: line 3");
  CHECK_THAT(mixed.detail, Catch::Contains("'green' is not"));
  const ta::Error missing =
      plyError(head + "property uchar red\nproperty uchar green\nend_header\n1 2 3 1 2\n");
  CHECK(missing.where == "ply: line 3");
  CHECK(missing.detail == "vertex element has a colour but no 'blue' property");
  const ta::Error over =
      plyError(head +
               "property uchar red\nproperty uchar green\nproperty uchar blue\nend_header\n1 2 3 "
               "1 256 3\n");
  CHECK(over.where == "ply: line 11");
  CHECK(over.detail == "colour 'green' value '256' is not a whole number in 0..255");
  const ta::Error fraction =
      plyError(head +
               "property ushort red\nproperty ushort green\nproperty ushort blue\nend_header\n1 2 "
               "3 1.5 2 3\n");
  CHECK(fraction.where == "ply: line 11");
  CHECK_THAT(fraction.detail, Catch::Contains("0..65535"));
}
