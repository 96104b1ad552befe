// PCD reader (PCL's format as its documentation and io/pcd_io.cpp write it).
//
// Reading choices beyond the format's text:
// - Header keywords may come in any order, each once, DATA last; VERSION and
//   COUNT (1 per field) and VIEWPOINT (identity) and POINTS (WIDTH x HEIGHT)
//   may be left out; a POINTS that disagrees with WIDTH x HEIGHT is an error.
// - Field names may repeat except x, y, z, intensity and the colour (rgb or
//   rgba) (PCL pads with "_").
// - Ascii: one point per non-blank line; lines after the last point are
//   ignored. Binary: bytes after the last point are ignored.

#include "ta/formats/pcd.hpp"

#include <Eigen/Geometry>
#include <bit>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <vector>

#include "ta/core/bounds.hpp"
#include "ta/formats/lzf.hpp"
#include "ta/formats/text_scan.hpp"

namespace ta::formats {
namespace {

using text::showText;

// A field's value type: PCL's TYPE letter and SIZE.
struct PcdField {
  std::string name;
  std::size_t size = 4;
  char type = 'F';
  std::size_t count = 1;
  std::size_t offset = 0;  // within a point (binary), or first value index (ascii)
};

enum class PcdData { kAscii, kBinary, kBinaryCompressed };

struct PcdHeader {
  std::vector<PcdField> fields;
  std::uint64_t width = 0;
  std::uint64_t height = 0;
  std::uint64_t points = 0;
  Pose viewpoint;
  PcdData data = PcdData::kAscii;
  std::size_t point_bytes = 0;  // sum of size x count
  std::size_t values = 0;       // sum of count (ascii tokens per point)
  std::size_t body_offset = 0;
  std::size_t header_lines = 0;
  int x = -1, y = -1, z = -1, intensity = -1;
  int rgb = -1;  // `rgb` or `rgba`: 0x(AA)RRGGBB packed in a float or uint32
};

std::string lineWhere(std::size_t line_no) {
  return "pcd: line " + std::to_string(line_no);
}
std::string byteWhere(std::size_t offset) {
  return "pcd: byte " + std::to_string(offset);
}

// Fields and values per point are bounded so that sums never overflow.
constexpr std::size_t kMaxFields = 1024;
constexpr std::uint64_t kMaxCount = std::uint64_t{1} << 20;

Status parseCountToken(std::string_view token, std::uint64_t& out, std::size_t line_no,
                       std::string_view what) {
  switch (text::parseCount(token, out)) {
    case text::CountParse::kOk:
      return {};
    case text::CountParse::kNotANumber:
      return Error::invalid(lineWhere(line_no),
                            std::string(what) + " is not a number: " + showText(token));
    case text::CountParse::kNegative:
      return Error::invalid(lineWhere(line_no),
                            std::string(what) + " is negative: " + showText(token));
    case text::CountParse::kTooLarge:
      return Error::invalid(lineWhere(line_no),
                            std::string(what) + " is too large: " + showText(token));
  }
  return {};
}

std::vector<std::string_view> tokensOf(std::string_view rest) {
  std::vector<std::string_view> out;
  for (std::string_view t = text::nextToken(rest, text::isSpace); !t.empty();
       t = text::nextToken(rest, text::isSpace))
    out.push_back(t);
  return out;
}

bool validType(char type, std::size_t size) {
  if (type == 'F') return size == 4 || size == 8;
  if (type == 'I' || type == 'U') return size == 1 || size == 2 || size == 4 || size == 8;
  return false;
}

Status finishHeader(PcdHeader& h, std::size_t line_no, bool have_points, std::size_t counts_given) {
  if (h.fields.empty()) return Error::invalid(lineWhere(line_no), "missing FIELDS line");
  if (counts_given != 0 && counts_given != h.fields.size()) {
    return Error::invalid(lineWhere(line_no), "COUNT has " + std::to_string(counts_given) +
                                                  " values for " + std::to_string(h.fields.size()) +
                                                  " fields");
  }
  std::size_t offset = 0;
  std::size_t values = 0;
  for (std::size_t i = 0; i < h.fields.size(); ++i) {
    PcdField& f = h.fields[i];
    if (!validType(f.type, f.size)) {
      return Error::invalid(lineWhere(line_no), "field " + showText(f.name) + " has TYPE " +
                                                    std::string(1, f.type) + " of SIZE " +
                                                    std::to_string(f.size) +
                                                    " (F takes 4 or 8, I and U 1, 2, 4 or 8)");
    }
    f.offset = offset;
    offset += f.size * f.count;
    values += f.count;
    int* slot = nullptr;
    if (f.name == "x") slot = &h.x;
    if (f.name == "y") slot = &h.y;
    if (f.name == "z") slot = &h.z;
    if (f.name == "intensity") slot = &h.intensity;
    if (f.name == "rgb" || f.name == "rgba") {
      // PCL packs the colour's bytes into one 4-byte value, a float or a
      // uint32, whichever the writer chose.
      if (f.size != 4 || (f.type != 'F' && f.type != 'U')) {
        return Error::invalid(lineWhere(line_no), "colour field " + showText(f.name) +
                                                      " has TYPE " + std::string(1, f.type) +
                                                      " of SIZE " + std::to_string(f.size) +
                                                      " (a packed colour is F 4 or U 4)");
      }
      if (h.rgb >= 0) return Error::invalid(lineWhere(line_no), "two colour fields (rgb, rgba)");
      h.rgb = static_cast<int>(i);
      continue;
    }
    if (slot == nullptr) continue;
    if (*slot >= 0)
      return Error::invalid(lineWhere(line_no), "two fields named " + showText(f.name));
    *slot = static_cast<int>(i);
  }
  for (const auto& [slot, name] : {std::pair{h.x, "x"}, {h.y, "y"}, {h.z, "z"}}) {
    if (slot < 0)
      return Error::invalid(lineWhere(line_no), std::string("no field named '") + name + "'");
  }
  h.point_bytes = offset;
  h.values = values;
  if (h.height != 0 && h.width > std::numeric_limits<std::uint64_t>::max() / h.height) {
    return Error::invalid(lineWhere(line_no), "WIDTH x HEIGHT overflows");
  }
  const std::uint64_t wh = h.width * h.height;
  if (have_points && h.points != wh) {
    return Error::invalid(lineWhere(line_no), "POINTS " + std::to_string(h.points) +
                                                  " is not WIDTH x HEIGHT = " + std::to_string(wh));
  }
  h.points = wh;
  return {};
}

Result<PcdHeader> parseHeader(std::string_view bytes) {
  if (bytes.empty()) return Error::invalid(lineWhere(1), "empty input");
  PcdHeader h;
  text::LineCursor cursor(bytes);
  std::string_view line;
  // Which keywords were seen, so that each comes once.
  bool seen_version = false, seen_size = false, seen_type = false, seen_count = false;
  bool seen_width = false, seen_height = false, seen_viewpoint = false, seen_points = false;
  std::size_t counts_given = 0;
  const auto once = [](bool& seen, std::size_t line_no, std::string_view keyword) -> Status {
    if (seen) return Error::invalid(lineWhere(line_no), "second " + std::string(keyword) + " line");
    seen = true;
    return {};
  };
  while (cursor.next(line)) {
    const std::size_t line_no = cursor.lineNo();
    std::string_view rest = line;
    const std::string_view keyword = text::nextToken(rest, text::isSpace);
    if (keyword.empty() || keyword.front() == '#') continue;
    const std::vector<std::string_view> args = tokensOf(rest);
    const auto per_field = [&](std::string_view name) -> Status {
      if (h.fields.empty())
        return Error::invalid(lineWhere(line_no), std::string(name) + " before FIELDS");
      if (args.size() != h.fields.size()) {
        return Error::invalid(lineWhere(line_no), std::string(name) + " has " +
                                                      std::to_string(args.size()) + " values for " +
                                                      std::to_string(h.fields.size()) + " fields");
      }
      return {};
    };
    if (keyword == "VERSION") {
      TA_RETURN_IF_ERROR(once(seen_version, line_no, keyword));
      if (args.size() != 1 ||
          (args[0] != "0.7" && args[0] != ".7" && args[0] != "0.6" && args[0] != ".6")) {
        return Error::invalid(lineWhere(line_no),
                              "unsupported version " + showText(rest) + " (0.6 and 0.7 are read)");
      }
    } else if (keyword == "FIELDS" || keyword == "COLUMNS") {
      if (!h.fields.empty()) return Error::invalid(lineWhere(line_no), "second FIELDS line");
      if (args.empty()) return Error::invalid(lineWhere(line_no), "FIELDS names no field");
      if (args.size() > kMaxFields) {
        return Error::invalid(lineWhere(line_no),
                              "more than " + std::to_string(kMaxFields) + " fields");
      }
      for (const auto name : args) h.fields.push_back({std::string(name)});
    } else if (keyword == "SIZE") {
      TA_RETURN_IF_ERROR(once(seen_size, line_no, keyword));
      TA_RETURN_IF_ERROR(per_field(keyword));
      for (std::size_t i = 0; i < args.size(); ++i) {
        std::uint64_t size = 0;
        TA_RETURN_IF_ERROR(parseCountToken(args[i], size, line_no, "SIZE"));
        if (size > 8) {
          return Error::invalid(lineWhere(line_no), "SIZE " + showText(args[i]) + " of field " +
                                                        showText(h.fields[i].name) +
                                                        " is not 1, 2, 4 or 8");
        }
        h.fields[i].size = static_cast<std::size_t>(size);
      }
    } else if (keyword == "TYPE") {
      TA_RETURN_IF_ERROR(once(seen_type, line_no, keyword));
      TA_RETURN_IF_ERROR(per_field(keyword));
      for (std::size_t i = 0; i < args.size(); ++i) {
        if (args[i].size() != 1 || (args[i] != "F" && args[i] != "I" && args[i] != "U")) {
          return Error::invalid(lineWhere(line_no),
                                "TYPE " + showText(args[i]) + " is not F, I or U");
        }
        h.fields[i].type = args[i].front();
      }
    } else if (keyword == "COUNT") {
      TA_RETURN_IF_ERROR(once(seen_count, line_no, keyword));
      TA_RETURN_IF_ERROR(per_field(keyword));
      for (std::size_t i = 0; i < args.size(); ++i) {
        std::uint64_t count = 0;
        TA_RETURN_IF_ERROR(parseCountToken(args[i], count, line_no, "COUNT"));
        if (count == 0 || count > kMaxCount) {
          return Error::invalid(lineWhere(line_no), "COUNT " + showText(args[i]) + " of field " +
                                                        showText(h.fields[i].name) +
                                                        " is not in 1.." +
                                                        std::to_string(kMaxCount));
        }
        h.fields[i].count = static_cast<std::size_t>(count);
      }
      counts_given = args.size();
    } else if (keyword == "WIDTH" || keyword == "HEIGHT" || keyword == "POINTS") {
      bool& seen = keyword == "WIDTH"    ? seen_width
                   : keyword == "HEIGHT" ? seen_height
                                         : seen_points;
      std::uint64_t& value = keyword == "WIDTH"    ? h.width
                             : keyword == "HEIGHT" ? h.height
                                                   : h.points;
      TA_RETURN_IF_ERROR(once(seen, line_no, keyword));
      if (args.size() != 1)
        return Error::invalid(lineWhere(line_no), std::string(keyword) + " takes one number");
      TA_RETURN_IF_ERROR(parseCountToken(args[0], value, line_no, keyword));
    } else if (keyword == "VIEWPOINT") {
      TA_RETURN_IF_ERROR(once(seen_viewpoint, line_no, keyword));
      if (args.size() != 7) {
        return Error::invalid(lineWhere(line_no),
                              "VIEWPOINT takes 7 numbers (tx ty tz qw qx qy qz), line has " +
                                  std::to_string(args.size()));
      }
      double v[7] = {};
      for (int k = 0; k < 7; ++k) {
        if (!text::parseReal(args[k], v[k]))
          return Error::invalid(lineWhere(line_no),
                                "VIEWPOINT value " + showText(args[k]) + " is not a number");
      }
      Pose pose;
      pose.translation_m = {v[0], v[1], v[2]};
      pose.rotation = Eigen::Quaterniond(v[3], v[4], v[5], v[6]);
      TA_ASSIGN_OR_RETURN(h.viewpoint, normalizedPose(pose, lineWhere(line_no) + ": VIEWPOINT"));
    } else if (keyword == "DATA") {
      if (args.size() != 1) return Error::invalid(lineWhere(line_no), "DATA takes one word");
      if (args[0] == "ascii") {
        h.data = PcdData::kAscii;
      } else if (args[0] == "binary") {
        h.data = PcdData::kBinary;
      } else if (args[0] == "binary_compressed") {
        h.data = PcdData::kBinaryCompressed;
      } else {
        return Error::invalid(lineWhere(line_no), "DATA " + showText(args[0]) +
                                                      " is not ascii, binary or binary_compressed");
      }
      if (!seen_size) return Error::invalid(lineWhere(line_no), "missing SIZE line");
      if (!seen_type) return Error::invalid(lineWhere(line_no), "missing TYPE line");
      if (!seen_width) return Error::invalid(lineWhere(line_no), "missing WIDTH line");
      if (!seen_height) return Error::invalid(lineWhere(line_no), "missing HEIGHT line");
      TA_RETURN_IF_ERROR(finishHeader(h, line_no, seen_points, counts_given));
      h.body_offset = cursor.offset();
      h.header_lines = line_no;
      return h;
    } else {
      return Error::invalid(lineWhere(line_no), "unknown header keyword " + showText(keyword));
    }
  }
  return Error::invalid(lineWhere(cursor.lineNo()), "missing DATA line");
}

// Converts without the undefined behaviour of casting an out-of-range double.
float toFloat(double v) {
  constexpr double kMax = std::numeric_limits<float>::max();
  if (v > kMax) return std::numeric_limits<float>::infinity();
  if (v < -kMax) return -std::numeric_limits<float>::infinity();
  return static_cast<float>(v);
}

// One little-endian value of a field's type.
double loadValue(const char* p, const PcdField& f) {
  std::uint64_t bits = 0;
  for (std::size_t k = 0; k < f.size; ++k)
    bits |= static_cast<std::uint64_t>(static_cast<unsigned char>(p[k])) << (8 * k);
  if (f.type == 'F') {
    if (f.size == 4) return std::bit_cast<float>(static_cast<std::uint32_t>(bits));
    return std::bit_cast<double>(bits);
  }
  if (f.type == 'U') return static_cast<double>(bits);
  // Sign-extend from the field's width.
  const unsigned shift = static_cast<unsigned>(64 - 8 * f.size);
  return static_cast<double>(static_cast<std::int64_t>(bits << shift) >> shift);
}

// Takes file-frame points into the sensor frame: p_s = R^T (p_f - t).
class ToSensor {
 public:
  explicit ToSensor(const Pose& viewpoint)
      : r_t_(viewpoint.rotation.toRotationMatrix().transpose()),
        t_(viewpoint.translation_m),
        identity_(viewpoint.translation_m.isZero() &&
                  viewpoint.rotation.coeffs() == Eigen::Quaterniond::Identity().coeffs()) {}

  Eigen::Vector3f operator()(double x, double y, double z) const {
    if (identity_) return {toFloat(x), toFloat(y), toFloat(z)};
    const Eigen::Vector3d p = r_t_ * (Eigen::Vector3d(x, y, z) - t_);
    return {toFloat(p.x()), toFloat(p.y()), toFloat(p.z())};
  }

 private:
  Eigen::Matrix3d r_t_;
  Eigen::Vector3d t_;
  bool identity_;
};

void resize(const PcdHeader& h, PointCloud& cloud) {
  cloud.points_s.resize(h.points);
  if (h.intensity >= 0) cloud.intensity.resize(h.points);
  if (h.rgb >= 0) {
    cloud.colour.resize(h.points);
    cloud.colour_bits = 8;
  }
}

// The colour packed as 0x(AA)RRGGBB in a value's 4 bytes (alpha dropped).
Rgb unpackRgb(std::uint32_t packed) {
  return {static_cast<std::uint16_t>((packed >> 16) & 0xFF),
          static_cast<std::uint16_t>((packed >> 8) & 0xFF),
          static_cast<std::uint16_t>(packed & 0xFF)};
}

// An ascii packed colour: PCL writes it as the uint32 of its bytes even for
// a float field (many opaque colours' bits are a NaN); older writers wrote
// the float itself (a denormal such as 2.3e-38, never a whole number but 0).
bool parsePackedRgb(std::string_view token, std::uint32_t& packed) {
  std::uint64_t whole = 0;
  if (text::parseCount(token, whole) == text::CountParse::kOk) {
    if (whole > 0xFFFFFFFFu) return false;
    packed = static_cast<std::uint32_t>(whole);
    return true;
  }
  float value = 0;
  if (!text::parseReal(token, value)) return false;
  packed = std::bit_cast<std::uint32_t>(value);
  return true;
}

Status readAscii(std::string_view bytes, const PcdHeader& h, PointCloud& cloud) {
  text::LineCursor cursor(bytes, h.body_offset, h.header_lines);
  // Each value takes a character and a separator (the last maybe none).
  const std::uint64_t min_chars = 2 * h.values;
  if (h.points > (cursor.remaining() + 1) / min_chars) {
    return Error::invalid(lineWhere(h.header_lines + 1),
                          "truncated: " + std::to_string(h.points) + " points declared, only " +
                              std::to_string(cursor.remaining()) + " bytes of data");
  }
  resize(h, cloud);
  const ToSensor to_sensor(h.viewpoint);
  // Where x, y, z and intensity sit among a line's values.
  std::size_t index[5] = {};
  const int wanted[5] = {h.x, h.y, h.z, h.intensity, h.rgb};
  {
    std::size_t value = 0;
    for (std::size_t i = 0; i < h.fields.size(); ++i) {
      for (int k = 0; k < 5; ++k) {
        if (wanted[k] == static_cast<int>(i)) index[k] = value;
      }
      value += h.fields[i].count;
    }
  }
  for (std::uint64_t i = 0; i < h.points; ++i) {
    std::string_view line;
    bool found = false;
    while (cursor.next(line)) {
      std::string_view probe = line;
      if (!text::nextToken(probe, text::isSpace).empty()) {
        found = true;
        break;
      }
    }
    if (!found) {
      return Error::invalid(lineWhere(cursor.lineNo() + 1),
                            "truncated: " + std::to_string(h.points) +
                                " points declared, data ends after " + std::to_string(i));
    }
    const std::size_t line_no = cursor.lineNo();
    double xyzi[4] = {0, 0, 0, 0};
    std::string_view rest = line;
    for (std::size_t v = 0; v < h.values; ++v) {
      const std::string_view token = text::nextToken(rest, text::isSpace);
      if (token.empty()) {
        return Error::invalid(lineWhere(line_no), "too few values: " + std::to_string(v) + " of " +
                                                      std::to_string(h.values));
      }
      if (h.rgb >= 0 && index[4] == v) {
        std::uint32_t packed = 0;
        if (!parsePackedRgb(token, packed)) {
          return Error::invalid(lineWhere(line_no), "colour " + showText(token) +
                                                        " is neither a packed uint32 nor a float");
        }
        cloud.colour[i] = unpackRgb(packed);
        continue;
      }
      double value = 0;
      if (!text::parseReal(token, value))
        return Error::invalid(lineWhere(line_no), "value " + showText(token) + " is not a number");
      for (int k = 0; k < 4; ++k) {
        if (wanted[k] >= 0 && index[k] == v) xyzi[k] = value;
      }
    }
    if (!text::nextToken(rest, text::isSpace).empty()) {
      return Error::invalid(lineWhere(line_no),
                            "too many values: the fields take " + std::to_string(h.values));
    }
    cloud.points_s[i] = to_sensor(xyzi[0], xyzi[1], xyzi[2]);
    if (h.intensity >= 0) cloud.intensity[i] = toFloat(xyzi[3]);
  }
  return {};
}

// Reads points from `data`, where field f of point i starts at
// base[f] + i * stride[f] (interleaved: one stride; compressed: per field).
void readLaidOut(std::string_view data, const PcdHeader& h, const std::size_t* base,
                 const std::size_t* stride, PointCloud& cloud) {
  resize(h, cloud);
  const ToSensor to_sensor(h.viewpoint);
  const PcdField& fx = h.fields[static_cast<std::size_t>(h.x)];
  const PcdField& fy = h.fields[static_cast<std::size_t>(h.y)];
  const PcdField& fz = h.fields[static_cast<std::size_t>(h.z)];
  for (std::uint64_t i = 0; i < h.points; ++i) {
    const double x = loadValue(data.data() + base[0] + i * stride[0], fx);
    const double y = loadValue(data.data() + base[1] + i * stride[1], fy);
    const double z = loadValue(data.data() + base[2] + i * stride[2], fz);
    cloud.points_s[i] = to_sensor(x, y, z);
    if (h.intensity >= 0) {
      const PcdField& fi = h.fields[static_cast<std::size_t>(h.intensity)];
      cloud.intensity[i] = toFloat(loadValue(data.data() + base[3] + i * stride[3], fi));
    }
    if (h.rgb >= 0) {
      // The value's bytes, whichever its type (F or U, both 4 bytes).
      const char* p = data.data() + base[4] + i * stride[4];
      std::uint32_t packed = 0;
      for (int k = 0; k < 4; ++k)
        packed |= static_cast<std::uint32_t>(static_cast<unsigned char>(p[k])) << (8 * k);
      cloud.colour[i] = unpackRgb(packed);
    }
  }
}

const PcdField& fieldOf(const PcdHeader& h, int k) {
  const int slots[5] = {h.x, h.y, h.z, h.intensity, h.rgb};
  return h.fields[static_cast<std::size_t>(slots[k] < 0 ? h.x : slots[k])];
}

Status readBinary(std::string_view bytes, const PcdHeader& h, PointCloud& cloud) {
  const std::uint64_t remaining = bytes.size() - h.body_offset;
  if (h.points > remaining / h.point_bytes) {
    return Error::invalid(byteWhere(h.body_offset + remaining / h.point_bytes * h.point_bytes),
                          "truncated: " + std::to_string(h.points) + " points of " +
                              std::to_string(h.point_bytes) + " bytes declared, data ends after " +
                              std::to_string(remaining / h.point_bytes));
  }
  std::size_t base[5], stride[5];
  for (int k = 0; k < 5; ++k) {
    base[k] = fieldOf(h, k).offset;
    stride[k] = h.point_bytes;
  }
  readLaidOut(bytes.substr(h.body_offset), h, base, stride, cloud);
  return {};
}

std::uint32_t loadU32(const char* p) {
  std::uint32_t v = 0;
  for (int k = 0; k < 4; ++k)
    v |= static_cast<std::uint32_t>(static_cast<unsigned char>(p[k])) << (8 * k);
  return v;
}

// LZF expands at most 88-fold: a 3-byte back reference yields 264 bytes.
constexpr std::uint64_t kLzfMaxRatio = 88;

Status readCompressed(std::string_view bytes, const PcdHeader& h, PointCloud& cloud) {
  const std::size_t at = h.body_offset;
  if (bytes.size() - at < 8) {
    return Error::invalid(byteWhere(at),
                          "truncated: binary_compressed data needs its two 4-byte sizes");
  }
  const std::uint64_t compressed_size = loadU32(bytes.data() + at);
  const std::uint64_t raw_size = loadU32(bytes.data() + at + 4);
  // Divided rather than multiplied: points x point_bytes may overflow.
  if (raw_size % h.point_bytes != 0 || raw_size / h.point_bytes != h.points) {
    return Error::invalid(byteWhere(at + 4), "uncompressed size " + std::to_string(raw_size) +
                                                 " is not " + std::to_string(h.points) +
                                                 " points x " + std::to_string(h.point_bytes) +
                                                 " bytes");
  }
  if (compressed_size > bytes.size() - at - 8) {
    return Error::invalid(
        byteWhere(at), "truncated: compressed size " + std::to_string(compressed_size) + ", only " +
                           std::to_string(bytes.size() - at - 8) + " bytes follow");
  }
  if (raw_size > compressed_size * kLzfMaxRatio) {
    return Error::invalid(byteWhere(at + 4), "uncompressed size " + std::to_string(raw_size) +
                                                 " is more than LZF can make of " +
                                                 std::to_string(compressed_size) + " bytes");
  }
  if (raw_size == 0) {
    resize(h, cloud);
    return {};
  }
  TA_ASSIGN_OR_RETURN(const std::string raw,
                      decompressLzf(bytes.substr(at + 8, compressed_size),
                                    static_cast<std::size_t>(raw_size), "pcd", at + 8));
  // PCL stores the fields one after another, each for every point.
  std::size_t base[5], stride[5];
  for (int k = 0; k < 5; ++k) {
    const PcdField& f = fieldOf(h, k);
    base[k] = static_cast<std::size_t>(f.offset * h.points);
    stride[k] = f.size * f.count;
  }
  readLaidOut(raw, h, base, stride, cloud);
  return {};
}

}  // namespace

bool looksLikePcd(std::string_view bytes) {
  text::LineCursor cursor(bytes.substr(0, 4096));
  std::string_view line;
  while (cursor.next(line)) {
    std::string_view rest = line;
    const std::string_view keyword = text::nextToken(rest, text::isSpace);
    if (keyword.empty() || keyword.front() == '#') continue;
    return keyword == "VERSION" || keyword == "FIELDS";
  }
  return false;
}

Result<PcdCloud> readPcd(std::string_view bytes) {
  TA_ASSIGN_OR_RETURN(const PcdHeader header, parseHeader(bytes));
  PcdCloud out;
  out.viewpoint = header.viewpoint;
  Status status;
  switch (header.data) {
    case PcdData::kAscii:
      status = readAscii(bytes, header, out.cloud);
      break;
    case PcdData::kBinary:
      status = readBinary(bytes, header, out.cloud);
      break;
    case PcdData::kBinaryCompressed:
      status = readCompressed(bytes, header, out.cloud);
      break;
  }
  if (!status.ok()) return status.error();
  return out;
}

}  // namespace ta::formats
