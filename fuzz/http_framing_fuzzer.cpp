// The transport's HTTP/1.1 framing (server/http_framing.hpp) on a byte
// stream as a connection delivers it: each request's header fed to Beast's
// parser under the header budget (feedHeader), held to RFC 9112's rules
// (framingProblem), then its body read as the session reads it, and the
// bytes after it taken as the next request, up to kMaxRequests.
//
// The input's first line is "LIMIT PIECE": the header budget in bytes and
// the size of the pieces the stream arrives in (a line that is not two
// numbers: 16384 and 1); the rest is the stream.
//
// Checks: nothing crashes; a header is accepted only within its budget; an
// accepted header holds the rules by a second reading of its fields (one Host
// in HTTP/1.1, Transfer-Encoding exactly chunked and never with
// Content-Length, no NUL, CR or LF in a name, a value or the target); a body
// of a declared length is that long; and how the stream was cut into pieces
// never changes where one request ends and the next begins (the stream read
// whole and read in pieces frame the same requests the same way), since a
// framing that depends on it is a request-smuggling desync.

#include <algorithm>
#include <boost/beast/http/error.hpp>
#include <charconv>
#include <cstddef>
#include <cstdint>
#include <cstdio>
#include <cstdlib>
#include <optional>
#include <string>
#include <string_view>
#include <vector>

#include "fuzz_check.hpp"
#include "http_framing.hpp"

namespace {

namespace http = boost::beast::http;
using ta::server::HeaderProgress;

constexpr std::size_t kMaxRequests = 4;
constexpr std::uint64_t kBodyLimitBytes = 4096;

// How one request of the stream was framed.
struct Framed {
  HeaderProgress header = HeaderProgress::kNeedMore;
  std::uint64_t header_bytes = 0;  // of an accepted header
  bool framing_refused = false;
  bool body_done = false;
  std::size_t body_bytes = 0;
  bool operator==(const Framed& o) const {
    return header == o.header && header_bytes == o.header_bytes &&
           framing_refused == o.framing_refused && body_done == o.body_done &&
           body_bytes == o.body_bytes;
  }
};

bool hasControl(std::string_view s, bool allow_tab) {
  return std::any_of(s.begin(), s.end(), [&](char c) {
    return c == '\0' || c == '\r' || c == '\n' || (!allow_tab && c == '\t');
  });
}

// The rules framingProblem promises, read again from the fields themselves.
void checkAccepted(const http::request_header<>& header) {
  std::size_t hosts = 0, lengths = 0, coding_fields = 0;
  std::vector<std::string> codings;
  for (const auto& field : header) {
    const std::string_view name(field.name_string().data(), field.name_string().size());
    const std::string_view value(field.value().data(), field.value().size());
    TA_FUZZ_CHECK(!name.empty() && !hasControl(name, false));
    TA_FUZZ_CHECK(!hasControl(value, true));
    const std::string lower = ta::server::lowerCase(name);
    hosts += lower == "host";
    lengths += lower == "content-length";
    if (lower != "transfer-encoding") continue;
    ++coding_fields;
    std::string element;
    for (const char c : std::string(value) + ",") {
      if (c == ',') {
        if (!element.empty()) codings.push_back(ta::server::lowerCase(element));
        element.clear();
      } else if (c != ' ' && c != '\t') {
        element += c;
      }
    }
  }
  const std::string_view target(header.target().data(), header.target().size());
  TA_FUZZ_CHECK(!hasControl(target, false) && target.find(' ') == std::string_view::npos);
  TA_FUZZ_CHECK(header.version() >= 11 ? hosts == 1 : hosts <= 1);
  if (coding_fields > 0) {
    TA_FUZZ_CHECK(codings.size() == 1 && codings[0] == "chunked");
    TA_FUZZ_CHECK(lengths == 0);
    TA_FUZZ_CHECK(header.version() >= 11);
  }
}

// Frames the requests of `stream`, which arrives `piece` bytes at a time.
std::vector<Framed> frame(std::string_view stream, std::uint64_t limit, std::size_t piece) {
  std::vector<Framed> out;
  boost::beast::flat_buffer buffer;
  std::size_t sent = 0;
  // One more piece of the stream into the buffer; false at its end.
  const auto arrive = [&] {
    if (sent == stream.size()) return false;
    const std::size_t n = std::min(piece, stream.size() - sent);
    auto room = buffer.prepare(n);
    std::copy_n(stream.data() + sent, n, static_cast<char*>(room.data()));
    buffer.commit(n);
    sent += n;
    return true;
  };
  while (out.size() < kMaxRequests) {
    Framed f;
    ta::server::RequestParser parser;
    parser.header_limit(static_cast<std::uint32_t>(std::min<std::uint64_t>(limit, UINT32_MAX)));
    parser.body_limit(kBodyLimitBytes);
    while (true) {
      const auto feed = ta::server::feedHeader(parser, buffer, f.header_bytes, limit);
      f.header = feed.progress;
      if (feed.progress == HeaderProgress::kFailed) TA_FUZZ_CHECK(feed.ec);
      if (feed.progress != HeaderProgress::kNeedMore || !arrive()) break;
    }
    // A header refused and one the stream ended inside are both the end of
    // the connection (an error, or the header deadline), and how far either
    // got is no part of the framing: where Beast notices a bad line depends
    // on the pieces, which request it ends at does not.
    if (f.header != HeaderProgress::kDone) {
      f.header = HeaderProgress::kFailed;
      f.header_bytes = 0;
    }
    out.push_back(f);
    if (f.header != HeaderProgress::kDone) break;  // the connection ends here
    TA_FUZZ_CHECK(f.header_bytes <= limit);
    const auto& header = parser.get();
    out.back().framing_refused = ta::server::framingProblem(header).has_value();
    if (out.back().framing_refused) break;  // 400 and close
    checkAccepted(header);
    const auto length = parser.content_length();
    if (length && *length > kBodyLimitBytes) break;  // 413 from the header
    parser.eager(true);
    boost::beast::error_code ec;
    while (!parser.is_done()) {
      if (buffer.size() > 0) {
        buffer.consume(parser.put(buffer.data(), ec));

        if (ec == http::error::need_more) ec = {};
        if (ec) break;
        if (parser.is_done()) break;
      }
      if (!arrive()) break;
    }
    if (ec || !parser.is_done()) break;
    out.back().body_done = true;
    out.back().body_bytes = parser.get().body().size();
    if (length) TA_FUZZ_CHECK(out.back().body_bytes == *length);
    if (!parser.keep_alive()) break;
  }
  return out;
}

std::optional<std::uint64_t> numberOf(std::string_view text) {
  std::uint64_t v = 0;
  const auto [ptr, ec] = std::from_chars(text.data(), text.data() + text.size(), v);
  if (ec != std::errc() || ptr != text.data() + text.size()) return std::nullopt;
  return v;
}

}  // namespace

// Beast's own asserts are findings too (BOOST_ENABLE_ASSERT_HANDLER, set for
// this target by server/CMakeLists.txt), but one: Boost 1.74's
// parse_chunk_header asserts 5 bytes where a last chunk that is also the
// first ("0\r\n", then one byte) has 4, and the code after it reads only
// what is there and asks for more (fixed upstream in Beast's pull request
// 2861; atlasd's release build has no asserts).
namespace boost {

void assertion_failed_msg(char const* expr, char const* msg, char const* function, char const* file,
                          long line) {
  const std::string_view where(file);
  if (std::string_view(expr) == "n >= 5" && where.size() >= 16 &&
      where.substr(where.size() - 16) == "basic_parser.ipp")
    return;
  std::fprintf(stderr, "%s:%ld: %s: Boost assertion failed: %s %s\n", file, line, function, expr,
               msg ? msg : "");
  std::abort();
}

void assertion_failed(char const* expr, char const* function, char const* file, long line) {
  assertion_failed_msg(expr, nullptr, function, file, line);
}

}  // namespace boost

extern "C" int LLVMFuzzerTestOneInput(const std::uint8_t* data, std::size_t size) {
  std::string_view input = ta::fuzz::bytesOf(data, size);
  std::uint64_t limit = 16384;
  std::size_t piece = 1;
  if (const auto eol = input.find('\n'); eol != std::string_view::npos) {
    const std::string_view line = input.substr(0, eol);
    const auto space = line.find(' ');
    if (space != std::string_view::npos) {
      const auto l = numberOf(line.substr(0, space));
      const auto p = numberOf(line.substr(space + 1));
      if (l && p) {
        limit = std::clamp<std::uint64_t>(*l, 1, 65536);
        piece = static_cast<std::size_t>(std::clamp<std::uint64_t>(*p, 1, 4096));
        input.remove_prefix(eol + 1);
      }
    }
  }
  const auto whole = frame(input, limit, std::max<std::size_t>(input.size(), 1));
  const auto pieces = frame(input, limit, piece);
  if (std::getenv("TA_FUZZ_VERBOSE")) {
    for (const auto* run : {&whole, &pieces}) {
      for (const auto& f : *run)
        std::fprintf(stderr, "header %d bytes %llu refused %d body %d %zu\n",
                     static_cast<int>(f.header), static_cast<unsigned long long>(f.header_bytes),
                     f.framing_refused, f.body_done, f.body_bytes);
      std::fprintf(stderr, "--\n");
    }
  }
  TA_FUZZ_CHECK(whole == pieces);
  return 0;
}
