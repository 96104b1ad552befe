#pragma once
// Deterministic randomness for the simulator.
//
// The standard distributions (std::normal_distribution and friends) are
// implementation-defined, so the same seed could give other terrain on another
// standard library. Everything here is specified bit for bit: splitmix64 for
// hashing and seeding, xoshiro256** for streams, Box–Muller for Gaussians.
// Per-ray noise is drawn from a hash of (seed, scan index, ray index) rather
// than from a shared stream, so the result does not depend on thread count.

#include <cmath>
#include <cstdint>
#include <numbers>

namespace ta::sim {

// splitmix64's output function applied to x + golden gamma: a fast, well-mixed
// 64-bit hash of one word.
constexpr std::uint64_t splitmix64(std::uint64_t x) {
  std::uint64_t z = x + 0x9E3779B97F4A7C15ULL;
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
  return z ^ (z >> 31);
}

// Hash of an ordered pair of words; hashMix(a, b) != hashMix(b, a) in general.
constexpr std::uint64_t hashMix(std::uint64_t a, std::uint64_t b) {
  return splitmix64(splitmix64(a) ^ (b + 0x632BE59BD9B4E019ULL));
}

// Hash of an ordered triple of words.
constexpr std::uint64_t hashMix(std::uint64_t a, std::uint64_t b, std::uint64_t c) {
  return hashMix(hashMix(a, b), c);
}

// The top 53 bits of `bits` as a double in [0, 1).
constexpr double unitFromBits(std::uint64_t bits) {
  return static_cast<double>(bits >> 11) * 0x1.0p-53;
}

// A standard normal deviate from one hash (Box–Muller, cosine branch). The
// first uniform lies in (0, 1] so the logarithm is finite.
inline double gaussianFromHash(std::uint64_t hash) {
  const double u1 = (static_cast<double>(splitmix64(hash) >> 11) + 1.0) * 0x1.0p-53;
  const double u2 = unitFromBits(splitmix64(hash ^ 0xD1B54A32D192ED03ULL));
  return std::sqrt(-2.0 * std::log(u1)) * std::cos(2.0 * std::numbers::pi * u2);
}

// xoshiro256** (Blackman & Vigna): a small, fast stream generator, seeded by
// running splitmix64 over the seed as its authors recommend.
class Rng {
 public:
  explicit Rng(std::uint64_t seed) {
    std::uint64_t x = seed;
    for (auto& word : s_) {
      word = splitmix64(x);
      x += 0x9E3779B97F4A7C15ULL;
    }
  }

  std::uint64_t next() {
    const std::uint64_t result = rotl(s_[1] * 5, 7) * 9;
    const std::uint64_t t = s_[1] << 17;
    s_[2] ^= s_[0];
    s_[3] ^= s_[1];
    s_[1] ^= s_[2];
    s_[0] ^= s_[3];
    s_[2] ^= t;
    s_[3] = rotl(s_[3], 45);
    return result;
  }

  // Uniform in [0, 1).
  double uniform() { return unitFromBits(next()); }
  // Uniform in [lo, hi).
  double uniform(double lo, double hi) { return lo + (hi - lo) * uniform(); }
  // Standard normal (Box–Muller; one draw per call, no cached second value).
  double gaussian() { return gaussianFromHash(next()); }

 private:
  static constexpr std::uint64_t rotl(std::uint64_t x, int k) { return (x << k) | (x >> (64 - k)); }
  std::uint64_t s_[4];
};

}  // namespace ta::sim
