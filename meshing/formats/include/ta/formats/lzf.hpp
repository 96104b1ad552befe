#pragma once
// LZF (Marc Lehmann's liblzf format), the compression of PCD's
// binary_compressed data: decompression only, every read and write checked
// against its buffer.

#include <cstddef>
#include <string>
#include <string_view>

#include "ta/core/result.hpp"

namespace ta::formats {

// Decompresses `compressed` into exactly `expected_size` bytes. The stream is
// a sequence of literal runs (a control byte 0-31, then that many plus one
// bytes) and back references (a control byte with a length in its top three
// bits, 7 meaning "plus the next byte", and a 13-bit distance back into the
// output). Errors (kInvalid, `where` + ": byte N", N counted from
// `first_byte`, the stream's offset in its file):
// a run or reference past the end of the input, a reference before the
// start of the output, output longer or shorter than `expected_size`.
Result<std::string> decompressLzf(std::string_view compressed, std::size_t expected_size,
                                  std::string_view where, std::size_t first_byte = 0);

}  // namespace ta::formats
