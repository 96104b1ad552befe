// parseSidecar on any bytes: never crashes, never throws (nlohmann-json stays
// inside formats); a sidecar it accepts is written and read back the same.

#include <cstddef>
#include <cstdint>

#include "fuzz_check.hpp"
#include "ta/core/pose.hpp"
#include "ta/formats/sidecar.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ta::formats;
  const auto meta = parseSidecar(ta::fuzz::bytesOf(data, size));
  if (!meta.ok()) {
    TA_FUZZ_CHECK_NAMED(meta);
    return 0;
  }
  TA_FUZZ_CHECK(ta::validatePose(meta->T_WS).ok());
  TA_FUZZ_CHECK(ta::validateSensorInfo(meta->sensor).ok());
  const std::string text = writeSidecar(*meta);
  const auto again = parseSidecar(text);
  TA_FUZZ_CHECK(again.ok());
  TA_FUZZ_CHECK(again->scan_id == meta->scan_id);
  TA_FUZZ_CHECK(again->rover_id == meta->rover_id);
  TA_FUZZ_CHECK(again->captured_at_ms == meta->captured_at_ms);
  TA_FUZZ_CHECK(again->sensor.model == meta->sensor.model);
  TA_FUZZ_CHECK(again->truth.has_value() == meta->truth.has_value());
  // Written once more, the text is a fixed point: nothing drifts per round.
  TA_FUZZ_CHECK(writeSidecar(*again) == text);
  return 0;
}
