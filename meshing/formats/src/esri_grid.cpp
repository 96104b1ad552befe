// The ESRI ASCII grid (ta/formats/esri_grid.hpp): reader and writer.
//
// Reading choices (parseEsriAscii):
// - A header line is one whose first token starts with a letter and is not a
//   number ("nan" and "inf" are numbers, so such a body line is reported as a
//   non-finite value, not as an unknown key).
// - Each grid row is one line: a writer that wraps rows is refused with "too
//   few values" rather than silently shifting every later row.
// - Integers in the header are whole decimal numbers ("60", not "60.0").

#include "ta/formats/esri_grid.hpp"

#include <algorithm>
#include <cassert>
#include <charconv>
#include <cmath>
#include <cstdint>
#include <limits>
#include <optional>
#include <system_error>
#include <utility>
#include <vector>

#include "ta/formats/text_scan.hpp"

namespace ta::formats {
namespace {

constexpr float kNaN = std::numeric_limits<float>::quiet_NaN();
constexpr float kInf = std::numeric_limits<float>::infinity();
// The smallest double magnitude that rounds to float32 infinity: FLT_MAX plus
// half its ulp (a tie rounds to the even "2^128").
constexpr double kFloatOverflow = 0x1.ffffffp127;

// ---- text helpers --------------------------------------------------------
// The line cursor, tokenizer, quoting and shortest number text are shared
// with the point readers (ta/formats/text_scan.hpp).

using text::appendShortest;
using text::LineCursor;
using text::showText;

bool isAlpha(char c) {
  return (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z');
}

std::string_view nextToken(std::string_view& rest) {
  return text::nextToken(rest, text::isSpace);
}

enum class RealParse { kOk, kNotANumber, kOutOfRange };

// The whole token as a double, locale-free. "nan" and "inf" parse (callers
// check finiteness); a leading "+" is accepted.
RealParse parseReal(std::string_view token, double& out) {
  if (!token.empty() && token.front() == '+') {
    token.remove_prefix(1);
    if (!token.empty() && (token.front() == '+' || token.front() == '-'))
      return RealParse::kNotANumber;
  }
  if (token.empty()) return RealParse::kNotANumber;
  const char* last = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), last, out, std::chars_format::general);
  if (ptr != last) return RealParse::kNotANumber;
  if (ec == std::errc::result_out_of_range) return RealParse::kOutOfRange;
  if (ec != std::errc()) return RealParse::kNotANumber;
  return RealParse::kOk;
}

using text::CountParse;
using text::parseCount;

// double -> float32 rounded to nearest, without the undefined behaviour of
// an out-of-range cast: magnitudes that round past FLT_MAX become +-inf.
float toFloat32(double v) {
  if (std::isnan(v)) return kNaN;
  if (v >= kFloatOverflow) return kInf;
  if (v <= -kFloatOverflow) return -kInf;
  return static_cast<float>(v);
}

enum class Float32Parse { kOk, kNotANumber, kNotFinite, kOutOfDoubleRange };

// The whole token rounded once, decimal to float32 (rounding through a double
// first could land on a float32 midpoint and round the wrong way); +-inf past
// the float32 range, 0 or a subnormal below it. "nan" and "inf" are
// kNotFinite; past the double range is kOutOfDoubleRange.
Float32Parse parseFloat32(std::string_view token, float& out) {
  if (!token.empty() && token.front() == '+') {
    token.remove_prefix(1);
    if (!token.empty() && (token.front() == '+' || token.front() == '-'))
      return Float32Parse::kNotANumber;
  }
  if (token.empty()) return Float32Parse::kNotANumber;
  const char* last = token.data() + token.size();
  const auto [ptr, ec] = std::from_chars(token.data(), last, out, std::chars_format::general);
  if (ptr != last) return Float32Parse::kNotANumber;
  if (ec == std::errc()) return std::isfinite(out) ? Float32Parse::kOk : Float32Parse::kNotFinite;
  if (ec != std::errc::result_out_of_range) return Float32Parse::kNotANumber;
  double wide = 0;
  const auto [wide_ptr, wide_ec] =
      std::from_chars(token.data(), last, wide, std::chars_format::general);
  (void)wide_ptr;  // the same token, already known to be all number
  if (wide_ec != std::errc()) return Float32Parse::kOutOfDoubleRange;
  out = std::fabs(wide) >= 1 ? (wide > 0 ? kInf : -kInf) : static_cast<float>(wide);
  return Float32Parse::kOk;
}

// ---- ESRI header ---------------------------------------------------------

enum Key {
  kNcols,
  kNrows,
  kXllcorner,
  kXllcenter,
  kYllcorner,
  kYllcenter,
  kCellsize,
  kNodata,
  kKeyCount
};
constexpr const char* kKeyNames[kKeyCount] = {"ncols",     "nrows",       "xllcorner",
                                              "xllcenter", "yllcorner",   "yllcenter",
                                              "cellsize",  "NODATA_value"};

std::optional<Key> keyOf(std::string_view token) {
  for (int k = 0; k < kKeyCount; ++k) {
    const std::string_view name = kKeyNames[k];
    if (name.size() != token.size()) continue;
    bool same = true;
    for (std::size_t i = 0; i < name.size() && same; ++i) {
      const auto lower = [](char c) {
        return (c >= 'A' && c <= 'Z') ? static_cast<char>(c - 'A' + 'a') : c;
      };
      same = lower(name[i]) == lower(token[i]);
    }
    if (same) return static_cast<Key>(k);
  }
  return std::nullopt;
}

struct HeaderEntry {
  bool seen = false;
  std::size_t line_no = 0;
  std::string_view value;
};

std::string lineWhere(std::size_t line_no) {
  return "dem: line " + std::to_string(line_no);
}

Result<std::size_t> headerCount(const HeaderEntry& e, Key key) {
  std::uint64_t v = 0;
  const std::string name = kKeyNames[key];
  switch (parseCount(e.value, v)) {
    case CountParse::kOk:
      break;
    case CountParse::kNotANumber:
      return Error::invalid(lineWhere(e.line_no),
                            name + " " + showText(e.value) + " is not a whole number");
    case CountParse::kNegative:
      return Error::invalid(lineWhere(e.line_no), name + " " + showText(e.value) + " is negative");
    case CountParse::kTooLarge:
      return Error::tooLarge(lineWhere(e.line_no),
                             name + " " + showText(e.value) +
                                 " is over the limit of 2^28 = " + std::to_string(kMaxDemCells));
  }
  if (v == 0) return Error::invalid(lineWhere(e.line_no), name + " must be at least 1");
  if (v > kMaxDemCells) {
    return Error::tooLarge(lineWhere(e.line_no),
                           name + " " + std::to_string(v) +
                               " is over the limit of 2^28 = " + std::to_string(kMaxDemCells));
  }
  return static_cast<std::size_t>(v);
}

Result<double> headerReal(const HeaderEntry& e, Key key) {
  double v = 0;
  const std::string name = kKeyNames[key];
  switch (parseReal(e.value, v)) {
    case RealParse::kOk:
      break;
    case RealParse::kNotANumber:
      return Error::invalid(lineWhere(e.line_no),
                            name + " " + showText(e.value) + " is not a number");
    case RealParse::kOutOfRange:
      return Error::invalid(lineWhere(e.line_no),
                            name + " " + showText(e.value) + " is out of the double range");
  }
  if (!std::isfinite(v))
    return Error::invalid(lineWhere(e.line_no), name + " " + showText(e.value) + " is not finite");
  return v;
}

// Which of the pair (corner, centre) the header gave; exactly one is required.
Result<Key> cornerOrCentre(const HeaderEntry* entries, Key corner, Key centre,
                           std::size_t end_line) {
  if (entries[corner].seen && entries[centre].seen) {
    return Error::invalid(
        lineWhere(std::max(entries[corner].line_no, entries[centre].line_no)),
        std::string("both ") + kKeyNames[corner] + " and " + kKeyNames[centre] + " are given");
  }
  if (!entries[corner].seen && !entries[centre].seen) {
    return Error::invalid(lineWhere(end_line), std::string("missing header key '") +
                                                   kKeyNames[corner] + "' (or '" +
                                                   kKeyNames[centre] + "')");
  }
  return entries[corner].seen ? corner : centre;
}

// How the writer spells a nodata value: a float32 in its shortest form, any
// other double in its own.
std::string nodataText(double v) {
  std::string out;
  if (static_cast<double>(toFloat32(v)) == v) {
    appendShortest(out, static_cast<float>(v));
  } else {
    appendShortest(out, v);
  }
  return out;
}

// The NODATA_value text writeEsriAscii writes (see the header's contract):
// one whose float32 reading, exactly as parseEsriAscii will read it, equals
// no valid height.
std::string chooseNodataText(const DemGrid& g, double requested) {
  if (std::isfinite(requested)) {
    std::string text = nodataText(requested);
    float key = 0;
    (void)parseFloat32(text, key);  // finite, so kOk
    if (std::none_of(g.heights_m.begin(), g.heights_m.end(), [key](float h) { return h == key; }))
      return text;
  }
  float lowest = kInf;
  for (const float h : g.heights_m) {
    if (!std::isnan(h)) lowest = std::min(lowest, h);
  }
  if (std::isinf(lowest)) return "-9999";  // no valid height at all
  const float below = std::nextafter(lowest, -kInf);
  return std::isfinite(below) ? nodataText(below) : "-1e+39";
}

}  // namespace

Result<DemGrid> parseEsriAscii(std::string_view text) {
  const std::size_t start = text.substr(0, 3) == "\xEF\xBB\xBF" ? 3 : 0;
  LineCursor cursor(text, start);
  HeaderEntry entries[kKeyCount];
  std::string_view line;
  bool have_data_line = false;
  std::size_t data_offset = text.size();  // where the first data line starts
  for (std::size_t line_start = cursor.offset(); cursor.next(line); line_start = cursor.offset()) {
    std::string_view rest = line;
    const std::string_view first = nextToken(rest);
    if (first.empty()) continue;
    double ignored = 0;
    if (!isAlpha(first.front()) || parseReal(first, ignored) == RealParse::kOk) {
      have_data_line = true;
      data_offset = line_start;
      break;
    }
    const std::size_t line_no = cursor.lineNo();
    const std::optional<Key> key = keyOf(first);
    if (!key) return Error::invalid(lineWhere(line_no), "unknown header key " + showText(first));
    HeaderEntry& e = entries[*key];
    if (e.seen) {
      return Error::invalid(lineWhere(line_no), std::string("duplicate header key '") +
                                                    kKeyNames[*key] + "' (first on line " +
                                                    std::to_string(e.line_no) + ")");
    }
    e.seen = true;
    e.line_no = line_no;
    e.value = nextToken(rest);
    if (e.value.empty())
      return Error::invalid(lineWhere(line_no), std::string(kKeyNames[*key]) + " has no value");
    const std::string_view extra = nextToken(rest);
    if (!extra.empty()) {
      return Error::invalid(lineWhere(line_no), "unexpected " + showText(extra) +
                                                    " after the value of " + kKeyNames[*key]);
    }
  }
  // Problems of the header as a whole are reported on the first data line, or
  // on the line after the text's end.
  const std::size_t end_line = have_data_line ? cursor.lineNo() : cursor.lineNo() + 1;
  for (const Key required : {kNcols, kNrows}) {
    if (!entries[required].seen) {
      return Error::invalid(lineWhere(end_line),
                            std::string("missing header key '") + kKeyNames[required] + "'");
    }
  }
  TA_ASSIGN_OR_RETURN(const Key x_key, cornerOrCentre(entries, kXllcorner, kXllcenter, end_line));
  TA_ASSIGN_OR_RETURN(const Key y_key, cornerOrCentre(entries, kYllcorner, kYllcenter, end_line));
  if (!entries[kCellsize].seen)
    return Error::invalid(lineWhere(end_line), "missing header key 'cellsize'");

  DemGrid grid;
  TA_ASSIGN_OR_RETURN(grid.ncols, headerCount(entries[kNcols], kNcols));
  TA_ASSIGN_OR_RETURN(grid.nrows, headerCount(entries[kNrows], kNrows));
  if (auto p = demCountsProblem(grid.ncols, grid.nrows)) {
    return Error::tooLarge(lineWhere(std::max(entries[kNcols].line_no, entries[kNrows].line_no)),
                           *p);
  }
  TA_ASSIGN_OR_RETURN(grid.cell_m, headerReal(entries[kCellsize], kCellsize));
  if (auto p = demCellProblem(grid.cell_m))
    return Error::invalid(lineWhere(entries[kCellsize].line_no), "cellsize " + *p);
  TA_ASSIGN_OR_RETURN(const double x_ll, headerReal(entries[x_key], x_key));
  TA_ASSIGN_OR_RETURN(const double y_ll, headerReal(entries[y_key], y_key));
  grid.x0_m = x_key == kXllcenter ? x_ll - grid.cell_m / 2 : x_ll;
  grid.y0_m = y_key == kYllcenter ? y_ll - grid.cell_m / 2 : y_ll;
  if (auto p = demAxisProblem('x', grid.x0_m, grid.ncols, grid.cell_m)) {
    return Error::invalid(lineWhere(entries[x_key].line_no), *p);
  }
  if (auto p = demAxisProblem('y', grid.y0_m, grid.nrows, grid.cell_m)) {
    return Error::invalid(lineWhere(entries[y_key].line_no), *p);
  }
  bool has_nodata = false;
  float nodata_key = 0;  // NODATA_value as float32, the form values are compared in
  if (entries[kNodata].seen) {
    TA_RETURN_IF_ERROR(headerReal(entries[kNodata], kNodata));
    has_nodata = true;
    (void)parseFloat32(entries[kNodata].value, nodata_key);  // a finite double, so kOk
  }

  // Every value takes at least one character and a separator (the last one no
  // separator), so the text bounds the allocation.
  const std::size_t cells = grid.ncols * grid.nrows;
  const std::size_t body_bytes = text.size() - data_offset;
  if (cells > (body_bytes + 1) / 2) {
    return Error::invalid(lineWhere(end_line),
                          "the header promises " + std::to_string(cells) + " values (" +
                              std::to_string(grid.ncols) + " x " + std::to_string(grid.nrows) +
                              ") but only " + std::to_string(body_bytes) + " bytes follow");
  }
  grid.heights_m.assign(cells, kNaN);

  std::size_t rows_read = 0;
  for (bool more = have_data_line; more; more = cursor.next(line)) {
    const std::size_t line_no = cursor.lineNo();
    std::string_view rest = line;
    std::string_view token = nextToken(rest);
    if (token.empty()) continue;
    if (rows_read == grid.nrows) {
      return Error::invalid(lineWhere(line_no),
                            "too many rows: more than nrows = " + std::to_string(grid.nrows));
    }
    const std::size_t row = grid.nrows - 1 - rows_read;  // the north row comes first
    float* out = grid.heights_m.data() + row * grid.ncols;
    std::size_t col = 0;
    for (; !token.empty(); token = nextToken(rest), ++col) {
      if (col == grid.ncols) {
        return Error::invalid(lineWhere(line_no),
                              "too many values: more than ncols = " + std::to_string(grid.ncols));
      }
      float f = 0;
      switch (parseFloat32(token, f)) {
        case Float32Parse::kOk:
          break;
        case Float32Parse::kNotANumber:
          return Error::invalid(lineWhere(line_no), showText(token) + " is not a number");
        case Float32Parse::kNotFinite:
          return Error::invalid(lineWhere(line_no), showText(token) + " is not finite");
        case Float32Parse::kOutOfDoubleRange:
          return Error::invalid(lineWhere(line_no),
                                showText(token) + " is out of the double range");
      }
      if (has_nodata && f == nodata_key) {
        out[col] = kNaN;
      } else if (!std::isfinite(f)) {
        return Error::invalid(lineWhere(line_no),
                              showText(token) + " is outside the float32 range");
      } else {
        out[col] = f;
      }
    }
    if (col < grid.ncols) {
      return Error::invalid(lineWhere(line_no), "too few values: " + std::to_string(col) +
                                                    " of ncols = " + std::to_string(grid.ncols));
    }
    ++rows_read;
  }
  if (rows_read < grid.nrows) {
    return Error::invalid(lineWhere(cursor.lineNo() + 1),
                          "too few rows: the text ends after " + std::to_string(rows_read) +
                              " of nrows = " + std::to_string(grid.nrows));
  }
  return grid;
}

std::string writeEsriAscii(const DemGrid& grid, double nodata) {
  EsriAsciiWriter writer(grid, nodata);
  constexpr std::size_t kWhole = std::numeric_limits<std::size_t>::max();
  std::string out;
  writer.next(out, kWhole);  // the whole text in one piece
  return out;
}

EsriAsciiWriter::EsriAsciiWriter(const DemGrid& grid, double nodata)
    : grid_(&grid), nodata_text_(chooseNodataText(grid, nodata)) {
  assert(grid.heights_m.size() == grid.ncols * grid.nrows);
  header_ = "ncols " + std::to_string(grid.ncols) + "\nnrows " + std::to_string(grid.nrows) +
            "\nxllcorner ";
  appendShortest(header_, grid.x0_m);
  header_ += "\nyllcorner ";
  appendShortest(header_, grid.y0_m);
  header_ += "\ncellsize ";
  appendShortest(header_, grid.cell_m);
  header_ += "\nNODATA_value " + nodata_text_ + "\n";
  // A row at a time through a plain buffer: appending each number to the
  // string costs more than formatting it.
  constexpr std::size_t kMaxFloatChars = 16;  // "-1.17549435e-38"
  row_text_.resize(grid.ncols * (std::max(kMaxFloatChars, nodata_text_.size()) + 1) + 1);
}

bool EsriAsciiWriter::next(std::string& out, std::size_t max_bytes) {
  const DemGrid& grid = *grid_;
  out.clear();
  const bool header = !header_.empty();
  if (header) out = std::exchange(header_, {});
  if (!header && rows_done_ == grid.nrows) return false;
  // A hint: most heights print in 11 bytes or fewer.
  const std::size_t left = (grid.nrows - rows_done_) * grid.ncols * 12;
  out.reserve(out.size() + std::min(left, max_bytes) + 1);
  for (; rows_done_ < grid.nrows && out.size() < max_bytes; ++rows_done_) {
    const std::size_t row = grid.nrows - 1 - rows_done_;  // north row first
    const float* h = grid.heights_m.data() + row * grid.ncols;
    char* p = row_text_.data();
    char* const end = row_text_.data() + row_text_.size();
    for (std::size_t col = 0; col < grid.ncols; ++col) {
      if (col) *p++ = ' ';
      if (std::isnan(h[col])) {
        p = std::copy(nodata_text_.begin(), nodata_text_.end(), p);
      } else {
        p = std::to_chars(p, end, h[col]).ptr;
      }
    }
    *p++ = '\n';
    out.append(row_text_.data(), static_cast<std::size_t>(p - row_text_.data()));
  }
  return true;
}

}  // namespace ta::formats
