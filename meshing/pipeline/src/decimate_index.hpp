#pragma once
// Private to the decimation (decimate.cpp and the files split from it): the
// index of nothing, and the key of a directed edge.

#include <cstdint>
#include <limits>

namespace ta::meshing::detail {

// No vertex, triangle, corner or heap slot: the end of a list, an empty slot.
inline constexpr std::uint32_t kNone = std::numeric_limits<std::uint32_t>::max();

// The directed edge a->b as one 64-bit key (a in the high half), so that a
// boundary edge's records (BoundaryRecords) are found by one hash look-up.
inline std::uint64_t edgeKey(std::uint32_t a, std::uint32_t b) {
  return (std::uint64_t{a} << 32) | b;
}

}  // namespace ta::meshing::detail
