// readMcap on any bytes, every topic wanted: never crashes, never allocates
// past a chunk's 1 GiB bound or reads outside the input or a decompressed
// chunk; an error names the file and a byte offset; every message handed
// over lies inside what was read and goes through the PointCloud2 decoder
// when its schema says so.

#include <cstddef>
#include <cstdint>

#include "fuzz_check.hpp"
#include "ta/bag/mcap.hpp"
#include "ta/bag/messages.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::size_t messages = 0;
  const auto st = ta::bag::readMcap(
      ta::fuzz::bytesOf(data, size), "fuzz.mcap", [](std::string_view) { return true; },
      [&](const ta::bag::BagMessage& m) -> ta::Status {
        ++messages;
        TA_FUZZ_CHECK(!m.where.empty());
        if (m.type == ta::bag::kPointCloud2Type) (void)ta::bag::decodePointCloud2(m.data);
        return {};
      });
  if (!st.ok()) {
    TA_FUZZ_CHECK_NAMED(st);
    TA_FUZZ_CHECK(st.error().where.rfind("fuzz.mcap: byte ", 0) == 0);
  }
  return 0;
}
