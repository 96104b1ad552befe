#pragma once
// Query strings and path segments from outside: percent-decoding and the
// scalar parsers every handler shares. Every error names the parameter.
//
// Decoding follows RFC 3986: "%hh" is a byte, every other character stands
// for itself; "+" is a plus sign, not a space (so an RFC 3339 offset such as
// "+02:00" survives unencoded; a space must be sent as "%20"). Decoded
// control characters (below 0x20, and 0x7f) are refused.

#include <cstdint>
#include <initializer_list>
#include <optional>
#include <string>
#include <string_view>
#include <utility>
#include <vector>

#include "ta/core/ids.hpp"
#include "ta/core/number_text.hpp"
#include "ta/core/result.hpp"

namespace ta::api {

inline constexpr std::size_t kMaxQueryParams = 32;

// The value of a hex digit, or -1.
int hexValue(char c);

// ASCII lower-case (HTTP names and media types; no locale).
std::string asciiLower(std::string_view text);

// Percent-decodes `text`; errors name `where`.
Result<std::string> percentDecode(std::string_view text, const std::string& where);

// At most 60 characters of user input, quoted, for error details.
std::string quoteInput(std::string_view text);

// Numbers as text (ta/core/number_text.hpp): exact for keys, short for
// messages and metrics.
using ta::exactNumber;
using ta::shortNumber;

// The decoded parameters of a query string ("a=1&b=2", without the "?"), in
// order. A name appears at most once; a parameter without "=" has an empty
// value; empty pieces ("a=1&&b=2") are skipped.
class QueryParams {
 public:
  // Errors: bad percent-encoding (naming the parameter), a repeated name,
  // more than kMaxQueryParams parameters ("query").
  static Result<QueryParams> parse(std::string_view query);

  // The value of `name`, or nullptr.
  const std::string* find(std::string_view name) const;
  // kInvalid naming the first parameter not in `names`.
  Status allowOnly(std::initializer_list<std::string_view> names) const;
  // A copy without the parameters in `names` (a route that adds its own
  // parameters to a shared set such as the region filters).
  QueryParams without(std::initializer_list<std::string_view> names) const;

 private:
  std::vector<std::pair<std::string, std::string>> items_;
};

// A finite decimal number (std::from_chars, locale-free; one leading "+"
// allowed; the whole text must be the number).
Result<double> parseFiniteNumber(std::string_view text, const std::string& where);

// Comma-separated finite numbers.
Result<std::vector<double>> parseNumberList(std::string_view text, const std::string& where);

// A base-10 integer within [min, max].
Result<std::int64_t> parseInteger(std::string_view text, const std::string& where, std::int64_t min,
                                  std::int64_t max);

// A submap id: a positive base-10 integer.
Result<SubmapId> parseSubmapId(std::string_view text, const std::string& where);

// The `max_error_m` parameter of the mesh routes (a level of detail within
// it, metres), absent when not given. Errors: kInvalid ("max_error_m") for a
// value that is not a finite number over 0.
Result<std::optional<double>> parseMaxErrorM(const QueryParams& query);

// A rover id as a sidecar spells it: 1-64 characters of A-Z a-z 0-9 . _ -.
Status checkRoverId(std::string_view rover, const std::string& where);

// `text` percent-encoded for a query component of a link this service
// writes: RFC 3986 unreserved characters and "," ":" "/" stay as they are,
// every other byte becomes "%HH" ("+" too, which some clients read as a
// space). percentDecode turns it back into `text`.
std::string percentEncode(std::string_view text);

}  // namespace ta::api
