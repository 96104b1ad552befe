// A scan push's multipart/form-data: the input's first line is the
// Content-Type header's value, the rest the body. multipartBoundary and
// parseMultipart never crash on any bytes; the parts they return lie inside
// the body, are named, unique and at most kMaxMultipartParts.

#include <cstddef>
#include <cstdint>
#include <set>
#include <string>

#include "fuzz_check.hpp"
#include "multipart.hpp"

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  using namespace ta;
  using namespace ta::api;
  const std::string_view input = fuzz::bytesOf(data, size);
  const std::size_t nl = input.find('\n');
  const std::string_view content_type = input.substr(0, nl);
  const std::string_view body =
      nl == std::string_view::npos ? std::string_view{} : input.substr(nl + 1);

  const auto boundary = multipartBoundary(content_type);
  if (!boundary.ok()) {
    TA_FUZZ_CHECK_NAMED(boundary);
    return 0;
  }
  TA_FUZZ_CHECK(!boundary->empty());
  const auto parts = parseMultipart(body, *boundary);
  if (!parts.ok()) {
    TA_FUZZ_CHECK_NAMED(parts);
    return 0;
  }
  TA_FUZZ_CHECK(parts->size() <= kMaxMultipartParts);
  std::set<std::string> names;
  for (const auto& part : *parts) {
    TA_FUZZ_CHECK(!part.name.empty());
    TA_FUZZ_CHECK(names.insert(part.name).second);
    TA_FUZZ_CHECK(part.body.empty() ||
                  (part.body.data() >= body.data() &&
                   part.body.data() + part.body.size() <= body.data() + body.size()));
  }
  return 0;
}
