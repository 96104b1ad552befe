// LAS reader, from the ASPRS LAS 1.4 specification (R15), whose public header
// block begins with the 1.2 header and grows by fields at its end (1.3: the
// waveform record's start; 1.4: extended VLRs and 64-bit point counts).
//
// Reading choices beyond the specification's text:
// - Version 1.4: the 64-bit point count is the count; a legacy 32-bit count
//   that is neither 0 nor the same number is an error.
// - Records longer than their format's minimum (extra bytes) are accepted;
//   bytes after the last record (extended VLRs, waveforms) are ignored.

#include "ta/formats/las.hpp"

#include <bit>
#include <cmath>
#include <cstdint>
#include <limits>
#include <string>

namespace ta::formats {
namespace {

std::string byteWhere(std::size_t offset) {
  return "las: byte " + std::to_string(offset);
}

template <typename U>
U loadLe(std::string_view bytes, std::size_t at) {
  std::uint64_t v = 0;
  for (std::size_t k = 0; k < sizeof(U); ++k)
    v |= static_cast<std::uint64_t>(static_cast<unsigned char>(bytes[at + k])) << (8 * k);
  return static_cast<U>(v);
}

double loadF64(std::string_view bytes, std::size_t at) {
  return std::bit_cast<double>(loadLe<std::uint64_t>(bytes, at));
}

// Public header block field offsets (bytes from the start of the file).
constexpr std::size_t kVersionMajor = 24;
constexpr std::size_t kVersionMinor = 25;
constexpr std::size_t kHeaderSize = 94;
constexpr std::size_t kOffsetToPoints = 96;
constexpr std::size_t kPointFormat = 104;
constexpr std::size_t kRecordLength = 105;
constexpr std::size_t kLegacyPointCount = 107;
constexpr std::size_t kScale = 131;   // x, y, z doubles
constexpr std::size_t kOffset = 155;  // x, y, z doubles
constexpr std::size_t kPointCount14 = 247;

// Header sizes by minor version: 1.2, 1.3, 1.4.
constexpr std::size_t kHeaderBytes[] = {227, 235, 375};
// The shortest record of each point data format 0-10.
constexpr std::size_t kRecordBytes[] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};
// Where each format's red, green, blue (three uint16) start in a record; 0
// for the formats without colour.
constexpr std::size_t kRgbAt[] = {0, 0, 20, 28, 0, 28, 0, 30, 30, 0, 30};

float toFloat(double v) {
  constexpr double kMax = std::numeric_limits<float>::max();
  if (v > kMax) return std::numeric_limits<float>::infinity();
  if (v < -kMax) return -std::numeric_limits<float>::infinity();
  return static_cast<float>(v);
}

}  // namespace

std::string lazConversionHint() {
  return "LAZ (compressed LAS) is not read here; convert it to LAS first, e.g. "
         "'las2las -i scan.laz -o scan.las' (LAStools) or 'pdal translate scan.laz scan.las'";
}

bool isLaz(std::string_view bytes) {
  return bytes.size() > kPointFormat && bytes.substr(0, 4) == "LASF" &&
         (static_cast<unsigned char>(bytes[kPointFormat]) & 0xc0) != 0;
}

Result<PointCloud> readLas(std::string_view bytes, const Pose& T_WS) {
  if (bytes.size() < 4 || bytes.substr(0, 4) != "LASF")
    return Error::invalid(byteWhere(0), "not a LAS file: it does not open with 'LASF'");
  if (bytes.size() < kHeaderBytes[0]) {
    return Error::invalid(byteWhere(bytes.size()), "truncated: the file is " +
                                                       std::to_string(bytes.size()) +
                                                       " bytes, shorter than a LAS header (227)");
  }
  const unsigned major = static_cast<unsigned char>(bytes[kVersionMajor]);
  const unsigned minor = static_cast<unsigned char>(bytes[kVersionMinor]);
  if (major != 1) {
    return Error::invalid(byteWhere(kVersionMajor), "LAS version " + std::to_string(major) + "." +
                                                        std::to_string(minor) +
                                                        " does not exist (1.0-1.4 do)");
  }
  if (minor < 2 || minor > 4) {
    return Error::unsupported(byteWhere(kVersionMajor), "LAS version " + std::to_string(major) +
                                                            "." + std::to_string(minor) +
                                                            " (1.2, 1.3 and 1.4 are read)");
  }
  const unsigned format_byte = static_cast<unsigned char>(bytes[kPointFormat]);
  // LASzip marks compressed points with bit 7 (and bit 6 in some versions).
  if ((format_byte & 0xc0) != 0)
    return Error::unsupported(byteWhere(kPointFormat), lazConversionHint());
  const unsigned format = format_byte;
  if (format > 10) {
    return Error::invalid(
        byteWhere(kPointFormat),
        "point data format " + std::to_string(format_byte) + " (0-10 are defined)");
  }
  if ((format >= 6 && minor < 4) || ((format == 4 || format == 5) && minor < 3)) {
    return Error::invalid(byteWhere(kPointFormat), "point data format " + std::to_string(format) +
                                                       " does not exist in LAS 1." +
                                                       std::to_string(minor));
  }
  const std::size_t header_size = loadLe<std::uint16_t>(bytes, kHeaderSize);
  const std::size_t min_header = kHeaderBytes[minor - 2];
  if (header_size < min_header) {
    return Error::invalid(byteWhere(kHeaderSize),
                          "header size " + std::to_string(header_size) + " is less than LAS 1." +
                              std::to_string(minor) + "'s " + std::to_string(min_header));
  }
  if (bytes.size() < header_size) {
    return Error::invalid(byteWhere(bytes.size()),
                          "truncated: the header is " + std::to_string(header_size) +
                              " bytes, the file " + std::to_string(bytes.size()));
  }
  const std::size_t points_at = loadLe<std::uint32_t>(bytes, kOffsetToPoints);
  if (points_at < header_size || points_at > bytes.size()) {
    return Error::invalid(byteWhere(kOffsetToPoints),
                          "offset to point data " + std::to_string(points_at) +
                              " is outside the file after its header (" +
                              std::to_string(header_size) + ".." + std::to_string(bytes.size()) +
                              ")");
  }
  const std::size_t record = loadLe<std::uint16_t>(bytes, kRecordLength);
  if (record < kRecordBytes[format]) {
    return Error::invalid(byteWhere(kRecordLength),
                          "point record length " + std::to_string(record) +
                              " is shorter than format " + std::to_string(format) + "'s " +
                              std::to_string(kRecordBytes[format]) + " bytes");
  }
  std::uint64_t count = loadLe<std::uint32_t>(bytes, kLegacyPointCount);
  if (minor == 4) {
    const std::uint64_t count14 = loadLe<std::uint64_t>(bytes, kPointCount14);
    if (count != 0 && count != count14) {
      return Error::invalid(byteWhere(kLegacyPointCount),
                            "legacy point count " + std::to_string(count) +
                                " differs from the point count " + std::to_string(count14));
    }
    count = count14;
  }
  const std::uint64_t available = (bytes.size() - points_at) / record;
  if (count > available) {
    return Error::invalid(byteWhere(points_at + available * record),
                          "truncated: " + std::to_string(count) +
                              " points declared, data ends after " + std::to_string(available));
  }
  double scale[3], offset[3];
  const char* axis = "xyz";
  for (int k = 0; k < 3; ++k) {
    scale[k] = loadF64(bytes, kScale + 8 * static_cast<std::size_t>(k));
    offset[k] = loadF64(bytes, kOffset + 8 * static_cast<std::size_t>(k));
    if (!std::isfinite(scale[k]) || scale[k] == 0) {
      return Error::invalid(byteWhere(kScale + 8 * static_cast<std::size_t>(k)),
                            std::string(1, axis[k]) + " scale factor is zero or not finite");
    }
    if (!std::isfinite(offset[k])) {
      return Error::invalid(byteWhere(kOffset + 8 * static_cast<std::size_t>(k)),
                            std::string(1, axis[k]) + " offset is not finite");
    }
  }

  const Eigen::Matrix3d r_t = T_WS.rotation.toRotationMatrix().transpose();
  PointCloud cloud;
  cloud.points_s.resize(count);
  cloud.intensity.resize(count);
  const std::size_t rgb_at = kRgbAt[format];
  if (rgb_at != 0) {
    // LAS colour is 16 bits a channel (the specification asks writers of
    // 8-bit colour to scale it up), so it is kept at 16 bits as it is.
    cloud.colour.resize(count);
    cloud.colour_bits = 16;
  }
  for (std::uint64_t i = 0; i < count; ++i) {
    const std::size_t at = points_at + i * record;
    const Eigen::Vector3d p_w(
        static_cast<std::int32_t>(loadLe<std::uint32_t>(bytes, at)) * scale[0] + offset[0],
        static_cast<std::int32_t>(loadLe<std::uint32_t>(bytes, at + 4)) * scale[1] + offset[1],
        static_cast<std::int32_t>(loadLe<std::uint32_t>(bytes, at + 8)) * scale[2] + offset[2]);
    const Eigen::Vector3d p_s = r_t * (p_w - T_WS.translation_m);
    cloud.points_s[i] = {toFloat(p_s.x()), toFloat(p_s.y()), toFloat(p_s.z())};
    cloud.intensity[i] = loadLe<std::uint16_t>(bytes, at + 12);
    if (rgb_at != 0) {
      for (std::size_t k = 0; k < 3; ++k)
        cloud.colour[i][k] = loadLe<std::uint16_t>(bytes, at + rgb_at + 2 * k);
    }
  }
  return cloud;
}

}  // namespace ta::formats
