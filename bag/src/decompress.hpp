#pragma once
// zstd and LZ4 frames into memory, bounded: MCAP chunks say their size,
// rosbag2's compressed messages and files may not.

#include <cstddef>
#include <string>
#include <string_view>

#include "ta/core/result.hpp"

namespace ta::bag {

// A zstd frame (or frames) decompressed. With `expected` (a chunk's
// uncompressed_size) the output must be exactly that long; without, at most
// `max_bytes`. Errors (kCorrupt, under `where`): not zstd, truncated, longer
// or shorter than said.
Result<std::string> zstdDecompress(std::string_view in, std::size_t max_bytes,
                                   const std::string& where, bool exact = false);

// An LZ4 frame (not a raw block: MCAP's "lz4") decompressed to exactly
// `expected` bytes. Errors as zstdDecompress.
Result<std::string> lz4Decompress(std::string_view in, std::size_t expected,
                                  const std::string& where);

// True when `bytes` starts with the zstd frame magic (28 b5 2f fd).
bool isZstd(std::string_view bytes);

}  // namespace ta::bag
