#pragma once
// The round-trip promise of the point-file fuzzers: a cloud read, written and
// read again is the same cloud, value for value (NaN equal to NaN).

#include <cmath>
#include <cstddef>

#include "fuzz_check.hpp"
#include "ta/core/scan.hpp"

namespace ta::fuzz {

inline bool sameValue(float a, float b) {
  return (std::isnan(a) && std::isnan(b)) || a == b;
}

// A finding unless `again` (the cloud read back) holds `cloud`'s points and
// intensities.
inline void checkSameCloud(const PointCloud& again, const PointCloud& cloud) {
  TA_FUZZ_CHECK(again.size() == cloud.size());
  TA_FUZZ_CHECK(again.hasIntensity() == cloud.hasIntensity());
  for (std::size_t i = 0; i < cloud.size(); ++i) {
    for (int k = 0; k < 3; ++k)
      TA_FUZZ_CHECK(sameValue(again.points_s[i][k], cloud.points_s[i][k]));
    if (cloud.hasIntensity()) TA_FUZZ_CHECK(sameValue(again.intensity[i], cloud.intensity[i]));
  }
}

}  // namespace ta::fuzz
