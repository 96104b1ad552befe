#include "http_framing.hpp"

#include <boost/beast/http/error.hpp>
#include <catch2/catch.hpp>
#include <string>
#include <string_view>

namespace {

using ta::server::HeaderProgress;

struct Fed {
  HeaderProgress progress = HeaderProgress::kNeedMore;
  boost::beast::error_code ec;
  std::uint64_t header_bytes = 0;
  ta::server::RequestParser parser;
};

// Feeds `bytes` to a fresh parser `piece` bytes at a time, as reads would.
void feed(Fed& fed, std::string_view bytes, std::size_t piece, std::uint64_t limit) {
  boost::beast::flat_buffer buffer;
  for (std::size_t at = 0; at < bytes.size(); at += piece) {
    const std::string_view part = bytes.substr(at, piece);
    auto room = buffer.prepare(part.size());
    std::copy(part.begin(), part.end(), static_cast<char*>(room.data()));
    buffer.commit(part.size());
    const auto step = ta::server::feedHeader(fed.parser, buffer, fed.header_bytes, limit);
    fed.progress = step.progress;
    fed.ec = step.ec;
    if (step.progress != HeaderProgress::kNeedMore) return;
  }
}

std::string manyFields(int n) {
  std::string h = "GET /healthz HTTP/1.1\r\nHost: a\r\n";
  for (int i = 0; i < n; ++i) h += "x" + std::to_string(i) + ": y\r\n";
  return h + "\r\n";
}

}  // namespace

TEST_CASE("feedHeader holds the whole header block to its budget however it arrives") {
  const std::string header = manyFields(40);
  for (const std::size_t piece : {std::size_t{1}, std::size_t{7}, header.size()}) {
    INFO("piece " << piece);
    Fed exact;
    feed(exact, header, piece, header.size());
    CHECK(exact.progress == HeaderProgress::kDone);
    CHECK(exact.header_bytes == header.size());
    Fed over;
    feed(over, header, piece, header.size() - 1);
    CHECK(over.progress == HeaderProgress::kFailed);
    CHECK(over.ec == boost::beast::http::error::header_limit);
  }
}

TEST_CASE("framingProblem refuses stacked codings, codings in HTTP/1.0 and Host errors") {
  const auto problemOf = [](const std::string& header) {
    Fed fed;
    feed(fed, header, header.size(), 16384);
    REQUIRE(fed.progress == HeaderProgress::kDone);
    return ta::server::framingProblem(fed.parser.get());
  };
  CHECK_FALSE(problemOf("GET / HTTP/1.1\r\nHost: a\r\n\r\n"));
  CHECK_FALSE(problemOf("POST / HTTP/1.1\r\nHost: a\r\nTransfer-Encoding: Chunked\r\n\r\n"));
  CHECK_FALSE(problemOf("GET / HTTP/1.0\r\n\r\n"));
  CHECK_THAT(*problemOf("POST / HTTP/1.1\r\nHost: a\r\nTransfer-Encoding: gzip\r\n"
                        "Transfer-Encoding: chunked\r\n\r\n"),
             Catch::Contains("'gzip, chunked' is not supported"));
  // chunked with Content-Length Beast refuses itself, in either order.
  for (const char* h : {"POST / HTTP/1.1\r\nHost: a\r\nTransfer-Encoding: chunked\r\n"
                        "Content-Length: 3\r\n\r\n",
                        "POST / HTTP/1.1\r\nHost: a\r\nContent-Length: 3\r\n"
                        "Transfer-Encoding: chunked\r\n\r\n"}) {
    Fed fed;
    feed(fed, h, 1, 16384);
    CHECK(fed.progress == HeaderProgress::kFailed);
  }
  CHECK_THAT(*problemOf("POST / HTTP/1.0\r\nTransfer-Encoding: chunked\r\n\r\n"),
             Catch::Contains("HTTP/1.0"));
  CHECK_THAT(*problemOf("GET / HTTP/1.1\r\n\r\n"), Catch::Contains("needs a Host"));
  CHECK_THAT(*problemOf("GET / HTTP/1.1\r\nHost: a\r\nHost: a\r\n\r\n"),
             Catch::Contains("more than one Host"));
  CHECK_THAT(*problemOf("GET / HTTP/1.1\r\nHost: a/b\r\n\r\n"), Catch::Contains("host[:port]"));
}
