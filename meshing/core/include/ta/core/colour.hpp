#pragma once
// A point's or vertex's RGB colour as the sensor file gave it: each channel
// in [0, 2^bits - 1], where bits (8 or 16) is the depth of the cloud or mesh
// that holds it. Kept at the input's own depth (8-bit files stay 8-bit), so
// a colour is never rescaled on its way to the exports.

#include <array>
#include <cstdint>

namespace ta {

using Rgb = std::array<std::uint16_t, 3>;

// The two depths a colour is kept at.
inline constexpr int kColourBits8 = 8;
inline constexpr int kColourBits16 = 16;

// Whether `bits` is a depth a colour is kept at.
inline bool validColourBits(int bits) {
  return bits == kColourBits8 || bits == kColourBits16;
}

}  // namespace ta
