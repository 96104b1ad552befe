#pragma once
// The sidecar: a scan's metadata as JSON, beside its point file.
//
// {
//   "scan_id": "3f2b...-...",            UUID, required
//   "rover_id": "rover-1",               required, [A-Za-z0-9._-]{1,64}
//   "captured_at": "2026-12-12T14:13:43.250Z",   RFC 3339, required
//   "pose": {"t": [x, y, z], "q": [w, x, y, z], "covariance": [36 numbers]?},
//   "sensor": {"model": "ilris-3d", "mast_height_m": 0.5, "hfov_deg": 40,
//              "vfov_deg": 40, "max_range_m": 50},   each optional (defaults)
//   "truth": {"class": "flat", "fraction": {"flat": .., "hill": .., "obstacles": ..}}?
// }
// Unknown keys are ignored so that newer writers stay readable.

#include <cstdint>
#include <string>
#include <string_view>

#include "ta/core/result.hpp"
#include "ta/core/scan.hpp"

namespace ta::formats {

// The capture times a sidecar may carry, in ms since the Unix epoch:
// 1970-01-01T00:00:00Z to 9999-12-31T23:59:59.999Z (UTC, after the offset).
inline constexpr std::int64_t kMinCapturedAtMs = 0;
inline constexpr std::int64_t kMaxCapturedAtMs = 253402300799999;

// Parses and validates a sidecar. Errors name the field ("pose.q"): kInvalid
// for malformed JSON or fields, kUnprocessable ("captured_at") for a
// well-formed time outside [kMinCapturedAtMs, kMaxCapturedAtMs].
Result<ScanMeta> parseSidecar(std::string_view json);

// Writes the sidecar as pretty-printed JSON (deterministic key order).
std::string writeSidecar(const ScanMeta& meta);

}  // namespace ta::formats
