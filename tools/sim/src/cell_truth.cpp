// The per-cell truth rule (cell_truth.hpp).
#include "ta/sim/cell_truth.hpp"

#include <cmath>
#include <numbers>

namespace ta::sim {

double meanGeneratingSlopeDeg(const Site& site, double x0_m, double y0_m, double cell_m) {
  constexpr double kDiffM = 0.01;
  double sum_deg = 0;
  for (int j = 0; j < kTruthSamples; ++j)
    for (int i = 0; i < kTruthSamples; ++i) {
      const double x = x0_m + (i + 0.5) * cell_m / kTruthSamples;
      const double y = y0_m + (j + 0.5) * cell_m / kTruthSamples;
      const double gx =
          (site.smoothGroundAt(x + kDiffM, y) - site.smoothGroundAt(x - kDiffM, y)) / (2 * kDiffM);
      const double gy =
          (site.smoothGroundAt(x, y + kDiffM) - site.smoothGroundAt(x, y - kDiffM)) / (2 * kDiffM);
      sum_deg += std::atan(std::hypot(gx, gy)) * 180 / std::numbers::pi;
    }
  return sum_deg / (kTruthSamples * kTruthSamples);
}

TerrainClass cellTruth(const Site& site, double x0_m, double y0_m, double cell_m) {
  for (const Rock& rock : site.rocks()) {
    if (2 * rock.semi_major_m < kTruthRockM) continue;
    if (rock.x_m >= x0_m && rock.x_m < x0_m + cell_m && rock.y_m >= y0_m &&
        rock.y_m < y0_m + cell_m)
      return TerrainClass::kObstacles;
  }
  if (meanGeneratingSlopeDeg(site, x0_m, y0_m, cell_m) >= kTruthHillDeg) return TerrainClass::kHill;
  return TerrainClass::kFlat;
}

}  // namespace ta::sim
