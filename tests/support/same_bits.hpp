#pragma once
// Bit-exact float comparison for round-trip tests (NaN payloads and -0 included).

#include <bit>
#include <cstdint>

namespace ta::test {

inline bool sameBits(float a, float b) {
  return std::bit_cast<std::uint32_t>(a) == std::bit_cast<std::uint32_t>(b);
}

}  // namespace ta::test
