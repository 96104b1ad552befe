// readPly on any bytes: never crashes, never allocates past what the input
// can hold; a cloud it reads survives writePly in every encoding unchanged.

#include <cstddef>
#include <cstdint>

#include "fuzz_check.hpp"
#include "same_cloud.hpp"
#include "ta/formats/ply.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ta::formats;
  const auto cloud = readPly(ta::fuzz::bytesOf(data, size));
  if (!cloud.ok()) {
    TA_FUZZ_CHECK_NAMED(cloud);
    return 0;
  }
  TA_FUZZ_CHECK(!cloud->hasIntensity() || cloud->intensity.size() == cloud->size());
  for (const auto encoding :
       {PlyEncoding::kAscii, PlyEncoding::kBinaryLittleEndian, PlyEncoding::kBinaryBigEndian}) {
    const auto again = readPly(writePly(*cloud, encoding));
    TA_FUZZ_CHECK(again.ok());
    ta::fuzz::checkSameCloud(*again, *cloud);
  }
  return 0;
}
