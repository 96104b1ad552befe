#pragma once
// Procedural noise for the simulated ground: 2D gradient (Perlin-style) noise
// and its fractal sum (fBm). Lattice gradients come from an integer hash of the
// lattice point and the seed, so no permutation table is shared and the same
// seed gives the same field on every platform.

#include <cstdint>

namespace ta::sim {

// Gradient noise at (x, y) in lattice units: zero on integer points, smooth
// (quintic fade), values within about [-1, 1]. Different seeds give
// independent fields.
double gradientNoise2d(double x, double y, std::uint64_t seed);

struct FbmParams {
  int octaves = 6;                 // number of summed octaves, >= 1
  double base_wavelength_m = 3.0;  // wavelength of the first (largest) octave
  double gain = 0.5;               // amplitude ratio between octaves
  double lacunarity = 2.0;         // frequency ratio between octaves
};

// Fractional Brownian motion: sum over octaves o of gain^o * noise(x * f_o,
// y * f_o) with f_o = lacunarity^o / base_wavelength_m, divided by the sum of
// the amplitudes so the result stays within about [-1, 1]. x, y in metres.
// Each octave uses its own seed derived from `seed`.
double fbm2d(double x_m, double y_m, const FbmParams& params, std::uint64_t seed);

}  // namespace ta::sim
