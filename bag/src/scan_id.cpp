#include "ta/bag/scan_id.hpp"

#include <openssl/evp.h>

#include <cassert>

namespace ta::bag {

ScanId uuidV5(const ScanId& ns, const std::string& name) {
  unsigned char digest[EVP_MAX_MD_SIZE];
  unsigned int length = 0;
  EVP_MD_CTX* ctx = EVP_MD_CTX_new();
  const bool ok = ctx && EVP_DigestInit_ex(ctx, EVP_sha1(), nullptr) == 1 &&
                  EVP_DigestUpdate(ctx, ns.bytes().data(), ns.bytes().size()) == 1 &&
                  EVP_DigestUpdate(ctx, name.data(), name.size()) == 1 &&
                  EVP_DigestFinal_ex(ctx, digest, &length) == 1;
  EVP_MD_CTX_free(ctx);
  // SHA-1 in the default provider cannot fail short of no memory.
  assert(ok && length == 20);
  (void)ok;
  std::array<std::uint8_t, 16> b{};
  for (std::size_t i = 0; i < 16; ++i) b[i] = digest[i];
  b[6] = static_cast<std::uint8_t>((b[6] & 0x0f) | 0x50);
  b[8] = static_cast<std::uint8_t>((b[8] & 0x3f) | 0x80);
  return ScanId(b);
}

ScanId bagScanId(const std::string& bag_name, const std::string& topic, Stamp stamp) {
  static const ScanId ns = *ScanId::parse(kBagScanIdNamespace);
  return uuidV5(ns, bag_name + "\n" + topic + "\n" + std::to_string(stamp.ns));
}

}  // namespace ta::bag
