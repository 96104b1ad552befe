// LZF decompression, written from the format's description (liblzf's
// lzf_d.c states it in a few lines): no pointer leaves its buffer, whatever
// the input.

#include "ta/formats/lzf.hpp"

#include <cstdint>

namespace ta::formats {

Result<std::string> decompressLzf(std::string_view compressed, std::size_t expected_size,
                                  std::string_view where, std::size_t first_byte) {
  const auto at = [&](std::size_t offset) {
    return std::string(where) + ": byte " + std::to_string(first_byte + offset);
  };
  std::string out(expected_size, '\0');
  const auto* in = reinterpret_cast<const std::uint8_t*>(compressed.data());
  const std::size_t in_size = compressed.size();
  std::size_t ip = 0;
  std::size_t op = 0;
  while (ip < in_size) {
    const std::size_t ctrl_at = ip;
    const unsigned ctrl = in[ip++];
    if (ctrl < 32) {
      const std::size_t run = ctrl + 1;
      if (run > in_size - ip) {
        return Error::invalid(at(ctrl_at), "literal run of " + std::to_string(run) +
                                               " bytes past the end of the compressed data");
      }
      if (run > expected_size - op) {
        return Error::invalid(at(ctrl_at), "decompresses to more than the " +
                                               std::to_string(expected_size) + " bytes declared");
      }
      for (std::size_t k = 0; k < run; ++k) out[op++] = static_cast<char>(in[ip++]);
      continue;
    }
    std::size_t length = ctrl >> 5;
    if (length == 7) {
      if (ip >= in_size)
        return Error::invalid(at(ctrl_at), "back reference cut off by the end of the data");
      length += in[ip++];
    }
    if (ip >= in_size)
      return Error::invalid(at(ctrl_at), "back reference cut off by the end of the data");
    const std::size_t distance = ((static_cast<std::size_t>(ctrl & 0x1f) << 8) | in[ip++]) + 1;
    length += 2;
    if (distance > op) {
      return Error::invalid(at(ctrl_at), "back reference " + std::to_string(distance) +
                                             " bytes back, before the start of the output");
    }
    if (length > expected_size - op) {
      return Error::invalid(at(ctrl_at), "decompresses to more than the " +
                                             std::to_string(expected_size) + " bytes declared");
    }
    // Byte by byte: a reference may overlap the bytes it produces (a run).
    for (std::size_t k = 0; k < length; ++k, ++op) out[op] = out[op - distance];
  }
  if (op != expected_size) {
    return Error::invalid(at(in_size), "decompresses to " + std::to_string(op) +
                                           " bytes, the header declares " +
                                           std::to_string(expected_size));
  }
  return out;
}

}  // namespace ta::formats
