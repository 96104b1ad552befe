#pragma once
// The raw points of a queued scan as stored: the 'ta-points-1' layout
//   "TAP1" | u32 flags (bit 0: intensity, bit 1: 8-bit colour, bit 2:
//   16-bit colour) | u64 count | count x (f32 x, f32 y, f32 z) |
//   count x f32 intensity (if flagged) | count x (r, g, b) as u8 or u16 (if
//   flagged)
// little-endian, then zstd-compressed. Private to storage.

#include <string>
#include <string_view>

#include "hash.hpp"
#include "ta/core/result.hpp"
#include "ta/core/scan.hpp"

namespace ta::storage {

// The uncompressed layout (what the payload hash covers).
std::string packPoints(const PointCloud& cloud);
Result<PointCloud> unpackPoints(std::string_view packed, const std::string& where);

// The payload hash of a queued scan: SHA-256 of its canonical sidecar JSON,
// a NUL byte, and its packed points.
Sha256Digest payloadDigestOf(std::string_view sidecar, std::string_view packed);

// The stored form of packed points: the header as is, then the floats as
// byte planes (every x's lowest byte, then the next byte..., then y, z,
// intensity and each colour channel), zstd-compressed at a fast level. Grouping the bytes by
// significance lets zstd find the redundancy of neighbouring points' signs,
// exponents and high mantissa bits (the figure is in docs/BENCHMARKS.md).
Result<std::string> compressPoints(std::string_view packed);
// The inverse; refuses frames that claim more than max_bytes or whose content
// is not a packed point layout (kCorrupt naming `where`).
Result<std::string> decompressPoints(std::string_view frame, std::size_t max_bytes,
                                     const std::string& where);

}  // namespace ta::storage
