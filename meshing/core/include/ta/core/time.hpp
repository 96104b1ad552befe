#pragma once
// RFC 3339 timestamps <-> milliseconds since the Unix epoch (UTC).

#include <cstdint>
#include <string>
#include <string_view>

#include "ta/core/result.hpp"

namespace ta {

// Parses "2026-12-12T14:13:43Z", with optional fractional seconds (kept to the
// millisecond) and a "Z" or "+hh:mm"/"-hh:mm" offset.
Result<std::int64_t> parseRfc3339(std::string_view text, std::string_view where);

// Formats as "YYYY-MM-DDThh:mm:ss.sssZ" (UTC, always milliseconds).
std::string formatRfc3339(std::int64_t ms_since_epoch);

// The wall clock now, in milliseconds since the Unix epoch.
std::int64_t nowMs();

}  // namespace ta
