#pragma once
// gzip for JSON answers when the client asks (RFC 9110 section 12.5.3,
// Accept-Encoding), done by the transport: the api answers in identity and
// never knows. zlib lives here and in the benchmarks only.
//
// What is compressed: a 2xx answer whose media type is JSON
// (application/json, application/geo+json, application/problem+json),
// kMinGzipBytes or more, when gzip (or x-gzip, or "*") has a q above 0. It
// carries Content-Encoding: gzip, Vary: Accept-Encoding, and its ETag made
// weak (W/"..."): the gzip'd bytes are another representation of the same
// content, and If-None-Match compares weakly, so the tag still answers 304.

#include <cstddef>
#include <optional>
#include <string>
#include <string_view>

namespace ta::server {

inline constexpr std::size_t kMinGzipBytes = 1024;

// Whether an Accept-Encoding value takes gzip. Tolerant of spaces, case and
// q-values; "gzip;q=0" (and "*;q=0" without gzip) refuse it.
bool acceptsGzip(std::string_view accept_encoding);

// Whether answers of this Content-Type are compressed when asked.
bool gzipsMediaType(std::string_view content_type);

// `bytes` as a gzip member (RFC 1952), or nullopt when zlib fails.
std::optional<std::string> gzipBytes(std::string_view bytes);

}  // namespace ta::server
