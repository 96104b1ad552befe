// The azimuth seam (+-pi): where a scan is cut open, and for a 360 deg scan,
// which has nowhere to cut, how the triangles across it are made.

#include "triangulate_seam.hpp"

#include <algorithm>
#include <cmath>
#include <cstddef>
#include <cstdint>
#include <limits>
#include <vector>

namespace ta::meshing::detail {
namespace {

constexpr double kFullCircleGapRad = 30.0 * kPi / 180.0;
// Azimuth bins for the largest-gap search; with a min and max per bin the
// search is exact, the bins only make it linear time.
constexpr int kGapBins = 720;

// Width of the azimuth band copied across the seam of a 360 deg scan. A
// triangle near the seam is kept only if its circumdisk lies inside the
// copied range, so triangles with circumradius below half of this always
// survive; larger ones there (sky, big shadows) are ones the shadow filter
// removes anyway.
constexpr double kSeamBandRad = 10.0 * kPi / 180.0;
// Slack on the circumdisk test, far above its rounding error.
constexpr double kSeamDiskSlackRad = 1e-6;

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

// std::round for |v| < 2^62, inline (the libm call costs several times
// this): the truncation and the fraction are exact, and the sign is v's, as
// round's is (-0.3 gives -0).
inline double roundHalfAway(double v) {
  const double t = static_cast<double>(static_cast<std::int64_t>(v));
  const double frac = v - t;
  const double r = frac >= 0.5 ? t + 1 : frac <= -0.5 ? t - 1 : t;
  return std::copysign(r, v);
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

SeamWindow seamWindow(bool full_circle) {
  SeamWindow w;
  w.full_circle = full_circle;
  const double period = std::round(2 * kPi / kAzimuthQuantum) * kAzimuthQuantum;
  w.half = 0.5 * period;
  w.seam_lo = -w.half + kSeamBandRad;
  w.seam_hi = w.half - kSeamBandRad;
  w.disk_lo = -w.half - kSeamBandRad + kSeamDiskSlackRad;
  w.disk_hi = w.half + kSeamBandRad - kSeamDiskSlackRad;
  return w;
}

SiteSet makeSites(const AngularPoints& pts, const SeamWindow& w) {
  const std::size_t n = pts.size();
  const double period = 2 * w.half;
  SiteSet out;
  out.n = n;
  std::vector<Point2>& sites = out.sites;
  std::vector<std::uint32_t>& copy_of = out.copy_of;
  sites.reserve(w.full_circle ? n + n / 8 + 16 : n);
  for (std::size_t k = 0; k < n; ++k) {
    double az = roundHalfAway(pts.azimuth_rad[k] / kAzimuthQuantum) * kAzimuthQuantum;
    if (az >= w.half) az -= period;  // exact on the grid
    if (az < -w.half) az += period;
    sites.emplace_back(az, pts.elevation_rad[k]);
  }
  if (w.full_circle) {
    // Copy the points near the seam to the far side, so the triangles that
    // cross +-pi are built like any other.
    for (std::size_t k = 0; k < n; ++k) {
      const double az = sites[k].x(), el = sites[k].y();
      if (az < -w.half + kSeamBandRad) {
        sites.emplace_back(az + period, el);
        copy_of.push_back(static_cast<std::uint32_t>(k));
      }
      if (az >= w.half - kSeamBandRad) {
        sites.emplace_back(az - period, el);
        copy_of.push_back(static_cast<std::uint32_t>(k));
      }
    }
  }
  return out;
}

}  // namespace ta::meshing::detail
