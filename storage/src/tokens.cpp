#include "ta/storage/tokens.hpp"

#include <openssl/crypto.h>
#include <openssl/err.h>
#include <openssl/rand.h>

#include <array>
#include <cstdint>

#include "hash.hpp"

namespace ta::storage {
namespace {

constexpr char kBase64Url[] = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789-_";

bool isBase64Url(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9') || c == '-' ||
         c == '_';
}

// Unpadded base64url: 32 bytes become 43 characters (the last one carries 4 bits).
std::string base64Url(const std::uint8_t* bytes, std::size_t n) {
  std::string out;
  out.reserve((n * 4 + 2) / 3);
  std::size_t i = 0;
  for (; i + 3 <= n; i += 3) {
    const std::uint32_t v =
        (std::uint32_t{bytes[i]} << 16) | (std::uint32_t{bytes[i + 1]} << 8) | bytes[i + 2];
    out.push_back(kBase64Url[(v >> 18) & 63]);
    out.push_back(kBase64Url[(v >> 12) & 63]);
    out.push_back(kBase64Url[(v >> 6) & 63]);
    out.push_back(kBase64Url[v & 63]);
  }
  if (n - i == 1) {
    const std::uint32_t v = std::uint32_t{bytes[i]} << 16;
    out.push_back(kBase64Url[(v >> 18) & 63]);
    out.push_back(kBase64Url[(v >> 12) & 63]);
  } else if (n - i == 2) {
    const std::uint32_t v = (std::uint32_t{bytes[i]} << 16) | (std::uint32_t{bytes[i + 1]} << 8);
    out.push_back(kBase64Url[(v >> 18) & 63]);
    out.push_back(kBase64Url[(v >> 12) & 63]);
    out.push_back(kBase64Url[(v >> 6) & 63]);
  }
  return out;
}

bool isAlnum(char c) {
  return (c >= 'A' && c <= 'Z') || (c >= 'a' && c <= 'z') || (c >= '0' && c <= '9');
}

// Calls found(begin, end) for each kTokenPrefix at a word start followed by
// at least `min_run` base64url characters; [begin, end) spans prefix and run.
template <typename Found>
void scanTokens(std::string_view text, std::size_t min_run, Found found) {
  std::size_t pos = 0;
  while ((pos = text.find(kTokenPrefix, pos)) != std::string_view::npos) {
    if (pos > 0 && isAlnum(text[pos - 1])) {
      pos += 1;
      continue;
    }
    std::size_t end = pos + kTokenPrefix.size();
    while (end < text.size() && isBase64Url(text[end])) ++end;
    if (end - pos - kTokenPrefix.size() >= min_run) {
      if (!found(pos, end)) return;
      pos = end;
    } else {
      pos += 1;
    }
  }
}

}  // namespace

Result<std::string> generateToken() {
  std::array<std::uint8_t, 32> secret{};
  // RAND_priv_bytes: OpenSSL's generator instance kept for secrets, apart
  // from the one whose output may be seen (nonces, IVs).
  if (RAND_priv_bytes(secret.data(), static_cast<int>(secret.size())) != 1) {
    return Error::internal("token", "OpenSSL could not produce random bytes (error " +
                                        std::to_string(ERR_get_error()) + ")");
  }
  std::string token(kTokenPrefix);
  token += base64Url(secret.data(), secret.size());
  OPENSSL_cleanse(secret.data(), secret.size());
  return token;
}

Sha256Digest tokenDigest(std::string_view token) {
  return sha256(token);
}

bool looksLikeToken(std::string_view text) {
  if (text.size() != kTokenLength || text.substr(0, kTokenPrefix.size()) != kTokenPrefix)
    return false;
  for (const char c : text.substr(kTokenPrefix.size())) {
    if (!isBase64Url(c)) return false;
  }
  return true;
}

bool containsToken(std::string_view text) {
  bool any = false;
  scanTokens(text, kTokenLength - kTokenPrefix.size(), [&](std::size_t begin, std::size_t end) {
    any = end - begin == kTokenLength;
    return !any;
  });
  return any;
}

std::string redactTokens(std::string_view text) {
  std::string out;
  std::size_t copied = 0;
  scanTokens(text, 16, [&](std::size_t begin, std::size_t end) {
    out.append(text.substr(copied, begin - copied));
    out += kTokenPrefix;
    out += "<redacted>";
    copied = end;
    return true;
  });
  out.append(text.substr(copied));
  return out;
}

bool digestsEqual(const Sha256Digest& a, const Sha256Digest& b) {
  return CRYPTO_memcmp(a.data(), b.data(), a.size()) == 0;
}

bool validTokenName(std::string_view name) {
  if (name.empty() || name.size() > 64) return false;
  const auto at = name.find('@');
  const auto part = [](std::string_view text) {
    if (text.empty()) return false;
    for (const char c : text) {
      if (!isAlnum(c) && c != '.' && c != '_' && c != '-') return false;
    }
    return true;
  };
  if (at == std::string_view::npos) return part(name);
  return part(name.substr(0, at)) && part(name.substr(at + 1));
}

std::string_view tokenRoverId(std::string_view name) {
  return name.substr(0, name.find('@'));
}

}  // namespace ta::storage
