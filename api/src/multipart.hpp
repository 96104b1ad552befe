#pragma once
// multipart/form-data bodies (RFC 7578), the way a scan push carries its
// metadata and its points in one request (`curl -F meta=@s.json -F
// points=@s.ply`). Parts are views into the body: nothing is copied.

#include <string>
#include <string_view>
#include <vector>

#include "ta/core/result.hpp"

namespace ta::api {

inline constexpr std::size_t kMaxMultipartParts = 8;

struct MultipartPart {
  std::string name;          // Content-Disposition's name="..."
  std::string filename;      // filename="..." or empty
  std::string content_type;  // lower-case, without parameters; empty when not sent
  std::string_view body;     // into the request body
};

// The boundary of a `multipart/form-data; boundary=...` content type.
// Errors (kUnsupported for another media type, kInvalid for a missing or
// malformed boundary) name "Content-Type".
Result<std::string> multipartBoundary(std::string_view content_type);

// Splits `body` into its parts. Strict where leniency would hide a truncated
// upload: the closing delimiter must be there, every part must have a
// form-data Content-Disposition with a name, names are unique, at most
// kMaxMultipartParts parts. Errors are kInvalid naming "body" (or the part).
Result<std::vector<MultipartPart>> parseMultipart(std::string_view body, std::string_view boundary);

}  // namespace ta::api
