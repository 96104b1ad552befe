#include "http_framing.hpp"

#include <boost/beast/http/error.hpp>
#include <boost/beast/http/field.hpp>
#include <utility>

namespace ta::server {

namespace http = boost::beast::http;

std::string lowerCase(std::string_view s) {
  std::string out(s);
  for (char& c : out) {
    if (c >= 'A' && c <= 'Z') c = static_cast<char>(c - 'A' + 'a');
  }
  return out;
}

std::vector<std::string> listElements(std::string_view value) {
  std::vector<std::string> out;
  while (!value.empty()) {
    const auto comma = value.find(',');
    std::string_view item = value.substr(0, comma);
    while (!item.empty() && (item.front() == ' ' || item.front() == '\t')) item.remove_prefix(1);
    while (!item.empty() && (item.back() == ' ' || item.back() == '\t')) item.remove_suffix(1);
    if (!item.empty()) out.push_back(lowerCase(item));
    if (comma == std::string_view::npos) break;
    value.remove_prefix(comma + 1);
  }
  return out;
}

bool isHostValue(std::string_view value) {
  for (const char c : value) {
    const bool ok = (c >= 'a' && c <= 'z') || (c >= 'A' && c <= 'Z') || (c >= '0' && c <= '9') ||
                    std::string_view("-._~!$&'()*+,;=:[]%").find(c) != std::string_view::npos;
    if (!ok) return false;
  }
  return true;
}

std::optional<std::string> framingProblem(const http::request_header<>& header) {
  bool has_coding_field = false;
  std::vector<std::string> codings;
  for (auto [it, end] = header.equal_range(http::field::transfer_encoding); it != end; ++it) {
    has_coding_field = true;
    for (auto& c : listElements(std::string_view(it->value().data(), it->value().size())))
      codings.push_back(std::move(c));
  }
  if (has_coding_field) {
    if (codings.size() != 1 || codings[0] != "chunked") {
      std::string list;
      for (const auto& c : codings) list += (list.empty() ? "" : ", ") + c;
      return "Transfer-Encoding '" + list.substr(0, 100) +
             "' is not supported: only chunked, once (RFC 9112 section 6.1)";
    }
    if (header.count(http::field::content_length) > 0)
      return std::string(
          "Transfer-Encoding and Content-Length together are refused (RFC 9112 section 6.3)");
    if (header.version() < 11)
      return std::string("Transfer-Encoding in an HTTP/1.0 request (RFC 9112 section 6.1)");
  }
  const auto hosts = header.count(http::field::host);
  if (hosts > 1) return std::string("more than one Host field (RFC 9112 section 3.2)");
  if (hosts == 0 && header.version() >= 11)
    return std::string("an HTTP/1.1 request needs a Host field (RFC 9112 section 3.2)");
  if (hosts == 1 && !isHostValue(std::string_view(header[http::field::host].data(),
                                                  header[http::field::host].size())))
    return std::string("Host is not host[:port] (RFC 9112 section 3.2)");
  return std::nullopt;
}

HeaderFeed feedHeader(RequestParser& parser, boost::beast::flat_buffer& buffer,
                      std::uint64_t& header_bytes, std::uint64_t limit_bytes) {
  boost::beast::error_code ec;
  while (buffer.size() > 0 && !parser.is_header_done()) {
    const std::size_t used = parser.put(buffer.data(), ec);
    buffer.consume(used);
    header_bytes += used;
    if (ec == http::error::need_more) {
      ec = {};
      break;
    }
    if (ec) return {HeaderProgress::kFailed, ec};
  }
  if (parser.is_header_done()) {
    if (header_bytes > limit_bytes) return {HeaderProgress::kFailed, http::error::header_limit};
    return {HeaderProgress::kDone, {}};
  }
  // Incomplete: everything buffered belongs to the header, which needs at
  // least one byte more.
  if (header_bytes + buffer.size() >= limit_bytes)
    return {HeaderProgress::kFailed, http::error::header_limit};
  return {HeaderProgress::kNeedMore, {}};
}

}  // namespace ta::server
