#pragma once
// Helpers shared by the text readers and writers of this room (the PLY header
// and ascii body, XYZ, CSA .gt, the ESRI ASCII grid): a line cursor that
// counts lines and drops "\r", a tokenizer without allocation, number
// parsing on std::from_chars that accepts "+1", "nan" and "inf" and never
// reads past the token, and shortest round-trip number text.

#include <charconv>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <cstdlib>
#include <string>
#include <string_view>
#include <system_error>
#include <type_traits>

#include "ta/core/scan.hpp"

namespace ta::formats::text {

// Walks `text` line by line. Lines end at "\n"; a trailing "\r" is dropped so
// files written on Windows read the same. A final line without "\n" counts.
class LineCursor {
 public:
  explicit LineCursor(std::string_view text, std::size_t offset = 0, std::size_t line_no = 0)
      : text_(text), pos_(offset), line_no_(line_no) {}

  // Stores the next line in `line` and returns true, or returns false at the end.
  bool next(std::string_view& line) {
    if (pos_ >= text_.size()) return false;
    const std::size_t nl = text_.find('\n', pos_);
    const std::size_t end = nl == std::string_view::npos ? text_.size() : nl;
    line = text_.substr(pos_, end - pos_);
    if (!line.empty() && line.back() == '\r') line.remove_suffix(1);
    pos_ = nl == std::string_view::npos ? text_.size() : nl + 1;
    ++line_no_;
    return true;
  }

  std::size_t lineNo() const { return line_no_; }  // 1-based number of the last line returned
  std::size_t offset() const { return pos_; }      // byte offset of the next line
  std::size_t remaining() const { return text_.size() - pos_; }

 private:
  std::string_view text_;
  std::size_t pos_;
  std::size_t line_no_;
};

inline bool isSpace(char c) {
  return c == ' ' || c == '\t' || c == '\r' || c == '\f' || c == '\v';
}
inline bool isSpaceOrComma(char c) {
  return isSpace(c) || c == ',';
}

// Pops the next token of `rest` delimited by characters for which `is_sep` is
// true (runs of separators count as one); returns an empty view at the end.
template <typename IsSep>
std::string_view nextToken(std::string_view& rest, IsSep is_sep) {
  std::size_t i = 0;
  while (i < rest.size() && is_sep(rest[i])) ++i;
  std::size_t j = i;
  while (j < rest.size() && !is_sep(rest[j])) ++j;
  const std::string_view token = rest.substr(i, j - i);
  rest.remove_prefix(j);
  return token;
}

// Drops a `#` comment and the rest of the line.
inline std::string_view stripComment(std::string_view line) {
  const std::size_t hash = line.find('#');
  return hash == std::string_view::npos ? line : line.substr(0, hash);
}

// Parses the whole token as a float or double. "nan", "inf" and a leading "+"
// are accepted; a value beyond the type's range becomes +-inf and one below
// it rounds toward zero (what strtod does), rather than failing.
template <typename T>
bool parseReal(std::string_view token, T& out) {
  static_assert(std::is_floating_point_v<T>);
  if (!token.empty() && token.front() == '+') {
    token.remove_prefix(1);
    if (!token.empty() && (token.front() == '-' || token.front() == '+')) return false;
  }
  if (token.empty()) return false;
  const char* first = token.data();
  const char* last = first + token.size();
  const auto [ptr, ec] = std::from_chars(first, last, out, std::chars_format::general);
  if (ptr != last) return false;
  if (ec == std::errc()) return true;
  if (ec != std::errc::result_out_of_range) return false;
  // Rare path: let strtod/strtof pick inf or the rounded tiny value.
  const std::string copy(token);
  if constexpr (std::is_same_v<T, float>) {
    out = std::strtof(copy.c_str(), nullptr);
  } else {
    out = static_cast<T>(std::strtod(copy.c_str(), nullptr));
  }
  return true;
}

enum class CountParse { kOk, kNotANumber, kNegative, kTooLarge };

// Parses a non-negative decimal integer that fills the whole token.
inline CountParse parseCount(std::string_view token, std::uint64_t& out) {
  if (!token.empty() && token.front() == '+') token.remove_prefix(1);
  if (token.empty()) return CountParse::kNotANumber;
  if (token.front() == '-') {
    std::uint64_t magnitude = 0;
    const auto [ptr, ec] =
        std::from_chars(token.data() + 1, token.data() + token.size(), magnitude);
    const bool numeric = ptr == token.data() + token.size() &&
                         (ec == std::errc() || ec == std::errc::result_out_of_range);
    return numeric && token.size() > 1 ? CountParse::kNegative : CountParse::kNotANumber;
  }
  const auto [ptr, ec] = std::from_chars(token.data(), token.data() + token.size(), out);
  if (ptr != token.data() + token.size()) return CountParse::kNotANumber;
  if (ec == std::errc::result_out_of_range) return CountParse::kTooLarge;
  if (ec != std::errc()) return CountParse::kNotANumber;
  return CountParse::kOk;
}

// Quotes input text for an error message, short and printable even when the
// "text" is binary garbage.
inline std::string showText(std::string_view s) {
  constexpr std::size_t kMax = 40;
  std::string out = "'";
  for (std::size_t i = 0; i < s.size() && i < kMax; ++i) {
    const unsigned char c = static_cast<unsigned char>(s[i]);
    out += (c >= 0x20 && c < 0x7f) ? static_cast<char>(c) : '?';
  }
  if (s.size() > kMax) out += "...";
  return out + "'";
}

// Shortest text that reads back as exactly `value` ("nan", "inf", "-inf" for
// non-finite values, which parseReal accepts).
inline void appendShortest(std::string& out, float value) {
  char buf[32];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof(buf), value);
  (void)ec;  // 32 bytes always hold a float
  out.append(buf, static_cast<std::size_t>(ptr - buf));
}
inline void appendShortest(std::string& out, double value) {
  char buf[40];
  const auto [ptr, ec] = std::to_chars(buf, buf + sizeof(buf), value);
  (void)ec;  // 40 bytes always hold a double
  out.append(buf, static_cast<std::size_t>(ptr - buf));
}

// One "x y z[ intensity]\n" line per point, shortest round-trip form: the
// body of an XYZ file and of an ascii PLY alike.
inline void appendPointLines(std::string& out, const PointCloud& cloud, bool with_intensity) {
  out.reserve(out.size() + cloud.size() * (with_intensity ? 48 : 36));
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    const Eigen::Vector3f& p = cloud.points_s[i];
    appendShortest(out, p.x());
    out += ' ';
    appendShortest(out, p.y());
    out += ' ';
    appendShortest(out, p.z());
    if (with_intensity) {
      out += ' ';
      appendShortest(out, cloud.intensity[i]);
    }
    out += '\n';
  }
}

}  // namespace ta::formats::text
