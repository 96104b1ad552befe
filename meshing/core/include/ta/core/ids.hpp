#pragma once
// Identifiers that must not be confused with one another or with plain
// numbers and strings.

#include <array>
#include <compare>
#include <cstdint>
#include <string>
#include <string_view>

#include "ta/core/result.hpp"

namespace ta {

// A scan id: a UUID chosen by the client, the idempotency key of a push.
// Canonical text form: 36 lower-case characters, 8-4-4-4-12 hex digits.
class ScanId {
 public:
  ScanId() = default;
  explicit ScanId(const std::array<std::uint8_t, 16>& bytes) : bytes_(bytes) {}

  // Parses the 8-4-4-4-12 form (either case). Errors name `where`.
  static Result<ScanId> parse(std::string_view text, std::string_view where = "scan_id");

  std::string str() const;
  const std::array<std::uint8_t, 16>& bytes() const { return bytes_; }
  bool isNil() const;

  auto operator<=>(const ScanId&) const = default;

 private:
  std::array<std::uint8_t, 16> bytes_{};
};

// A submap id: the atlas's own row id, positive.
struct SubmapId {
  std::int64_t value = 0;
  auto operator<=>(const SubmapId&) const = default;
};

}  // namespace ta
