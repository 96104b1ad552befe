#pragma once
// SHA-256 through OpenSSL's EVP interface (no crypto of our own): blob
// checksums, raw-scan payload hashes and API token hashes. Private to storage.
//
// OpenSSL failing to compute a SHA-256 (no default provider, no memory for a
// digest context) means a broken installation, not bad input: it aborts with
// a message rather than returning a digest that is not one.

#include <array>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

// OpenSSL's context type, declared here so its header stays in hash.cpp.
struct evp_md_ctx_st;

namespace ta::storage {

using Sha256Digest = std::array<std::uint8_t, 32>;

// The SHA-256 of `bytes` (FIPS 180-4), in one call.
Sha256Digest sha256(std::string_view bytes);

// The SHA-256 of several fields together (a row's small blobs), each framed
// so that no two lists of fields hash alike: a missing field (NULL) is the
// byte 0; any other the byte 1, its length as 8 bytes little-endian, then its
// bytes. SQL's ta_sha256_fields(a, b, ...) is this (schema/0008).
Sha256Digest fieldsSha256(const std::vector<std::optional<std::string_view>>& fields);

// The digest's bytes, for binding to and comparing with a BLOB column.
inline std::string_view digestView(const Sha256Digest& d) {
  return {reinterpret_cast<const char*>(d.data()), d.size()};
}

// 64 lower-case hex digits, most significant byte first (as sha256sum prints).
std::string toHex(const Sha256Digest& digest);

// The same digest fed piecewise: update() any number of times, then finish(),
// which returns the digest of everything fed since construction (or the last
// finish()) and starts over empty, so one object can hash many messages.
class Sha256 {
 public:
  Sha256();
  ~Sha256();
  Sha256(const Sha256&) = delete;
  Sha256& operator=(const Sha256&) = delete;
  Sha256(Sha256&& other) noexcept;
  Sha256& operator=(Sha256&& other) noexcept;

  void update(std::string_view bytes);
  Sha256Digest finish();

 private:
  evp_md_ctx_st* ctx_;
};

}  // namespace ta::storage
