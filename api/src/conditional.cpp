// Conditional requests (RFC 9110 13): entity tags, If-None-Match and 304,
// and the text of the values that keys are made of.

#include <cstdint>
#include <cstdio>
#include <optional>
#include <string>
#include <string_view>

#include "handlers.hpp"
#include "ta/geo/site.hpp"

namespace ta::api {

bool noneMatchHits(std::string_view header, const std::string& etag) {
  std::size_t start = 0;
  while (start < header.size()) {
    auto comma = header.find(',', start);
    if (comma == std::string_view::npos) comma = header.size();
    std::string_view tag = header.substr(start, comma - start);
    start = comma + 1;
    while (!tag.empty() && (tag.front() == ' ' || tag.front() == '\t')) tag.remove_prefix(1);
    while (!tag.empty() && (tag.back() == ' ' || tag.back() == '\t')) tag.remove_suffix(1);
    if (tag == "*") return true;
    if (tag.substr(0, 2) == "W/") tag.remove_prefix(2);
    if (tag == etag) return true;
  }
  return false;
}

std::string contentEtag(std::string_view bytes) {
  // FNV-1a, 64 bits: an entity tag only has to change with the content.
  std::uint64_t h = 14695981039346656037ull;
  for (const char c : bytes) {
    h ^= static_cast<unsigned char>(c);
    h *= 1099511628211ull;
  }
  char buf[40];
  std::snprintf(buf, sizeof buf, "\"%016llx-%zx\"", static_cast<unsigned long long>(h),
                bytes.size());
  return buf;
}

Response notModified(const std::string& etag) {
  Response r;
  r.status = 304;
  r.headers.emplace_back("ETag", etag);
  return r;
}

std::string siteKey(const std::optional<geo::SiteAnchor>& site) {
  if (!site) return "no-site";
  return site->name + ";" + site->body + ";" + exactNumber(site->latitude_deg) + ";" +
         exactNumber(site->longitude_deg) + ";" + exactNumber(site->height_m) + ";" + site->crs;
}

}  // namespace ta::api
