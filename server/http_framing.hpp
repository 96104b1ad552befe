#pragma once
// The transport's HTTP/1.1 framing rules (RFC 9112) that Beast's parser lets
// through, as pure functions of bytes and parsed headers: no socket, no
// timer, no api. The session (http_server.cpp) calls them on every request;
// fuzz/http_framing_fuzzer.cpp drives them with hostile bytes. Its own
// library (ta_http_framing) so that fuzzer links Beast and this alone.

#include <boost/beast/core/flat_buffer.hpp>
#include <boost/beast/http/parser.hpp>
#include <boost/beast/http/string_body.hpp>
#include <cstdint>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

namespace ta::server {

using RequestParser = boost::beast::http::request_parser<boost::beast::http::string_body>;

// ASCII lower case (field names and tokens are case-insensitive).
std::string lowerCase(std::string_view s);

// The list elements of a field value (comma-separated, optional whitespace
// around each, empty elements skipped), lower-cased.
std::vector<std::string> listElements(std::string_view value);

// True when `value` can be uri-host [":" port] (RFC 3986 reg-name, IPv4 or
// IP-literal characters); empty is allowed (RFC 9112 section 3.2).
bool isHostValue(std::string_view value);

// Why a parsed request header breaks the framing rules of RFC 9112 that
// Beast lets through, or nothing. Each is answered 400 and the connection
// closed, since where the next request begins is no longer known:
// - Transfer-Encoding (sections 6.1, 6.3): chunked is the only coding atlasd
//   decodes, so the codings of every Transfer-Encoding field together must
//   be exactly "chunked" (an unknown, stacked or non-final coding would
//   leave the body to be read as the next request); none in HTTP/1.0; never
//   together with Content-Length (a proxy may frame by either: refused
//   rather than the section 6.3 "TE wins", so no two parties disagree).
// - Host (section 3.2): exactly one in HTTP/1.1, at most one before, with a
//   valid value.
std::optional<std::string> framingProblem(const boost::beast::http::request_header<>& header);

// Where feeding a request header has got to.
enum class HeaderProgress {
  kNeedMore,  // incomplete and within the budget: read more bytes
  kDone,      // complete and within the budget
  kFailed,    // refused: `ec` says why (http::error::header_limit past the budget)
};

struct HeaderFeed {
  HeaderProgress progress = HeaderProgress::kNeedMore;
  boost::beast::error_code ec;
};

// Feeds the bytes of `buffer` to `parser` (consuming what it parsed) until
// the header is complete or the bytes run out. `header_bytes` counts the
// header block so far across calls (start it at 0 for each request): the
// whole block, request line, every field and every CRLF, may be at most
// `limit_bytes`. Beast's own header_limit bounds only the bytes of one put
// (it forgets the request line and fields of earlier reads), so the count is
// kept here; an incomplete header that already fills the budget fails at once
// rather than waiting for the byte that would pass it.
HeaderFeed feedHeader(RequestParser& parser, boost::beast::flat_buffer& buffer,
                      std::uint64_t& header_bytes, std::uint64_t limit_bytes);

}  // namespace ta::server
