#include "hash.hpp"

#include <openssl/err.h>
#include <openssl/evp.h>

#include <cassert>
#include <cstdio>
#include <cstdlib>
#include <utility>

namespace ta::storage {
namespace {

[[noreturn]] void opensslFailed(const char* what) {
  std::fprintf(stderr, "terrain-atlas: OpenSSL %s failed (error %lu); SHA-256 is unavailable\n",
               what, ERR_get_error());
  std::abort();
}

// Fetched once: OpenSSL 3's implicit fetch in EVP_sha256() would look the
// algorithm up again on every init. Never freed, so no static destructor
// races OpenSSL's own exit-time cleanup.
const EVP_MD* sha256Md() {
  static const EVP_MD* const md = [] {
    EVP_MD* fetched = EVP_MD_fetch(nullptr, "SHA256", nullptr);
    if (fetched == nullptr) opensslFailed("EVP_MD_fetch(SHA256)");
    return fetched;
  }();
  return md;
}

void init(EVP_MD_CTX* ctx) {
  if (EVP_DigestInit_ex(ctx, sha256Md(), nullptr) != 1) opensslFailed("EVP_DigestInit_ex");
}

}  // namespace

Sha256::Sha256() : ctx_(EVP_MD_CTX_new()) {
  if (ctx_ == nullptr) opensslFailed("EVP_MD_CTX_new");
  init(ctx_);
}

Sha256::~Sha256() {
  EVP_MD_CTX_free(ctx_);
}

Sha256::Sha256(Sha256&& other) noexcept : ctx_(std::exchange(other.ctx_, nullptr)) {}

Sha256& Sha256::operator=(Sha256&& other) noexcept {
  std::swap(ctx_, other.ctx_);
  return *this;
}

void Sha256::update(std::string_view bytes) {
  assert(ctx_ != nullptr && "update() of a moved-from Sha256");
  if (bytes.empty()) return;
  if (EVP_DigestUpdate(ctx_, bytes.data(), bytes.size()) != 1) opensslFailed("EVP_DigestUpdate");
}

Sha256Digest Sha256::finish() {
  assert(ctx_ != nullptr && "finish() of a moved-from Sha256");
  Sha256Digest digest{};
  unsigned int length = 0;
  if (EVP_DigestFinal_ex(ctx_, digest.data(), &length) != 1 || length != digest.size()) {
    opensslFailed("EVP_DigestFinal_ex");
  }
  init(ctx_);
  return digest;
}

Sha256Digest fieldsSha256(const std::vector<std::optional<std::string_view>>& fields) {
  Sha256 h;
  for (const auto& field : fields) {
    if (!field) {
      h.update(std::string_view("\0", 1));
      continue;
    }
    char frame[9] = {1};
    std::uint64_t n = field->size();
    for (int i = 1; i < 9; ++i, n >>= 8) frame[i] = static_cast<char>(n & 0xff);
    h.update(std::string_view(frame, sizeof frame));
    h.update(*field);
  }
  return h.finish();
}

Sha256Digest sha256(std::string_view bytes) {
  Sha256Digest digest{};
  unsigned int length = 0;
  // EVP_Digest is the one-shot form: its own context, no state to reset.
  if (EVP_Digest(bytes.data(), bytes.size(), digest.data(), &length, sha256Md(), nullptr) != 1 ||
      length != digest.size()) {
    opensslFailed("EVP_Digest");
  }
  return digest;
}

std::string toHex(const Sha256Digest& digest) {
  static constexpr char kDigits[] = "0123456789abcdef";
  std::string hex;
  hex.reserve(2 * digest.size());
  for (const std::uint8_t byte : digest) {
    hex.push_back(kDigits[byte >> 4]);
    hex.push_back(kDigits[byte & 0x0f]);
  }
  return hex;
}

}  // namespace ta::storage
