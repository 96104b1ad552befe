// readLas on any bytes: never crashes, never allocates past what the input
// can hold (the point count times the record length is checked against the
// file first); every LAZ file is refused as unsupported; a cloud it reads
// has one intensity per point.

#include <Eigen/Geometry>
#include <cstddef>
#include <cstdint>

#include "fuzz_check.hpp"
#include "ta/formats/las.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  const std::string_view bytes = ta::fuzz::bytesOf(data, size);
  // A fixed pose, so that the inverse transform runs on every point.
  ta::Pose T_WS;
  T_WS.translation_m = {500000.0, 4000000.0, 120.0};
  T_WS.rotation = Eigen::Quaterniond(Eigen::AngleAxisd(0.3, Eigen::Vector3d::UnitZ()));
  const auto read = ta::formats::readLas(bytes, T_WS);
  if (!read.ok()) {
    TA_FUZZ_CHECK_NAMED(read);
    return 0;
  }
  TA_FUZZ_CHECK(!ta::formats::isLaz(bytes));
  TA_FUZZ_CHECK(read->intensity.size() == read->size());
  return 0;
}
