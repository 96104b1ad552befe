// The azimuth seam (+-pi): where a scan is cut open, and for a 360 deg scan,
// which has nowhere to cut, how the triangles across it are made.

#include <algorithm>
#include <cstdint>
#include <limits>
#include <vector>

#include "triangulate_steps.hpp"

namespace ta::detail {
namespace {

constexpr double kFullCircleGapRad = 30.0 * kPi / 180.0;
// Azimuth bins for the largest-gap search; with a min and max per bin the
// search is exact, the bins only make it linear time.
constexpr int kGapBins = 720;

// The largest azimuth gap of a scan.
struct Gap {
  double width_rad = 0;
  double center_rad = 0;  // azimuth of the gap's middle
  bool straddles_seam = true;
};

Gap largestAzimuthGap(const std::vector<double>& azimuth_rad) {
  constexpr double kInf = std::numeric_limits<double>::infinity();
  std::vector<double> lo(kGapBins, kInf), hi(kGapBins, -kInf);
  for (const double a : azimuth_rad) {
    const int b = std::clamp(static_cast<int>((a + kPi) * (kGapBins / (2 * kPi))), 0, kGapBins - 1);
    lo[b] = std::min(lo[b], a);
    hi[b] = std::max(hi[b], a);
  }
  Gap best;
  int first = -1, prev = -1;
  for (int b = 0; b < kGapBins; ++b) {
    if (lo[b] == kInf) continue;
    if (first < 0) first = b;
    if (prev >= 0 && lo[b] - hi[prev] > best.width_rad) {
      best = {lo[b] - hi[prev], 0.5 * (lo[b] + hi[prev]), false};
    }
    prev = b;
  }
  if (first >= 0) {
    const double wrap = lo[first] + 2 * kPi - hi[prev];
    if (wrap >= best.width_rad) best = {wrap, 0, true};
  }
  return best;
}

}  // namespace

bool placeSeam(std::vector<double>& azimuth_rad) {
  const Gap gap = largestAzimuthGap(azimuth_rad);
  const bool full_circle = gap.width_rad < kFullCircleGapRad;
  if (!full_circle && !gap.straddles_seam) {
    // Put the largest gap on the seam, so a scan that looks backwards (its
    // azimuths straddling +-pi) is not cut in two. A full circle has its
    // seam handled wherever it lies.
    const double shift = gap.center_rad - kPi;
    for (double& a : azimuth_rad) {
      a -= shift;
      if (a >= kPi) a -= 2 * kPi;
      if (a < -kPi) a += 2 * kPi;
    }
  } else {
    for (double& a : azimuth_rad) {
      if (a >= kPi) a -= 2 * kPi;  // atan2 gives +pi; the seam convention is [-pi, pi)
    }
  }
  return full_circle;
}

}  // namespace ta::detail
