#include "ta/sim/noise.hpp"

#include <cmath>

#include "ta/sim/random.hpp"

namespace ta::sim {
namespace {

// Sixteen unit gradient directions (every 22.5 degrees); a table avoids
// trigonometry per lattice corner, which dominates site build time otherwise.
constexpr double kGradients[16][2] = {
    {1.0, 0.0},        {-1.0, 0.0},       {0.0, 1.0},        {0.0, -1.0},
    {0.7071, 0.7071},  {-0.7071, 0.7071}, {0.7071, -0.7071}, {-0.7071, -0.7071},
    {0.9239, 0.3827},  {-0.9239, 0.3827}, {0.3827, -0.9239}, {-0.3827, -0.9239},
    {0.9239, -0.3827}, {-0.3827, 0.9239}, {0.3827, 0.9239},  {-0.9239, -0.3827},
};

double fade(double t) {
  return t * t * t * (t * (t * 6.0 - 15.0) + 10.0);
}

double cornerDot(std::int64_t ix, std::int64_t iy, double fx, double fy, std::uint64_t seed) {
  const std::uint64_t h = hashMix(seed, static_cast<std::uint64_t>(ix) * 0x8CB92BA72F3D8DD7ULL ^
                                            static_cast<std::uint64_t>(iy));
  const double* g = kGradients[h & 15];
  return g[0] * fx + g[1] * fy;
}

}  // namespace

double gradientNoise2d(double x, double y, std::uint64_t seed) {
  const double x0f = std::floor(x);
  const double y0f = std::floor(y);
  const auto ix = static_cast<std::int64_t>(x0f);
  const auto iy = static_cast<std::int64_t>(y0f);
  const double fx = x - x0f;
  const double fy = y - y0f;
  const double n00 = cornerDot(ix, iy, fx, fy, seed);
  const double n10 = cornerDot(ix + 1, iy, fx - 1.0, fy, seed);
  const double n01 = cornerDot(ix, iy + 1, fx, fy - 1.0, seed);
  const double n11 = cornerDot(ix + 1, iy + 1, fx - 1.0, fy - 1.0, seed);
  const double u = fade(fx);
  const double v = fade(fy);
  const double nx0 = n00 + u * (n10 - n00);
  const double nx1 = n01 + u * (n11 - n01);
  // 2D gradient noise with unit gradients peaks near +-0.7; scale towards +-1.
  return 1.4 * (nx0 + v * (nx1 - nx0));
}

double fbm2d(double x_m, double y_m, const FbmParams& params, std::uint64_t seed) {
  double sum = 0.0;
  double norm = 0.0;
  double amplitude = 1.0;
  double frequency = 1.0 / params.base_wavelength_m;
  for (int o = 0; o < params.octaves; ++o) {
    const std::uint64_t octave_seed = hashMix(seed, static_cast<std::uint64_t>(o));
    sum += amplitude * gradientNoise2d(x_m * frequency, y_m * frequency, octave_seed);
    norm += amplitude;
    amplitude *= params.gain;
    frequency *= params.lacunarity;
  }
  return norm > 0.0 ? sum / norm : 0.0;
}

}  // namespace ta::sim
