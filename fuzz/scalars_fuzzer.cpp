// The scalar parsers that read a client's text (a path segment, a query
// value, a sidecar field): UUIDs, RFC 3339 times, numbers, number lists,
// integers, submap ids, rover ids, terrain classes and percent-decoding. None
// crashes on any text; what they accept reads back the same through the
// matching writer.

#include <cmath>
#include <cstddef>
#include <cstdint>
#include <string>

#include "fuzz_check.hpp"
#include "query.hpp"
#include "ta/core/ids.hpp"
#include "ta/core/scan.hpp"
#include "ta/core/time.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ta;
  using namespace ta::api;
  const std::string_view text = fuzz::bytesOf(data, size);

  if (const auto id = ScanId::parse(text); id.ok()) {
    const std::string canonical = id->str();
    TA_FUZZ_CHECK(canonical.size() == 36);
    const auto again = ScanId::parse(canonical);
    TA_FUZZ_CHECK(again.ok() && *again == *id);
  } else {
    TA_FUZZ_CHECK_NAMED(id);
  }

  if (const auto ms = parseRfc3339(text, "captured_at"); ms.ok()) {
    const auto again = parseRfc3339(formatRfc3339(*ms), "captured_at");
    TA_FUZZ_CHECK(again.ok() && *again == *ms);
  } else {
    TA_FUZZ_CHECK_NAMED(ms);
  }

  if (const auto x = parseFiniteNumber(text, "x"); x.ok()) {
    TA_FUZZ_CHECK(std::isfinite(*x));
  } else {
    TA_FUZZ_CHECK_NAMED(x);
  }
  if (const auto list = parseNumberList(text, "bbox"); list.ok()) {
    for (const double v : *list) TA_FUZZ_CHECK(std::isfinite(v));
  } else {
    TA_FUZZ_CHECK_NAMED(list);
  }
  if (const auto n = parseInteger(text, "limit", -5, 10000); n.ok()) {
    TA_FUZZ_CHECK(*n >= -5 && *n <= 10000);
  } else {
    TA_FUZZ_CHECK_NAMED(n);
  }
  if (const auto id = parseSubmapId(text, "id"); id.ok()) {
    TA_FUZZ_CHECK(id->value > 0);
  } else {
    TA_FUZZ_CHECK_NAMED(id);
  }
  if (const auto rover = checkRoverId(text, "rover_id"); rover.ok()) {
    TA_FUZZ_CHECK(!text.empty() && text.size() <= 64);
  }
  (void)parseTerrainClass(std::string(text), "class");

  // Whatever decodes, encodes to text that decodes to the same bytes.
  if (const auto decoded = percentDecode(text, "q"); decoded.ok()) {
    const std::string encoded = percentEncode(*decoded);
    const auto again = percentDecode(encoded, "q");
    TA_FUZZ_CHECK(again.ok() && *again == *decoded);
  } else {
    TA_FUZZ_CHECK_NAMED(decoded);
  }
  (void)quoteInput(text);
  return 0;
}
