// readPcd on any bytes: never crashes, never allocates past what the input
// can hold (WIDTH x HEIGHT and LZF's sizes are checked against the bytes
// first), never reads outside an LZF stream; a cloud it reads has one
// intensity per point or none, and a VIEWPOINT every later stage accepts.

#include <cstddef>
#include <cstdint>

#include "fuzz_check.hpp"
#include "ta/core/bounds.hpp"
#include "ta/formats/pcd.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const auto read = ta::formats::readPcd(ta::fuzz::bytesOf(data, size));
  if (!read.ok()) {
    TA_FUZZ_CHECK_NAMED(read);
    return 0;
  }
  TA_FUZZ_CHECK(!read->cloud.hasIntensity() || read->cloud.intensity.size() == read->cloud.size());
  TA_FUZZ_CHECK(ta::checkStoredPose(read->viewpoint, "viewpoint").ok());
  return 0;
}
