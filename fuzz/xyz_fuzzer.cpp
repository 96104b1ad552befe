// readXyz on any text: never crashes; a cloud it reads survives writeXyz
// unchanged.

#include <cmath>
#include <cstddef>
#include <cstdint>

#include "fuzz_check.hpp"
#include "ta/formats/xyz.hpp"

namespace {

bool sameValue(float a, float b) {
  return (std::isnan(a) && std::isnan(b)) || a == b;
}

}  // namespace

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ta::formats;
  const auto cloud = readXyz(ta::fuzz::bytesOf(data, size));
  if (!cloud.ok()) {
    TA_FUZZ_CHECK_NAMED(cloud);
    return 0;
  }
  TA_FUZZ_CHECK(!cloud->hasIntensity() || cloud->intensity.size() == cloud->size());
  const auto again = readXyz(writeXyz(*cloud));
  TA_FUZZ_CHECK(again.ok());
  TA_FUZZ_CHECK(again->size() == cloud->size());
  TA_FUZZ_CHECK(again->hasIntensity() == cloud->hasIntensity());
  for (std::size_t i = 0; i < cloud->size(); ++i) {
    for (int k = 0; k < 3; ++k)
      TA_FUZZ_CHECK(sameValue(again->points_s[i][k], cloud->points_s[i][k]));
    if (cloud->hasIntensity()) TA_FUZZ_CHECK(sameValue(again->intensity[i], cloud->intensity[i]));
  }
  return 0;
}
