// PLY reader and writer (Greg Turk's format, as documented by Paul Bourke):
// ascii, binary_little_endian and binary_big_endian, any elements in any
// order, list properties skipped. Only the vertex element is kept.
//
// Reading choices beyond the format's text:
// - A vertex element with zero vertices reads as an empty cloud.
// - Ascii: one element per line; blank lines are skipped; non-empty lines
//   after the last declared element are ignored. Binary: bytes after the last
//   declared element are ignored.
// - Elements without properties occupy no bytes and no lines.

#include "ta/formats/ply.hpp"

#include <algorithm>
#include <bit>
#include <cassert>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <limits>
#include <string>
#include <string_view>
#include <vector>

#include "ta/formats/text_scan.hpp"

namespace ta::formats {
namespace {

using text::showText;

enum class ScalarType : std::uint8_t {
  kInt8,
  kUint8,
  kInt16,
  kUint16,
  kInt32,
  kUint32,
  kFloat32,
  kFloat64
};

struct TypeName {
  std::string_view name;
  ScalarType type;
};

constexpr TypeName kTypeNames[] = {
    {"char", ScalarType::kInt8},      {"int8", ScalarType::kInt8},
    {"uchar", ScalarType::kUint8},    {"uint8", ScalarType::kUint8},
    {"short", ScalarType::kInt16},    {"int16", ScalarType::kInt16},
    {"ushort", ScalarType::kUint16},  {"uint16", ScalarType::kUint16},
    {"int", ScalarType::kInt32},      {"int32", ScalarType::kInt32},
    {"uint", ScalarType::kUint32},    {"uint32", ScalarType::kUint32},
    {"float", ScalarType::kFloat32},  {"float32", ScalarType::kFloat32},
    {"double", ScalarType::kFloat64}, {"float64", ScalarType::kFloat64},
};

std::size_t sizeOf(ScalarType t) {
  switch (t) {
    case ScalarType::kInt8:
    case ScalarType::kUint8:
      return 1;
    case ScalarType::kInt16:
    case ScalarType::kUint16:
      return 2;
    case ScalarType::kInt32:
    case ScalarType::kUint32:
    case ScalarType::kFloat32:
      return 4;
    case ScalarType::kFloat64:
      return 8;
  }
  return 0;
}

bool isInteger(ScalarType t) {
  return t != ScalarType::kFloat32 && t != ScalarType::kFloat64;
}

struct PlyProperty {
  std::string name;
  ScalarType type = ScalarType::kFloat32;  // the item type for a list
  bool is_list = false;
  ScalarType count_type = ScalarType::kUint8;
};

struct PlyElement {
  std::string name;
  std::uint64_t count = 0;
  std::vector<PlyProperty> properties;
  std::size_t line_no = 0;  // the "element" line, for errors

  // Bytes one element takes at least in binary (lists counted as empty).
  std::uint64_t minBinaryBytes() const {
    std::uint64_t n = 0;
    for (const auto& p : properties) n += sizeOf(p.is_list ? p.count_type : p.type);
    return n;
  }
  bool hasList() const {
    for (const auto& p : properties) {
      if (p.is_list) return true;
    }
    return false;
  }
};

struct PlyHeader {
  PlyEncoding encoding = PlyEncoding::kAscii;
  std::vector<PlyElement> elements;
  std::size_t body_offset = 0;  // first byte after the end_header line
  std::size_t header_lines = 0;
};

// Which vertex properties feed the cloud (indices into the property list).
struct VertexLayout {
  std::size_t element = 0;
  int x = -1;
  int y = -1;
  int z = -1;
  int intensity = -1;
  int colour[3] = {-1, -1, -1};  // red, green, blue
  int colour_bits = 0;           // 8 (uchar) or 16 (ushort) with a colour
  bool hasColour() const { return colour_bits != 0; }
};

std::string lineWhere(std::size_t line_no) {
  return "ply: line " + std::to_string(line_no);
}
std::string byteWhere(std::size_t offset) {
  return "ply: byte " + std::to_string(offset);
}

bool parseType(std::string_view name, ScalarType& out) {
  for (const auto& t : kTypeNames) {
    if (t.name == name) {
      out = t.type;
      return true;
    }
  }
  return false;
}

std::string plural(const PlyElement& e) {
  return e.name == "vertex" ? std::string("vertices") : "'" + e.name + "' elements";
}

Result<PlyHeader> parseHeader(std::string_view bytes) {
  if (bytes.empty()) return Error::invalid(lineWhere(1), "empty input");
  text::LineCursor cursor(bytes);
  std::string_view line;
  cursor.next(line);
  {
    std::string_view rest = line;
    const std::string_view magic = text::nextToken(rest, text::isSpace);
    if (magic != "ply" || !text::nextToken(rest, text::isSpace).empty()) {
      return Error::invalid(lineWhere(1),
                            "not a PLY file: first line is " + showText(line) + ", expected 'ply'");
    }
  }
  PlyHeader header;
  bool have_format = false;
  while (cursor.next(line)) {
    const std::size_t line_no = cursor.lineNo();
    std::string_view rest = line;
    const std::string_view keyword = text::nextToken(rest, text::isSpace);
    if (keyword.empty() || keyword == "comment" || keyword == "obj_info") continue;
    if (double number = 0; text::parseReal(keyword, number)) {
      return Error::invalid(lineWhere(line_no),
                            "missing end_header before data line " + showText(line));
    }
    std::string_view tokens[6];
    std::size_t n = 0;
    for (std::string_view t = text::nextToken(rest, text::isSpace); !t.empty();
         t = text::nextToken(rest, text::isSpace)) {
      if (n == std::size(tokens)) {
        return Error::invalid(lineWhere(line_no), "too many words in " + showText(line));
      }
      tokens[n++] = t;
    }
    if (keyword == "format") {
      if (have_format) return Error::invalid(lineWhere(line_no), "second format line");
      if (n != 2)
        return Error::invalid(lineWhere(line_no), "format line needs a format and a version");
      if (tokens[0] == "ascii") {
        header.encoding = PlyEncoding::kAscii;
      } else if (tokens[0] == "binary_little_endian") {
        header.encoding = PlyEncoding::kBinaryLittleEndian;
      } else if (tokens[0] == "binary_big_endian") {
        header.encoding = PlyEncoding::kBinaryBigEndian;
      } else {
        return Error::invalid(lineWhere(line_no), "unknown format " + showText(tokens[0]));
      }
      if (tokens[1] != "1.0" && tokens[1] != "1") {
        return Error::invalid(lineWhere(line_no), "unsupported version " + showText(tokens[1]));
      }
      have_format = true;
    } else if (keyword == "element") {
      if (n != 2)
        return Error::invalid(lineWhere(line_no), "element line needs a name and a count");
      PlyElement element;
      element.name = std::string(tokens[0]);
      element.line_no = line_no;
      switch (text::parseCount(tokens[1], element.count)) {
        case text::CountParse::kOk:
          break;
        case text::CountParse::kNotANumber:
          return Error::invalid(lineWhere(line_no),
                                "count is not a number: " + showText(tokens[1]));
        case text::CountParse::kNegative:
          return Error::invalid(lineWhere(line_no), "count is negative: " + showText(tokens[1]));
        case text::CountParse::kTooLarge:
          return Error::invalid(lineWhere(line_no), "count is too large: " + showText(tokens[1]));
      }
      if (element.name == "vertex") {
        for (const auto& e : header.elements) {
          if (e.name == "vertex")
            return Error::invalid(lineWhere(line_no), "second vertex element");
        }
      }
      header.elements.push_back(std::move(element));
    } else if (keyword == "property") {
      if (header.elements.empty()) {
        return Error::invalid(lineWhere(line_no), "property before any element");
      }
      PlyProperty property;
      std::string_view type_name;
      if (n >= 1 && tokens[0] == "list") {
        if (n != 4) {
          return Error::invalid(lineWhere(line_no),
                                "list property needs a count type, an item type and a name");
        }
        if (!parseType(tokens[1], property.count_type)) {
          return Error::invalid(lineWhere(line_no),
                                "property type " + showText(tokens[1]) + " unknown");
        }
        if (!isInteger(property.count_type)) {
          return Error::invalid(lineWhere(line_no), "list count type " + showText(tokens[1]) +
                                                        " is not an integer type");
        }
        property.is_list = true;
        type_name = tokens[2];
        property.name = std::string(tokens[3]);
      } else {
        if (n != 2)
          return Error::invalid(lineWhere(line_no), "property line needs a type and a name");
        type_name = tokens[0];
        property.name = std::string(tokens[1]);
      }
      if (!parseType(type_name, property.type)) {
        return Error::invalid(lineWhere(line_no),
                              "property type " + showText(type_name) + " unknown");
      }
      header.elements.back().properties.push_back(std::move(property));
    } else if (keyword == "end_header") {
      if (n != 0) return Error::invalid(lineWhere(line_no), "text after end_header");
      if (!have_format) return Error::invalid(lineWhere(line_no), "missing format line");
      header.body_offset = cursor.offset();
      header.header_lines = line_no;
      return header;
    } else {
      return Error::invalid(lineWhere(line_no), "unknown header keyword " + showText(keyword));
    }
  }
  return Error::invalid(lineWhere(cursor.lineNo()), "missing end_header");
}

// The colour of the vertex element: red, green and blue all uchar (8 bits)
// or all ushort (16 bits), or none of them; alpha is not kept.
Status findColour(const PlyElement& element, VertexLayout& layout) {
  static constexpr const char* kNames[3] = {"red", "green", "blue"};
  int found = 0;
  for (int k = 0; k < 3; ++k) {
    for (std::size_t p = 0; p < element.properties.size(); ++p) {
      if (element.properties[p].name != kNames[k]) continue;
      if (layout.colour[k] >= 0) {
        return Error::invalid(lineWhere(element.line_no),
                              std::string("vertex element has two '") + kNames[k] + "' properties");
      }
      layout.colour[k] = static_cast<int>(p);
      ++found;
    }
  }
  if (found == 0) return {};
  for (int k = 0; k < 3; ++k) {
    if (layout.colour[k] < 0) {
      return Error::invalid(
          lineWhere(element.line_no),
          std::string("vertex element has a colour but no '") + kNames[k] + "' property");
    }
  }
  const PlyProperty& red = element.properties[layout.colour[0]];
  for (int k = 0; k < 3; ++k) {
    const PlyProperty& channel = element.properties[layout.colour[k]];
    const bool byte = channel.type == ScalarType::kUint8;
    const bool word = channel.type == ScalarType::kUint16;
    if (channel.is_list || (!byte && !word) || channel.type != red.type) {
      return Error::invalid(lineWhere(element.line_no),
                            "vertex colour red, green and blue must all be uchar or all ushort; '" +
                                channel.name + "' is not");
    }
  }
  layout.colour_bits = red.type == ScalarType::kUint8 ? 8 : 16;
  return {};
}

Result<VertexLayout> findVertexLayout(const PlyHeader& header) {
  for (std::size_t e = 0; e < header.elements.size(); ++e) {
    const PlyElement& element = header.elements[e];
    if (element.name != "vertex") continue;
    VertexLayout layout;
    layout.element = e;
    int scalar_intensity = -1;
    for (std::size_t p = 0; p < element.properties.size(); ++p) {
      const PlyProperty& property = element.properties[p];
      int* slot = nullptr;
      if (property.name == "x") slot = &layout.x;
      if (property.name == "y") slot = &layout.y;
      if (property.name == "z") slot = &layout.z;
      if (property.name == "intensity") slot = &layout.intensity;
      if (property.name == "scalar_intensity") slot = &scalar_intensity;
      if (slot == nullptr) continue;
      if (*slot >= 0) {
        return Error::invalid(lineWhere(element.line_no),
                              "vertex element has two " + showText(property.name) + " properties");
      }
      if (property.is_list) {
        return Error::invalid(lineWhere(element.line_no),
                              "vertex property " + showText(property.name) + " is a list");
      }
      *slot = static_cast<int>(p);
    }
    if (layout.intensity < 0) layout.intensity = scalar_intensity;
    TA_RETURN_IF_ERROR(findColour(element, layout));
    for (const auto& [slot, name] : {std::pair{layout.x, "x"}, {layout.y, "y"}, {layout.z, "z"}}) {
      if (slot < 0) {
        return Error::invalid(lineWhere(element.line_no),
                              std::string("vertex element has no '") + name + "' property");
      }
    }
    return layout;
  }
  return Error::invalid(lineWhere(header.header_lines), "no vertex element");
}

// Converts without the undefined behaviour of casting an out-of-range double.
float toFloat(double v) {
  constexpr double kMax = std::numeric_limits<float>::max();
  if (v > kMax) return std::numeric_limits<float>::infinity();
  if (v < -kMax) return -std::numeric_limits<float>::infinity();
  return static_cast<float>(v);
}

// ---------------------------------------------------------------------------
// Binary body

template <typename U>
U loadBits(const char* p, bool swap) {
  U u;
  std::memcpy(&u, p, sizeof(U));
  if (swap) {
    if constexpr (sizeof(U) == 2) u = __builtin_bswap16(u);
    if constexpr (sizeof(U) == 4) u = __builtin_bswap32(u);
    if constexpr (sizeof(U) == 8) u = __builtin_bswap64(u);
  }
  return u;
}

double loadScalar(const char* p, ScalarType t, bool swap) {
  switch (t) {
    case ScalarType::kInt8:
      return std::bit_cast<std::int8_t>(loadBits<std::uint8_t>(p, false));
    case ScalarType::kUint8:
      return loadBits<std::uint8_t>(p, false);
    case ScalarType::kInt16:
      return std::bit_cast<std::int16_t>(loadBits<std::uint16_t>(p, swap));
    case ScalarType::kUint16:
      return loadBits<std::uint16_t>(p, swap);
    case ScalarType::kInt32:
      return std::bit_cast<std::int32_t>(loadBits<std::uint32_t>(p, swap));
    case ScalarType::kUint32:
      return loadBits<std::uint32_t>(p, swap);
    case ScalarType::kFloat32:
      return std::bit_cast<float>(loadBits<std::uint32_t>(p, swap));
    case ScalarType::kFloat64:
      return std::bit_cast<double>(loadBits<std::uint64_t>(p, swap));
  }
  return 0.0;
}

// A list count; negative values of signed count types come back negative.
std::int64_t loadCount(const char* p, ScalarType t, bool swap) {
  return static_cast<std::int64_t>(loadScalar(p, t, swap));
}

class BinaryBody {
 public:
  BinaryBody(std::string_view bytes, std::size_t offset, bool swap)
      : bytes_(bytes), pos_(offset), swap_(swap) {}

  Status readElement(const PlyElement& element, const VertexLayout* layout, PointCloud* cloud) {
    const std::uint64_t min_bytes = element.minBinaryBytes();
    if (min_bytes == 0 || element.count == 0) return {};
    const std::uint64_t remaining = bytes_.size() - pos_;
    const bool fixed = !element.hasList();
    // Checked before any allocation: every element needs min_bytes.
    if (element.count > remaining / min_bytes) {
      const std::uint64_t complete = fixed ? remaining / min_bytes : countComplete(element);
      return truncated(element, complete, pos_ + complete * min_bytes);
    }
    if (fixed) {
      if (layout != nullptr) readFixedVertices(element, *layout, *cloud);
      pos_ += element.count * min_bytes;
      return {};
    }
    if (layout != nullptr) {
      cloud->points_s.resize(element.count);
      if (layout->intensity >= 0) cloud->intensity.resize(element.count);
      if (layout->hasColour()) {
        cloud->colour.resize(element.count);
        cloud->colour_bits = layout->colour_bits;
      }
    }
    for (std::uint64_t i = 0; i < element.count; ++i) {
      const std::size_t start = pos_;
      switch (walkOne(element, layout, cloud, i)) {
        case Walk::kOk:
          break;
        case Walk::kTruncated:
          return truncated(element, i, start);
        case Walk::kNegativeCount:
          return Error::invalid(
              byteWhere(pos_),
              "negative list count in " + showText(element.name) + " element " + std::to_string(i));
      }
    }
    return {};
  }

 private:
  Status truncated(const PlyElement& element, std::uint64_t complete, std::uint64_t offset) const {
    return Error::invalid(byteWhere(offset),
                          "truncated: expected " + std::to_string(element.count) + " " +
                              plural(element) + ", data ends after " + std::to_string(complete));
  }

  void readFixedVertices(const PlyElement& element, const VertexLayout& layout, PointCloud& cloud) {
    std::size_t offsets[7] = {0, 0, 0, 0, 0, 0, 0};
    ScalarType types[7] = {};
    const int wanted[7] = {layout.x,         layout.y,         layout.z,        layout.intensity,
                           layout.colour[0], layout.colour[1], layout.colour[2]};
    std::size_t stride = 0;
    for (std::size_t p = 0; p < element.properties.size(); ++p) {
      for (int k = 0; k < 7; ++k) {
        if (wanted[k] == static_cast<int>(p)) {
          offsets[k] = stride;
          types[k] = element.properties[p].type;
        }
      }
      stride += sizeOf(element.properties[p].type);
    }
    const std::size_t n = element.count;
    cloud.points_s.resize(n);
    const char* base = bytes_.data() + pos_;
    for (std::size_t i = 0; i < n; ++i) {
      const char* v = base + i * stride;
      cloud.points_s[i] = Eigen::Vector3f(toFloat(loadScalar(v + offsets[0], types[0], swap_)),
                                          toFloat(loadScalar(v + offsets[1], types[1], swap_)),
                                          toFloat(loadScalar(v + offsets[2], types[2], swap_)));
    }
    if (layout.intensity >= 0) {
      cloud.intensity.resize(n);
      for (std::size_t i = 0; i < n; ++i) {
        cloud.intensity[i] = toFloat(loadScalar(base + i * stride + offsets[3], types[3], swap_));
      }
    }
    if (layout.hasColour()) {
      // uchar and ushort hold only values of their depth: nothing to check.
      cloud.colour_bits = layout.colour_bits;
      cloud.colour.resize(n);
      for (std::size_t i = 0; i < n; ++i) {
        for (int k = 0; k < 3; ++k) {
          cloud.colour[i][k] = static_cast<std::uint16_t>(
              loadScalar(base + i * stride + offsets[4 + k], types[4 + k], swap_));
        }
      }
    }
  }

  enum class Walk { kOk, kTruncated, kNegativeCount };

  // Advances over one element with lists, stopping where the data runs out
  // or a list count is negative (pos_ then points at that count).
  Walk walkOne(const PlyElement& element, const VertexLayout* layout, PointCloud* cloud,
               std::uint64_t index) {
    for (std::size_t p = 0; p < element.properties.size(); ++p) {
      const PlyProperty& property = element.properties[p];
      const std::size_t remaining = bytes_.size() - pos_;
      if (property.is_list) {
        const std::size_t count_size = sizeOf(property.count_type);
        if (remaining < count_size) return Walk::kTruncated;
        const std::int64_t count = loadCount(bytes_.data() + pos_, property.count_type, swap_);
        if (count < 0) return Walk::kNegativeCount;
        const std::uint64_t item_size = sizeOf(property.type);
        if (static_cast<std::uint64_t>(count) > (remaining - count_size) / item_size) {
          return Walk::kTruncated;
        }
        pos_ += count_size + static_cast<std::size_t>(count) * item_size;
        continue;
      }
      const std::size_t size = sizeOf(property.type);
      if (remaining < size) return Walk::kTruncated;
      if (layout != nullptr) {
        const int pi = static_cast<int>(p);
        const char* v = bytes_.data() + pos_;
        if (pi == layout->x)
          cloud->points_s[index].x() = toFloat(loadScalar(v, property.type, swap_));
        if (pi == layout->y)
          cloud->points_s[index].y() = toFloat(loadScalar(v, property.type, swap_));
        if (pi == layout->z)
          cloud->points_s[index].z() = toFloat(loadScalar(v, property.type, swap_));
        if (pi == layout->intensity) {
          cloud->intensity[index] = toFloat(loadScalar(v, property.type, swap_));
        }
        for (int k = 0; k < 3; ++k) {
          if (pi == layout->colour[k])
            cloud->colour[index][k] =
                static_cast<std::uint16_t>(loadScalar(v, property.type, swap_));
        }
      }
      pos_ += size;
    }
    return Walk::kOk;
  }

  // How many elements with lists fit before the data ends (for the message).
  std::uint64_t countComplete(const PlyElement& element) {
    const std::size_t saved = pos_;
    std::uint64_t complete = 0;
    while (complete < element.count && walkOne(element, nullptr, nullptr, 0) == Walk::kOk)
      ++complete;
    pos_ = saved;
    return complete;
  }

  std::string_view bytes_;
  std::size_t pos_;
  bool swap_;
};

Status readBinary(std::string_view bytes, const PlyHeader& header, const VertexLayout& layout,
                  PointCloud& cloud) {
  const bool file_little = header.encoding == PlyEncoding::kBinaryLittleEndian;
  const bool swap = file_little != (std::endian::native == std::endian::little);
  BinaryBody body(bytes, header.body_offset, swap);
  for (std::size_t e = 0; e < header.elements.size(); ++e) {
    const bool is_vertex = e == layout.element;
    TA_RETURN_IF_ERROR(body.readElement(header.elements[e], is_vertex ? &layout : nullptr,
                                        is_vertex ? &cloud : nullptr));
  }
  return {};
}

// ---------------------------------------------------------------------------
// Ascii body

bool isBlank(std::string_view line) {
  for (const char c : line) {
    if (!text::isSpace(c)) return false;
  }
  return true;
}

std::size_t countTokens(std::string_view line) {
  std::size_t n = 0;
  while (!text::nextToken(line, text::isSpace).empty()) ++n;
  return n;
}

Status readAscii(std::string_view bytes, const PlyHeader& header, const VertexLayout& layout,
                 PointCloud& cloud) {
  text::LineCursor cursor(bytes, header.body_offset, header.header_lines);
  for (std::size_t e = 0; e < header.elements.size(); ++e) {
    const PlyElement& element = header.elements[e];
    if (element.properties.empty() || element.count == 0) continue;
    const bool is_vertex = e == layout.element;
    // Each value takes a character and a separator (the last one maybe none);
    // checked before any allocation.
    const std::uint64_t min_chars = 2 * element.properties.size();
    const std::uint64_t remaining = cursor.remaining();
    if (element.count > (remaining + 1) / min_chars) {
      return Error::invalid(lineWhere(cursor.lineNo() + 1),
                            "truncated: expected " + std::to_string(element.count) + " " +
                                plural(element) + ", only " + std::to_string(remaining) +
                                " bytes remain");
    }
    if (is_vertex) {
      cloud.points_s.resize(element.count);
      if (layout.intensity >= 0) cloud.intensity.resize(element.count);
      if (layout.hasColour()) {
        cloud.colour.resize(element.count);
        cloud.colour_bits = layout.colour_bits;
      }
    }
    for (std::uint64_t i = 0; i < element.count; ++i) {
      std::string_view line;
      bool found = false;
      while (cursor.next(line)) {
        if (!isBlank(line)) {
          found = true;
          break;
        }
      }
      if (!found) {
        return Error::invalid(lineWhere(cursor.lineNo() + 1),
                              "truncated: expected " + std::to_string(element.count) + " " +
                                  plural(element) + ", data ends after " + std::to_string(i));
      }
      const std::size_t line_no = cursor.lineNo();
      const auto too_few = [&] {
        return Error::invalid(lineWhere(line_no),
                              "too few values for element " + showText(element.name) + " (" +
                                  std::to_string(element.properties.size()) +
                                  " properties), line has " + std::to_string(countTokens(line)));
      };
      std::string_view rest = line;
      for (std::size_t p = 0; p < element.properties.size(); ++p) {
        const PlyProperty& property = element.properties[p];
        const std::string_view token = text::nextToken(rest, text::isSpace);
        if (token.empty()) return too_few();
        if (property.is_list) {
          std::uint64_t count = 0;
          if (text::parseCount(token, count) != text::CountParse::kOk) {
            return Error::invalid(lineWhere(line_no), "list count " + showText(token) +
                                                          " is not a non-negative integer");
          }
          for (std::uint64_t k = 0; k < count; ++k) {
            const std::string_view item = text::nextToken(rest, text::isSpace);
            if (item.empty()) return too_few();
            double ignored = 0;
            if (!text::parseReal(item, ignored)) {
              return Error::invalid(lineWhere(line_no),
                                    "value " + showText(item) + " is not a number");
            }
          }
          continue;
        }
        const int pi = static_cast<int>(p);
        if (is_vertex && layout.hasColour()) {
          const int k = pi == layout.colour[0]   ? 0
                        : pi == layout.colour[1] ? 1
                        : pi == layout.colour[2] ? 2
                                                 : -1;
          if (k >= 0) {
            // A channel is a whole number within its declared type.
            const std::uint64_t top = (std::uint64_t{1} << layout.colour_bits) - 1;
            std::uint64_t value = 0;
            if (text::parseCount(token, value) != text::CountParse::kOk || value > top) {
              return Error::invalid(lineWhere(line_no), "colour " + showText(property.name) +
                                                            " value " + showText(token) +
                                                            " is not a whole number in 0.." +
                                                            std::to_string(top));
            }
            cloud.colour[i][k] = static_cast<std::uint16_t>(value);
            continue;
          }
        }
        float* target = nullptr;
        if (is_vertex) {
          if (pi == layout.x) target = &cloud.points_s[i].x();
          if (pi == layout.y) target = &cloud.points_s[i].y();
          if (pi == layout.z) target = &cloud.points_s[i].z();
          if (pi == layout.intensity) target = &cloud.intensity[i];
        }
        bool ok = false;
        if (target != nullptr) {
          // Straight to float: a shortest-form float reads back exactly.
          ok = text::parseReal(token, *target);
        } else {
          double ignored = 0;
          ok = text::parseReal(token, ignored);
        }
        if (!ok)
          return Error::invalid(lineWhere(line_no),
                                "value " + showText(token) + " is not a number");
      }
      if (!text::nextToken(rest, text::isSpace).empty()) {
        return Error::invalid(lineWhere(line_no), "too many values for element " +
                                                      showText(element.name) + ", line has " +
                                                      std::to_string(countTokens(line)));
      }
    }
  }
  return {};
}

}  // namespace

Result<PointCloud> readPly(std::string_view bytes) {
  TA_ASSIGN_OR_RETURN(const PlyHeader header, parseHeader(bytes));
  TA_ASSIGN_OR_RETURN(const VertexLayout layout, findVertexLayout(header));
  PointCloud cloud;
  const Status status = header.encoding == PlyEncoding::kAscii
                            ? readAscii(bytes, header, layout, cloud)
                            : readBinary(bytes, header, layout, cloud);
  if (!status.ok()) return status.error();
  return cloud;
}

namespace {

const char* plyTypeName(PlyWriter::Scalar t) {
  switch (t) {
    case PlyWriter::Scalar::kUchar:
      return "uchar";
    case PlyWriter::Scalar::kUshort:
      return "ushort";
    case PlyWriter::Scalar::kInt:
      return "int";
    case PlyWriter::Scalar::kUint:
      return "uint";
    case PlyWriter::Scalar::kFloat:
      return "float";
    case PlyWriter::Scalar::kDouble:
      return "double";
  }
  return "float";
}

}  // namespace

PlyWriter::PlyWriter(PlyEncoding encoding, const std::vector<Element>& elements,
                     const std::vector<std::string>& comments)
    : encoding_(encoding) {
  const bool file_little = encoding == PlyEncoding::kBinaryLittleEndian;
  swap_ = encoding != PlyEncoding::kAscii &&
          file_little != (std::endian::native == std::endian::little);
  out_ = "ply\nformat ";
  switch (encoding) {
    case PlyEncoding::kAscii:
      out_ += "ascii";
      break;
    case PlyEncoding::kBinaryLittleEndian:
      out_ += "binary_little_endian";
      break;
    case PlyEncoding::kBinaryBigEndian:
      out_ += "binary_big_endian";
      break;
  }
  out_ += " 1.0\n";
  for (const std::string& c : comments) out_ += "comment " + c + "\n";
  for (const Element& e : elements) {
    out_ += "element " + e.name + " " + std::to_string(e.count) + "\n";
    if (e.vertex_indices) out_ += "property list uchar uint vertex_indices\n";
    for (const Property& p : e.properties)
      out_ += std::string("property ") + plyTypeName(p.type) + " " + p.name + "\n";
  }
  out_ += "end_header\n";
}

void PlyWriter::separate() {
  if (row_started_) out_ += ' ';
  row_started_ = true;
}

template <typename T>
void PlyWriter::putBinary(T v) {
  char bytes[sizeof(T)];
  std::memcpy(bytes, &v, sizeof(T));
  if (swap_) std::reverse(bytes, bytes + sizeof(T));
  out_.append(bytes, sizeof(T));
}

void PlyWriter::put(float v) {
  if (encoding_ != PlyEncoding::kAscii) return putBinary(v);
  separate();
  text::appendShortest(out_, v);
}

void PlyWriter::put(double v) {
  if (encoding_ != PlyEncoding::kAscii) return putBinary(v);
  separate();
  text::appendShortest(out_, v);
}

void PlyWriter::put(std::uint8_t v) {
  if (encoding_ != PlyEncoding::kAscii) return putBinary(v);
  separate();
  out_ += std::to_string(v);
}

void PlyWriter::put(std::uint16_t v) {
  if (encoding_ != PlyEncoding::kAscii) return putBinary(v);
  separate();
  out_ += std::to_string(v);
}

void PlyWriter::putColour(const Rgb& colour, Scalar channel) {
  for (const std::uint16_t c : colour) {
    if (channel == Scalar::kUchar)
      put(static_cast<std::uint8_t>(c));
    else
      put(c);
  }
}

void PlyWriter::put(std::int32_t v) {
  if (encoding_ != PlyEncoding::kAscii) return putBinary(v);
  separate();
  out_ += std::to_string(v);
}

void PlyWriter::put(std::uint32_t v) {
  if (encoding_ != PlyEncoding::kAscii) return putBinary(v);
  separate();
  out_ += std::to_string(v);
}

void PlyWriter::putTriangle(const Triangle& t) {
  put(std::uint8_t{3});
  for (const std::uint32_t v : t) put(v);
}

void PlyWriter::endRow() {
  if (encoding_ == PlyEncoding::kAscii) out_ += '\n';
  row_started_ = false;
}

std::string writePly(const PointCloud& cloud, PlyEncoding encoding) {
  assert(cloud.intensity.empty() || cloud.intensity.size() == cloud.points_s.size());
  const bool with_intensity =
      cloud.hasIntensity() && cloud.intensity.size() == cloud.points_s.size();
  PlyWriter::Element vertex{"vertex", cloud.size(), {{"x"}, {"y"}, {"z"}}};
  if (with_intensity) vertex.properties.push_back({"intensity"});
  const bool with_colour = cloud.hasColour() && cloud.colour.size() == cloud.points_s.size();
  const PlyWriter::Scalar channel =
      cloud.colour_bits > 8 ? PlyWriter::Scalar::kUshort : PlyWriter::Scalar::kUchar;
  if (with_colour) {
    for (const char* name : {"red", "green", "blue"}) vertex.properties.push_back({name, channel});
  }
  PlyWriter ply(encoding, {vertex}, {"terrain-atlas"});
  ply.reserve(cloud.size() * (with_intensity ? 48 : 36));
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.points_s[i];
    ply.put(p.x());
    ply.put(p.y());
    ply.put(p.z());
    if (with_intensity) ply.put(cloud.intensity[i]);
    if (with_colour) ply.putColour(cloud.colour[i], channel);
    ply.endRow();
  }
  return ply.take();
}

std::string writeMeshPly(const Mesh& mesh) {
  assert(mesh.intensity.empty() || mesh.intensity.size() == mesh.vertices_s.size());
  const bool with_intensity =
      mesh.intensity.size() == mesh.vertices_s.size() && mesh.hasIntensity();
  PlyWriter::Element vertex{"vertex", mesh.vertices_s.size(), {{"x"}, {"y"}, {"z"}}};
  if (with_intensity) vertex.properties.push_back({"intensity"});
  const bool with_colour = mesh.hasColour() && mesh.colour.size() == mesh.vertices_s.size();
  const PlyWriter::Scalar channel =
      mesh.colour_bits > 8 ? PlyWriter::Scalar::kUshort : PlyWriter::Scalar::kUchar;
  if (with_colour) {
    for (const char* name : {"red", "green", "blue"}) vertex.properties.push_back({name, channel});
  }
  PlyWriter ply(PlyEncoding::kBinaryLittleEndian,
                {vertex, {"face", mesh.triangles.size(), {}, true}});
  ply.reserve(mesh.vertices_s.size() * (with_intensity ? 16 : 12) + mesh.triangles.size() * 13);
  for (std::size_t i = 0; i < mesh.vertices_s.size(); ++i) {
    const Eigen::Vector3f& v = mesh.vertices_s[i];
    ply.put(v.x());
    ply.put(v.y());
    ply.put(v.z());
    if (with_intensity) ply.put(mesh.intensity[i]);
    if (with_colour) ply.putColour(mesh.colour[i], channel);
  }
  for (const Triangle& t : mesh.triangles) ply.putTriangle(t);
  return ply.take();
}

}  // namespace ta::formats
