#pragma once
// The test writers of point formats we read but never write: PCD (with an
// LZF compressor for binary_compressed) and LAS. Each writes exactly what a
// test asks for, field by field, so tests control every byte; they make
// files from simulator scans and the malformed variants of the rejection
// tests.

#include <Eigen/Core>
#include <array>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <vector>

#include "ta/core/colour.hpp"
#include "ta/core/pose.hpp"

namespace ta::test {

// Greedy LZF: a 3-byte hash finds the last match within 8 KiB; matches of
// 3-264 bytes become back references, the rest literal runs of up to 32.
inline std::string compressLzf(std::string_view in) {
  std::string out;
  std::vector<std::int64_t> last(1 << 14, -1);
  std::string literals;
  const auto flush = [&] {
    for (std::size_t i = 0; i < literals.size(); i += 32) {
      const std::size_t n = std::min<std::size_t>(32, literals.size() - i);
      out += static_cast<char>(n - 1);
      out.append(literals, i, n);
    }
    literals.clear();
  };
  std::size_t i = 0;
  while (i < in.size()) {
    std::size_t best = 0;
    std::size_t distance = 0;
    if (i + 3 <= in.size()) {
      const auto b = [&](std::size_t k) { return static_cast<unsigned char>(in[k]); };
      const std::size_t h = ((b(i) << 16 | b(i + 1) << 8 | b(i + 2)) * 2654435761u >> 18) & 0x3fff;
      const std::int64_t cand = last[h];
      last[h] = static_cast<std::int64_t>(i);
      if (cand >= 0 && i - static_cast<std::size_t>(cand) <= 8192) {
        const std::size_t c = static_cast<std::size_t>(cand);
        while (i + best < in.size() && best < 264 && in[c + best] == in[i + best]) ++best;
        distance = i - c;
      }
    }
    if (best < 3) {
      literals += in[i++];
      continue;
    }
    flush();
    const std::size_t len = best - 2;  // 1..262
    const std::size_t off = distance - 1;
    if (len < 7) {
      out += static_cast<char>((len << 5) | (off >> 8));
    } else {
      out += static_cast<char>((7 << 5) | (off >> 8));
      out += static_cast<char>(len - 7);
    }
    out += static_cast<char>(off & 0xff);
    i += best;
  }
  flush();
  return out;
}

template <typename T>
void appendLeBytes(std::string& out, T v) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, &v, sizeof(T));
  out.append(reinterpret_cast<const char*>(b), sizeof(T));  // tests run on little-endian hosts
}

inline void appendShortestText(std::string& out, double v, bool as_float) {
  char buf[48];
  const auto r = as_float ? std::to_chars(buf, buf + sizeof buf, static_cast<float>(v))
                          : std::to_chars(buf, buf + sizeof buf, v);
  out.append(buf, r.ptr);
}

struct PcdFieldSpec {
  std::string name;
  char type = 'F';
  int size = 4;
  int count = 1;
};

enum class PcdData { kAscii, kBinary, kBinaryCompressed };

struct PcdLayout {
  std::vector<PcdFieldSpec> fields = {{"x"}, {"y"}, {"z"}};
  PcdData data = PcdData::kBinary;
  Pose viewpoint;               // written as VIEWPOINT
  std::string version = "0.7";  // "0.6" writes no VIEWPOINT line (0.6 files had none)
  std::uint64_t height = 1;     // WIDTH = points / height
};

// The value of field `f`, element `e`, of point `i`: x, y, z from the point,
// intensity from `intensity` (or 0), anything else a pattern of i and e
// (an `rgb` or `rgba` field is written from the packed colours instead:
// pcdPacked).
inline double pcdValue(const PcdFieldSpec& f, int e, std::size_t i, const Eigen::Vector3d& p,
                       const std::vector<float>& intensity) {
  if (e == 0 && f.name == "x") return p.x();
  if (e == 0 && f.name == "y") return p.y();
  if (e == 0 && f.name == "z") return p.z();
  if (e == 0 && f.name == "intensity") return intensity.empty() ? 0.0 : intensity[i];
  return static_cast<double>((i * 7 + static_cast<std::size_t>(e)) % 100);
}

inline void appendPcdBinary(std::string& out, const PcdFieldSpec& f, double v) {
  if (f.type == 'F') {
    if (f.size == 4) return appendLeBytes(out, static_cast<float>(v));
    return appendLeBytes(out, v);
  }
  const std::int64_t n = std::llround(v);
  for (int k = 0; k < f.size; ++k)
    out += static_cast<char>(static_cast<std::uint64_t>(n) >> (8 * k) & 0xff);
}

// Whether field f element e is the packed colour (written as its 4 bytes,
// or in ascii as their uint32, PCL's way).
inline bool pcdPacked(const PcdFieldSpec& f, int e, const std::vector<std::uint32_t>& rgb) {
  return e == 0 && !rgb.empty() && (f.name == "rgb" || f.name == "rgba");
}

// A PCD file of `points_f` (in the file's frame F; PCL's convention:
// VIEWPOINT is the sensor's pose in F), with `rgb` the packed 0x(AA)RRGGBB
// colour of each point for a field named rgb or rgba.
inline std::string writePcd(const std::vector<Eigen::Vector3d>& points_f,
                            const std::vector<float>& intensity, const PcdLayout& layout,
                            const std::vector<std::uint32_t>& rgb = {}) {
  std::string out = "# .PCD v" + layout.version + " - Point Cloud Data file format\n";
  out += "VERSION " + layout.version + "\nFIELDS";
  for (const auto& f : layout.fields) out += " " + f.name;
  out += "\nSIZE";
  for (const auto& f : layout.fields) out += " " + std::to_string(f.size);
  out += "\nTYPE";
  for (const auto& f : layout.fields) out += std::string(" ") + f.type;
  out += "\nCOUNT";
  for (const auto& f : layout.fields) out += " " + std::to_string(f.count);
  const std::uint64_t n = points_f.size();
  out += "\nWIDTH " + std::to_string(n / layout.height) + "\nHEIGHT " +
         std::to_string(layout.height) + "\n";
  if (layout.version != "0.6") {
    const Pose& v = layout.viewpoint;
    out += "VIEWPOINT";
    for (const double x : {v.translation_m.x(), v.translation_m.y(), v.translation_m.z(),
                           v.rotation.w(), v.rotation.x(), v.rotation.y(), v.rotation.z()}) {
      out += ' ';
      appendShortestText(out, x, false);
    }
    out += "\n";
  }
  out += "POINTS " + std::to_string(n) + "\nDATA ";
  switch (layout.data) {
    case PcdData::kAscii:
      out += "ascii\n";
      for (std::size_t i = 0; i < n; ++i) {
        bool first = true;
        for (const auto& f : layout.fields) {
          for (int e = 0; e < f.count; ++e) {
            if (!first) out += ' ';
            first = false;
            if (pcdPacked(f, e, rgb)) {
              out += std::to_string(rgb[i]);
              continue;
            }
            const double v = pcdValue(f, e, i, points_f[i], intensity);
            if (f.type == 'F') {
              appendShortestText(out, v, f.size == 4);
            } else {
              out += std::to_string(std::llround(v));
            }
          }
        }
        out += '\n';
      }
      break;
    case PcdData::kBinary:
      out += "binary\n";
      for (std::size_t i = 0; i < n; ++i) {
        for (const auto& f : layout.fields) {
          for (int e = 0; e < f.count; ++e) {
            if (pcdPacked(f, e, rgb))
              appendLeBytes(out, rgb[i]);
            else
              appendPcdBinary(out, f, pcdValue(f, e, i, points_f[i], intensity));
          }
        }
      }
      break;
    case PcdData::kBinaryCompressed: {
      out += "binary_compressed\n";
      std::string raw;
      for (const auto& f : layout.fields) {
        for (std::size_t i = 0; i < n; ++i) {
          for (int e = 0; e < f.count; ++e) {
            if (pcdPacked(f, e, rgb))
              appendLeBytes(raw, rgb[i]);
            else
              appendPcdBinary(raw, f, pcdValue(f, e, i, points_f[i], intensity));
          }
        }
      }
      const std::string packed = compressLzf(raw);
      appendLeBytes(out, static_cast<std::uint32_t>(packed.size()));
      appendLeBytes(out, static_cast<std::uint32_t>(raw.size()));
      out += packed;
      break;
    }
  }
  return out;
}

struct LasLayout {
  int minor = 2;        // LAS 1.minor
  int format = 0;       // point data record format 0-10
  int extra_bytes = 0;  // beyond the format's record
  Eigen::Vector3d scale{0.0001, 0.0001, 0.0001};
  Eigen::Vector3d offset{0, 0, 0};
  bool with_vlr = true;  // one 20-byte VLR between header and points
};

inline constexpr int kLasRecordBytes[] = {20, 28, 26, 34, 57, 63, 30, 36, 38, 59, 67};
inline constexpr int kLasHeaderBytes[] = {227, 235, 375};  // 1.2, 1.3, 1.4

// Byte offsets the rejection tests poke at.
inline constexpr std::size_t kLasPointFormatAt = 104;
inline constexpr std::size_t kLasRecordLengthAt = 105;
inline constexpr std::size_t kLasOffsetToPointsAt = 96;
inline constexpr std::size_t kLasLegacyCountAt = 107;
inline constexpr std::size_t kLasScaleAt = 131;

template <typename T>
void putLe(std::string& out, std::size_t at, T v) {
  std::memcpy(out.data() + at, &v, sizeof(T));
}

// Where each point format's red, green, blue start in a record (0: none).
inline constexpr int kLasRgbAt[] = {0, 0, 20, 28, 0, 28, 0, 30, 30, 0, 30};

// A LAS file of `points_w` (site frame) with the points rounded to the
// layout's scale and offset, and `rgb` (16-bit channels) in the formats
// with colour.
inline std::string writeLas(const std::vector<Eigen::Vector3d>& points_w,
                            const std::vector<std::uint16_t>& intensity, const LasLayout& layout,
                            const std::vector<ta::Rgb>& rgb = {}) {
  const std::size_t header = static_cast<std::size_t>(kLasHeaderBytes[layout.minor - 2]);
  const std::size_t vlr = layout.with_vlr ? 54 + 20 : 0;
  const std::size_t record =
      static_cast<std::size_t>(kLasRecordBytes[layout.format] + layout.extra_bytes);
  std::string out(header + vlr, '\0');
  std::memcpy(out.data(), "LASF", 4);
  out[24] = 1;
  out[25] = static_cast<char>(layout.minor);
  std::memcpy(out.data() + 26, "terrain-atlas tests", 19);
  putLe<std::uint16_t>(out, 94, static_cast<std::uint16_t>(header));
  putLe<std::uint32_t>(out, kLasOffsetToPointsAt, static_cast<std::uint32_t>(header + vlr));
  putLe<std::uint32_t>(out, 100, layout.with_vlr ? 1u : 0u);
  out[kLasPointFormatAt] = static_cast<char>(layout.format);
  putLe<std::uint16_t>(out, kLasRecordLengthAt, static_cast<std::uint16_t>(record));
  const std::uint64_t n = points_w.size();
  putLe<std::uint32_t>(out, kLasLegacyCountAt,
                       layout.format >= 6 ? 0u : static_cast<std::uint32_t>(n));
  for (int k = 0; k < 3; ++k) {
    putLe<double>(out, kLasScaleAt + 8 * static_cast<std::size_t>(k), layout.scale[k]);
    putLe<double>(out, 155 + 8 * static_cast<std::size_t>(k), layout.offset[k]);
  }
  Eigen::Vector3d lo = Eigen::Vector3d::Zero(), hi = Eigen::Vector3d::Zero();
  if (n > 0) lo = hi = points_w[0];
  for (const auto& p : points_w) {
    lo = lo.cwiseMin(p);
    hi = hi.cwiseMax(p);
  }
  for (int k = 0; k < 3; ++k) {
    putLe<double>(out, 179 + 16 * static_cast<std::size_t>(k), hi[k]);
    putLe<double>(out, 187 + 16 * static_cast<std::size_t>(k), lo[k]);
  }
  if (layout.minor == 4) putLe<std::uint64_t>(out, 247, n);
  if (layout.with_vlr) {
    std::memcpy(out.data() + header + 2, "terrain-atlas", 13);  // user id
    putLe<std::uint16_t>(out, header + 18, 1);                  // record id
    putLe<std::uint16_t>(out, header + 20, 20);                 // length after header
  }
  for (std::size_t i = 0; i < n; ++i) {
    std::string r(record, '\0');
    for (int k = 0; k < 3; ++k) {
      const auto v = static_cast<std::int32_t>(
          std::llround((points_w[i][k] - layout.offset[k]) / layout.scale[k]));
      putLe<std::int32_t>(r, 4 * static_cast<std::size_t>(k), v);
    }
    putLe<std::uint16_t>(r, 12, intensity.empty() ? std::uint16_t{0} : intensity[i]);
    const auto rgb_at = static_cast<std::size_t>(kLasRgbAt[layout.format]);
    if (rgb_at != 0 && !rgb.empty()) {
      for (std::size_t k = 0; k < 3; ++k) putLe<std::uint16_t>(r, rgb_at + 2 * k, rgb[i][k]);
    }
    out += r;
  }
  return out;
}

}  // namespace ta::test
