#include "query.hpp"

#include <charconv>
#include <cmath>
#include <cstdio>
#include <limits>

namespace ta::api {

int hexValue(char c) {
  if (c >= '0' && c <= '9') return c - '0';
  if (c >= 'a' && c <= 'f') return c - 'a' + 10;
  if (c >= 'A' && c <= 'F') return c - 'A' + 10;
  return -1;
}

std::string asciiLower(std::string_view text) {
  std::string out(text);
  for (char& c : out) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return out;
}

std::string quoteInput(std::string_view text) {
  constexpr std::size_t kShown = 60;
  std::string out = "'";
  out += text.substr(0, kShown);
  if (text.size() > kShown) out += "...";
  out += "'";
  return out;
}

Result<std::string> percentDecode(std::string_view text, const std::string& where) {
  std::string out;
  out.reserve(text.size());
  for (std::size_t i = 0; i < text.size(); ++i) {
    char c = text[i];
    if (c == '%') {
      if (i + 2 >= text.size())
        return Error::invalid(where, "truncated percent-encoding in " + quoteInput(text));
      const int h = hexValue(text[i + 1]);
      const int l = hexValue(text[i + 2]);
      if (h < 0 || l < 0)
        return Error::invalid(where, "bad percent-encoding in " + quoteInput(text));
      c = static_cast<char>(h * 16 + l);
      i += 2;
    }
    const auto byte = static_cast<unsigned char>(c);
    if (byte < 0x20 || byte == 0x7f)
      return Error::invalid(where, "control characters are not allowed");
    out.push_back(c);
  }
  return out;
}

Result<QueryParams> QueryParams::parse(std::string_view query) {
  QueryParams params;
  std::size_t start = 0;
  while (start <= query.size()) {
    auto end = query.find('&', start);
    if (end == std::string_view::npos) end = query.size();
    const std::string_view piece = query.substr(start, end - start);
    start = end + 1;
    if (piece.empty()) continue;
    if (params.items_.size() == kMaxQueryParams) {
      return Error::invalid("query",
                            "more than " + std::to_string(kMaxQueryParams) + " parameters");
    }
    const auto eq = piece.find('=');
    TA_ASSIGN_OR_RETURN(std::string name, percentDecode(piece.substr(0, eq), "query"));
    if (name.empty()) return Error::invalid("query", "a parameter without a name");
    std::string value;
    if (eq != std::string_view::npos) {
      TA_ASSIGN_OR_RETURN(value, percentDecode(piece.substr(eq + 1), name));
    }
    if (params.find(name) != nullptr) return Error::invalid(name, "given more than once");
    params.items_.emplace_back(std::move(name), std::move(value));
  }
  return params;
}

const std::string* QueryParams::find(std::string_view name) const {
  for (const auto& [k, v] : items_) {
    if (k == name) return &v;
  }
  return nullptr;
}

Status QueryParams::allowOnly(std::initializer_list<std::string_view> names) const {
  for (const auto& [k, v] : items_) {
    bool known = false;
    for (const auto n : names) known = known || n == k;
    if (!known) {
      std::string list;
      for (const auto n : names) list += (list.empty() ? "" : ", ") + std::string(n);
      return Error::invalid(k.substr(0, 60), "unknown parameter (this route takes: " +
                                                 (list.empty() ? std::string("none") : list) + ")");
    }
  }
  return {};
}

QueryParams QueryParams::without(std::initializer_list<std::string_view> names) const {
  QueryParams out;
  for (const auto& item : items_) {
    bool drop = false;
    for (const auto n : names) drop = drop || n == item.first;
    if (!drop) out.items_.push_back(item);
  }
  return out;
}

Result<double> parseFiniteNumber(std::string_view text, const std::string& where) {
  std::string_view digits = text;
  if (!digits.empty() && digits.front() == '+') digits.remove_prefix(1);
  double v = 0;
  const auto [end, ec] = std::from_chars(digits.data(), digits.data() + digits.size(), v);
  if (digits.empty() || ec == std::errc::invalid_argument || end != digits.data() + digits.size()) {
    return Error::invalid(where, "not a number: " + quoteInput(text));
  }
  if (ec == std::errc::result_out_of_range || !std::isfinite(v)) {
    return Error::invalid(where, "not a finite number: " + quoteInput(text));
  }
  return v;
}

Result<std::vector<double>> parseNumberList(std::string_view text, const std::string& where) {
  std::vector<double> out;
  std::size_t start = 0;
  while (true) {
    const auto comma = text.find(',', start);
    const auto piece = text.substr(
        start, comma == std::string_view::npos ? std::string_view::npos : comma - start);
    TA_ASSIGN_OR_RETURN(const double v, parseFiniteNumber(piece, where));
    out.push_back(v);
    if (comma == std::string_view::npos) break;
    if (out.size() > 64) return Error::invalid(where, "too many numbers");
    start = comma + 1;
  }
  return out;
}

Result<std::int64_t> parseInteger(std::string_view text, const std::string& where, std::int64_t min,
                                  std::int64_t max) {
  std::int64_t v = 0;
  const auto [end, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (text.empty() || ec == std::errc::invalid_argument || end != text.data() + text.size()) {
    return Error::invalid(where, "not an integer: " + quoteInput(text));
  }
  if (ec == std::errc::result_out_of_range || v < min || v > max) {
    return Error::invalid(where, "must be within " + std::to_string(min) + ".." +
                                     std::to_string(max) + ", got " + quoteInput(text));
  }
  return v;
}

Result<SubmapId> parseSubmapId(std::string_view text, const std::string& where) {
  TA_ASSIGN_OR_RETURN(const std::int64_t v,
                      parseInteger(text, where, 1, std::numeric_limits<std::int64_t>::max()));
  return SubmapId{v};
}

Status checkRoverId(std::string_view rover, const std::string& where) {
  bool ok = !rover.empty() && rover.size() <= 64;
  for (const char c : rover) {
    ok = ok && ((c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                c == '.' || c == '_' || c == '-');
  }
  if (!ok) return Error::invalid(where, "must be 1-64 characters of A-Z a-z 0-9 . _ -");
  return {};
}

std::string percentEncode(std::string_view text) {
  static constexpr char kHex[] = "0123456789ABCDEF";
  std::string out;
  out.reserve(text.size());
  for (const char c : text) {
    const bool keep = (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') ||
                      c == '-' || c == '.' || c == '_' || c == '~' || c == ',' || c == ':' ||
                      c == '/';
    if (keep) {
      out.push_back(c);
    } else {
      const auto byte = static_cast<unsigned char>(c);
      out.push_back('%');
      out.push_back(kHex[byte >> 4]);
      out.push_back(kHex[byte & 0xf]);
    }
  }
  return out;
}

Result<std::optional<double>> parseMaxErrorM(const QueryParams& query) {
  const std::string* text = query.find("max_error_m");
  if (text == nullptr) return std::optional<double>();
  TA_ASSIGN_OR_RETURN(const double v, parseFiniteNumber(*text, "max_error_m"));
  if (!(v > 0)) return Error::invalid("max_error_m", "must be over 0 metres");
  return std::optional<double>(v);
}

}  // namespace ta::api
