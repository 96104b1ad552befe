#pragma once
// A bounds-checked reader of XCDR1 plain CDR (the encoding of ROS 2's
// messages): alignment counted from the end of the 4-byte encapsulation
// header, either byte order. Each read names its field in the error.

#include <bit>
#include <cstdint>
#include <cstring>
#include <string>
#include <string_view>
#include <utility>

#include "ta/core/result.hpp"

namespace ta::bag {

class CdrReader {
 public:
  // Reads the encapsulation header; `message` prefixes every field path
  // ("PointCloud2"). Errors: shorter than the header, a kind other than
  // plain CDR (0x0000 big-endian, 0x0001 little-endian).
  static Result<CdrReader> open(std::string_view bytes, std::string message);

  bool littleEndian() const { return little_; }
  std::size_t remaining() const { return body_.size() - pos_; }
  std::size_t position() const { return pos_; }

  Result<std::uint8_t> u8(const char* field);
  Result<std::uint32_t> u32(const char* field);
  Result<std::int32_t> i32(const char* field);
  Result<double> f64(const char* field);
  // A string: uint32 length counting its NUL, the bytes, the NUL.
  Result<std::string> string(const char* field);
  // A sequence's uint32 length, checked against the bytes left at
  // `min_element_bytes` each (so a huge count cannot allocate).
  Result<std::uint32_t> sequenceLength(const char* field, std::size_t min_element_bytes);
  // `n` raw bytes (a uint8[] payload), as a view into the message.
  Result<std::string_view> bytes(const char* field, std::size_t n);

  Error invalid(const std::string& field, const std::string& detail) const;

 private:
  CdrReader(std::string_view body, bool little, std::string message)
      : body_(body), little_(little), message_(std::move(message)) {}
  Status need(const char* field, std::size_t align, std::size_t n);
  template <typename T>
  Result<T> scalar(const char* field);

  std::string_view body_;  // after the encapsulation header
  std::size_t pos_ = 0;
  bool little_ = true;
  std::string message_;
};

// A scalar of sizeof(T) bytes at `p` in the given byte order.
template <typename T>
T loadScalar(const char* p, bool little) {
  unsigned char b[sizeof(T)];
  std::memcpy(b, p, sizeof(T));
  if (little != (std::endian::native == std::endian::little)) {
    for (std::size_t i = 0; i < sizeof(T) / 2; ++i) std::swap(b[i], b[sizeof(T) - 1 - i]);
  }
  T v;
  std::memcpy(&v, b, sizeof(T));
  return v;
}

}  // namespace ta::bag
