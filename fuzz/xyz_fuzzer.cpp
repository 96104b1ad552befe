// readXyz on any text: never crashes; a cloud it reads survives writeXyz
// unchanged.

#include <cstddef>
#include <cstdint>

#include "fuzz_check.hpp"
#include "same_cloud.hpp"
#include "ta/formats/xyz.hpp"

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
  ta::fuzz::checkSameCloud(*again, *cloud);
  return 0;
}
