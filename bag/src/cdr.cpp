#include "cdr.hpp"

#include <cstdio>

namespace ta::bag {

Result<CdrReader> CdrReader::open(std::string_view bytes, std::string message) {
  if (bytes.size() < 4) {
    return Error::invalid(message, "CDR: " + std::to_string(bytes.size()) +
                                       " bytes, shorter than the 4-byte encapsulation header");
  }
  const auto b0 = static_cast<unsigned char>(bytes[0]);
  const auto b1 = static_cast<unsigned char>(bytes[1]);
  if (b0 != 0 || b1 > 1) {
    return Error::unsupported(
        message, "CDR: encapsulation kind 0x" + [&] {
          char buf[8];
          std::snprintf(buf, sizeof buf, "%02x%02x", b0, b1);
          return std::string(buf);
        }() + " (only plain CDR, 0x0000 or 0x0001, as ROS 2 writes it)");
  }
  return CdrReader(bytes.substr(4), b1 == 1, std::move(message));
}

Error CdrReader::invalid(const std::string& field, const std::string& detail) const {
  return Error::invalid(message_ + "." + field, detail);
}

Status CdrReader::need(const char* field, std::size_t align, std::size_t n) {
  const std::size_t aligned = (pos_ + align - 1) / align * align;
  if (aligned > body_.size() || body_.size() - aligned < n) {
    return invalid(field, "needs " + std::to_string(n) + " bytes at CDR offset " +
                              std::to_string(aligned + 4) + ", the message has " +
                              std::to_string(body_.size() + 4));
  }
  pos_ = aligned;
  return {};
}

template <typename T>
Result<T> CdrReader::scalar(const char* field) {
  TA_RETURN_IF_ERROR(need(field, sizeof(T), sizeof(T)));
  const T v = loadScalar<T>(body_.data() + pos_, little_);
  pos_ += sizeof(T);
  return v;
}

Result<std::uint8_t> CdrReader::u8(const char* field) {
  return scalar<std::uint8_t>(field);
}
Result<std::uint32_t> CdrReader::u32(const char* field) {
  return scalar<std::uint32_t>(field);
}
Result<std::int32_t> CdrReader::i32(const char* field) {
  return scalar<std::int32_t>(field);
}
Result<double> CdrReader::f64(const char* field) {
  return scalar<double>(field);
}

Result<std::string> CdrReader::string(const char* field) {
  TA_ASSIGN_OR_RETURN(const std::uint32_t n, u32(field));
  if (n == 0) return invalid(field, "string length 0 (it counts its NUL)");
  TA_RETURN_IF_ERROR(need(field, 1, n));
  if (body_[pos_ + n - 1] != '\0') return invalid(field, "string does not end in NUL");
  std::string s(body_.substr(pos_, n - 1));
  pos_ += n;
  return s;
}

Result<std::uint32_t> CdrReader::sequenceLength(const char* field, std::size_t min_element_bytes) {
  TA_ASSIGN_OR_RETURN(const std::uint32_t n, u32(field));
  if (min_element_bytes > 0 && n > remaining() / min_element_bytes) {
    return invalid(field, "sequence of " + std::to_string(n) + " elements, only " +
                              std::to_string(remaining()) + " bytes left");
  }
  return n;
}

Result<std::string_view> CdrReader::bytes(const char* field, std::size_t n) {
  TA_RETURN_IF_ERROR(need(field, 1, n));
  const std::string_view v = body_.substr(pos_, n);
  pos_ += n;
  return v;
}

}  // namespace ta::bag
