// readCsaPose on any text: never crashes; a pose it reads is one that every
// later stage accepts (finite, within the site's bounds, a unit quaternion).

#include <cstddef>
#include <cstdint>

#include "fuzz_check.hpp"
#include "ta/core/pose.hpp"
#include "ta/formats/xyz.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto pose = ta::formats::readCsaPose(ta::fuzz::bytesOf(data, size));
  if (!pose.ok()) {
    TA_FUZZ_CHECK_NAMED(pose);
    return 0;
  }
  TA_FUZZ_CHECK(ta::validatePose(*pose).ok());
  return 0;
}
