#pragma once
// API bearer tokens as text: making one, the digest the atlas keys it on,
// and comparing digests. The atlas stores only a token's SHA-256
// (Atlas::addToken, findToken); the token text exists once, when
// `atlas token create` prints it.
//
// A token is kTokenPrefix followed by 43 characters of unpadded base64url
// (RFC 4648 section 5) encoding 32 bytes (256 bits) from OpenSSL's CSPRNG.
// The prefix makes a leaked token recognisable to people, grep and secret
// scanners; the alphabet is an RFC 6750 b64token, so the token goes into
// "Authorization: Bearer" as it is.

#include <cstddef>
#include <string>
#include <string_view>

#include "ta/core/result.hpp"
#include "ta/storage/records.hpp"

namespace ta::storage {

inline constexpr std::string_view kTokenPrefix = "ta_";
inline constexpr std::size_t kTokenLength = 3 + 43;  // prefix + base64url of 32 bytes

// A new random token (kTokenLength characters, see above). Errors:
// kInternal ("token") when OpenSSL's generator cannot produce random bytes
// (it could not seed itself); never a weaker token.
Result<std::string> generateToken();

// The SHA-256 of a token's text exactly as sent, the key of
// Atlas::addToken and Atlas::findToken. A digest is stored instead of the
// token so that a copy of the atlas file grants nothing; no salt or slow
// hash is needed because a token is 256 random bits, not a password.
Sha256Digest tokenDigest(std::string_view token);

// Whether `text` has the shape generateToken makes (prefix, length,
// alphabet). Only a cheap pre-check: a token of the right shape may still
// be unknown or revoked.
bool looksLikeToken(std::string_view text);

// Whether `text` holds a token of exactly that shape anywhere: kTokenPrefix
// at the start or after a character that is not a letter or digit, then 43
// base64url characters, then the end or a character outside base64url. The
// api refuses a request target that does (a token in a URL is a leak).
bool containsToken(std::string_view text);

// `text` with every token, whole or cut short, replaced by "ta_<redacted>":
// kTokenPrefix at the start or after a character that is not a letter or
// digit, followed by 16 or more base64url characters. Looser than
// containsToken because log lines are truncated and may hold part of one; a
// rover id such as "ta_rover-with-a-long-name" is redacted too, which only
// costs a log line its detail.
std::string redactTokens(std::string_view text);

// a == b in a time that does not depend on the bytes or on where they first
// differ (OpenSSL's CRYPTO_memcmp), so comparing a presented token's digest
// with a stored one leaks nothing through timing.
bool digestsEqual(const Sha256Digest& a, const Sha256Digest& b);

// A token name `atlas token create` accepts: ID or ID@LABEL, at most 64
// characters, where ID and LABEL are non-empty runs of A-Z a-z 0-9 . _ -
// (ID is the sidecar's rule for rover ids). A rover token pushes for the
// rover whose id is ID, so "rover-1" and "rover-1@2027-03" both push for
// rover-1: names are unique and stay taken after a revocation, and the
// label is how a rover gets a new token (or two at once, while one
// replaces the other).
bool validTokenName(std::string_view name);

// The ID part of a token name (all of it when it has no "@LABEL"): for a
// rover token, the rover id it may push scans for.
std::string_view tokenRoverId(std::string_view name);

}  // namespace ta::storage
