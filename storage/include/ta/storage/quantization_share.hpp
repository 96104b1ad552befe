#pragma once
// The quantization-share rule, one for ingest, compaction and storeSubmap.
// Of an error budget (a submap's max_error_m, or what a mesh-only compaction
// has left of it) a share goes to Draco's position quantization and the
// decimation works to the rest: reserved_error_m = share * budget_m. A share
// is within (0, 0.5], so quantization always has some room and decimation
// always keeps at least half the budget.

#include <string>

#include "ta/core/result.hpp"

namespace ta::storage {

inline constexpr double kMaxQuantizationShare = 0.5;

// kInvalid at "quantization_share" unless 0 < share <= 0.5 (NaN fails).
Status validateQuantizationShare(double share);

// The part of budget_m left to quantization: share * budget_m, metres.
// Precondition: validateQuantizationShare(share) passed.
double quantizationBudgetM(double share, double budget_m);

// The same rule checked on what a share became: kInvalid at `where` unless
// 0 < reserved_error_m <= 0.5 * max_error_m (storeSubmap, whose caller has
// already applied the share).
Status validateReservedError(double reserved_error_m, double max_error_m, const std::string& where);

}  // namespace ta::storage
