#pragma once
// nlohmann-json has no nesting limit of its own and recurses per level, so
// every JSON document from outside is screened here first.

#include <string>
#include <string_view>

#include "ta/core/result.hpp"

namespace ta::formats {

inline constexpr int kMaxJsonDepth = 32;

// Fails with Error::invalid(where, ...) if arrays/objects nest deeper than
// `max_depth` (strings and escapes are honoured while counting).
Status checkJsonNesting(std::string_view json, const std::string& where,
                        int max_depth = kMaxJsonDepth);

}  // namespace ta::formats
