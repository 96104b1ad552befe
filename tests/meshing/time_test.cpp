#include "ta/core/time.hpp"

#include <catch2/catch.hpp>

TEST_CASE("RFC 3339 times parse to milliseconds since the epoch") {
  CHECK(ta::parseRfc3339("1970-01-01T00:00:00Z", "t").value() == 0);
  CHECK(ta::parseRfc3339("2026-12-12T14:13:43Z", "t").value() == 1797084823000);
  CHECK(ta::parseRfc3339("2026-12-12T14:13:43.25Z", "t").value() == 1797084823250);
  CHECK(ta::parseRfc3339("2026-12-12T14:13:43.123456Z", "t").value() == 1797084823123);
  CHECK(ta::parseRfc3339("2026-12-12T16:13:43+02:00", "t").value() == 1797084823000);
  CHECK(ta::parseRfc3339("2026-12-12T09:13:43-05:00", "t").value() == 1797084823000);
  CHECK(ta::parseRfc3339("1969-12-31T23:59:59.999Z", "t").value() == -1);
  CHECK(ta::parseRfc3339("2024-02-29T00:00:00Z", "t").ok());
}

TEST_CASE("malformed RFC 3339 times are rejected with the field named") {
  for (const char* bad : {"", "2026-12-12", "2026-12-12T14:13:43", "2026-13-01T00:00:00Z",
                          "2023-02-29T00:00:00Z", "2026-12-12T24:00:00Z", "2026-12-12T14:13:43.Z",
                          "2026-12-12T14:13:43+2:00", "2026-12-12T14:13:43Zjunk", "yesterday"}) {
    INFO(bad);
    const auto r = ta::parseRfc3339(bad, "captured_at");
    REQUIRE_FALSE(r.ok());
    CHECK(r.error().where == "captured_at");
  }
}

TEST_CASE("formatting a time and parsing it back is the identity") {
  for (const std::int64_t ms : {std::int64_t{0}, std::int64_t{-1}, std::int64_t{1797084823250},
                                std::int64_t{951782400000}, std::int64_t{4102444799999}}) {
    INFO(ms);
    CHECK(ta::parseRfc3339(ta::formatRfc3339(ms), "t").value() == ms);
  }
  CHECK(ta::formatRfc3339(1797084823250) == "2026-12-12T14:13:43.250Z");
}
