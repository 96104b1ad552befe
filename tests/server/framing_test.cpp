// HTTP/1.1 framing per RFC 9112 against a live atlasd, in raw bytes: a
// request whose body length is in doubt is answered 400 and its connection
// closed, so the bytes after it (a smuggled second request) are never read as
// a request; Host rules; an exact header budget; JSON bodies with a NUL.
#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <memory>
#include <nlohmann/json.hpp>
#include <sstream>
#include <string>

#include "support/atlasd_process.hpp"
#include "support/http_client.hpp"
#include "support/temp_dir.hpp"
#include "support/tokens.hpp"

namespace {

using ta::test::kAtlasd;

// One atlasd for the tests of this file, with the default limits.
struct FramingServer {
  ta::test::TempDir dir;
  std::string admin = ta::test::addToken((dir.path() / "atlas.db").string(), "ground-admin",
                                         ta::storage::Role::kAdmin);
  ta::test::AtlasdProcess process{kAtlasd, (dir.path() / "atlas.db").string()};
};

FramingServer& framingServer() {
  static FramingServer server;
  return server;
}

const std::string kSmuggled = "GET /healthz HTTP/1.1\r\nHost: a\r\n\r\n";

// Sends `raw` and then a second request on the same write; expects one 400
// problem naming `detail_part`, then the connection closed without an answer
// to the second request.
void checkRefusedAndClosed(const std::string& raw, const std::string& detail_part) {
  ta::test::HttpClient client(framingServer().process.port());
  client.sendRaw(raw + kSmuggled);
  const auto reply = client.read();
  INFO(reply.body);
  CHECK(reply.status == 400);
  CHECK(reply.content_type == "application/problem+json");
  CHECK_FALSE(reply.keep_alive);
  const auto problem = nlohmann::json::parse(reply.body);
  CHECK(problem["status"] == 400);
  CHECK_THAT(problem["detail"].get<std::string>(), Catch::Contains(detail_part));
  CHECK(client.closedByPeer());
}

// A GET /healthz whose header block (request line, fields and every CRLF) is
// exactly `size` bytes, made of many small fields.
std::string headerBlockOfSize(std::size_t size) {
  std::string head = "GET /healthz HTTP/1.1\r\nHost: a\r\n";
  const std::string end = "\r\n";
  for (int i = 0; size - head.size() - end.size() >= 80; ++i) {
    const std::string number = std::to_string(10000 + i);
    head += "X-Fill-" + number + ": " + std::string(20, 'x') + "\r\n";  // 36 bytes
  }
  const std::size_t rest = size - head.size() - end.size();  // 44..79
  head += "X-Last: " + std::string(rest - 10, 'y') + "\r\n";
  head += end;
  REQUIRE(head.size() == size);
  return head;
}

std::string framingReadAll(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace

TEST_CASE("a request with Transfer-Encoding gzip is answered 400 and its connection closed") {
  checkRefusedAndClosed("GET /healthz HTTP/1.1\r\nHost: a\r\nTransfer-Encoding: gzip\r\n\r\n",
                        "Transfer-Encoding");
}

TEST_CASE("a request whose final transfer coding is not chunked is answered 400 and closed") {
  checkRefusedAndClosed(
      "GET /healthz HTTP/1.1\r\nHost: a\r\nTransfer-Encoding: chunked, identity\r\n\r\n",
      "Transfer-Encoding");
}

TEST_CASE("a request with Transfer-Encoding identity is answered 400 and its connection closed") {
  checkRefusedAndClosed("GET /healthz HTTP/1.1\r\nHost: a\r\nTransfer-Encoding: identity\r\n\r\n",
                        "Transfer-Encoding");
}

TEST_CASE("a request with an unknown transfer coding is answered 400 and its connection closed") {
  checkRefusedAndClosed(
      "GET /healthz HTTP/1.1\r\nHost: a\r\nTransfer-Encoding: x-rot13\r\n\r\n0\r\n\r\n",
      "Transfer-Encoding");
}

TEST_CASE("a request with gzip stacked under chunked is answered 400 and its connection closed") {
  checkRefusedAndClosed(
      "GET /healthz HTTP/1.1\r\nHost: a\r\nTransfer-Encoding: gzip, chunked\r\n\r\n0\r\n\r\n",
      "Transfer-Encoding");
}

TEST_CASE("codings stacked over two Transfer-Encoding fields are answered 400 and closed") {
  checkRefusedAndClosed(
      "GET /healthz HTTP/1.1\r\nHost: a\r\nTransfer-Encoding: gzip\r\nTransfer-Encoding: "
      "chunked\r\n\r\n0\r\n\r\n",
      "Transfer-Encoding");
}

TEST_CASE("a request with Transfer-Encoding and Content-Length is answered 400 and closed") {
  checkRefusedAndClosed(
      "GET /healthz HTTP/1.1\r\nHost: a\r\nTransfer-Encoding: gzip\r\nContent-Length: 0\r\n\r\n",
      "Transfer-Encoding");
  // Beast refuses chunked with Content-Length itself; it stays refused and closed.
  checkRefusedAndClosed(
      "GET /healthz HTTP/1.1\r\nHost: a\r\nContent-Length: 5\r\nTransfer-Encoding: "
      "chunked\r\n\r\n0\r\n\r\n",
      "Transfer-Encoding");
}

TEST_CASE("an HTTP/1.0 request with Transfer-Encoding is answered 400 and its connection closed") {
  checkRefusedAndClosed("GET /healthz HTTP/1.0\r\nTransfer-Encoding: chunked\r\n\r\n0\r\n\r\n",
                        "HTTP/1.0");
}

TEST_CASE("a chunked request body is still read, and the connection kept for the next request") {
  ta::test::HttpClient client(framingServer().process.port());
  client.sendRaw("POST /v1/elevation HTTP/1.1\r\nHost: a\r\nAuthorization: Bearer " +
                 framingServer().admin +
                 "\r\nContent-Type: application/json\r\n"
                 "Transfer-Encoding: chunked\r\n\r\n5\r\n{\"poi\r\n9\r\nnts\": []}\r\n0\r\n\r\n");
  const auto reply = client.read();
  INFO(reply.body);
  CHECK(reply.status == 200);
  CHECK(reply.keep_alive);
  CHECK(client.request("GET", "/healthz").status == 200);
}

TEST_CASE("an HTTP/1.1 request without a Host field is answered 400") {
  checkRefusedAndClosed("GET /healthz HTTP/1.1\r\n\r\n", "Host");
  // HTTP/1.0 has no such rule.
  ta::test::HttpClient client(framingServer().process.port());
  client.sendRaw("GET /healthz HTTP/1.0\r\n\r\n");
  CHECK(client.read().status == 200);
}

TEST_CASE("a request with two Host fields is answered 400") {
  checkRefusedAndClosed("GET /healthz HTTP/1.1\r\nHost: a\r\nHost: b\r\n\r\n", "Host");
  checkRefusedAndClosed("GET /healthz HTTP/1.0\r\nHost: a\r\nHost: a\r\n\r\n", "Host");
}

TEST_CASE("a Host field that is not host[:port] is answered 400") {
  checkRefusedAndClosed("GET /healthz HTTP/1.1\r\nHost: a/b@c\r\n\r\n", "Host");
  ta::test::HttpClient client(framingServer().process.port());
  client.sendRaw("GET /healthz HTTP/1.1\r\nHost: [::1]:8080\r\n\r\n");
  CHECK(client.read().status == 200);
}

TEST_CASE("a header block of many small fields is answered up to 16 KiB exactly and 431 past it") {
  constexpr std::size_t kLimit = 16 << 10;  // atlasd's default --header-limit-bytes
  {
    ta::test::HttpClient client(framingServer().process.port());
    client.sendRaw(headerBlockOfSize(kLimit));
    CHECK(client.read().status == 200);
  }
  for (const std::size_t size : {kLimit + 1, std::size_t{24000}}) {
    INFO(size << " bytes");
    ta::test::HttpClient client(framingServer().process.port());
    client.sendRaw(headerBlockOfSize(size));
    const auto reply = client.read();
    CHECK(reply.status == 431);
    CHECK(reply.content_type == "application/problem+json");
    CHECK(client.closedByPeer());
  }
}

TEST_CASE("a JSON body with a trailing NUL byte or trailing junk is answered 400 naming the body") {
  const std::string edge =
      R"({"from": 999, "to": 998, "T_from_to": {"t": [0, 0, 0], "q": [1, 0, 0, 0]}, )"
      R"("source": "test"})";
  for (const std::string& body :
       {edge + std::string(1, '\0'), edge + std::string("\0{}", 3), edge + " x"}) {
    INFO(body.substr(edge.size()).size() << " bytes after the JSON value");
    ta::test::HttpClient client(framingServer().process.port(), framingServer().admin);
    const auto reply =
        client.request("POST", "/v1/graph", body, {{"Content-Type", "application/json"}});
    INFO(reply.body);
    CHECK(reply.status == 400);
    REQUIRE(reply.content_type == "application/problem+json");
    CHECK(nlohmann::json::parse(reply.body)["field"] == "body");
  }
}

TEST_CASE("framing errors (400, 413, 431) are logged with the method and path of their request") {
  ta::test::TempDir dir;
  const auto log = dir.path() / "atlasd.log";
  {
    ta::test::AtlasdProcess server(kAtlasd, (dir.path() / "atlas.db").string(), {},
                                   {.level = "info", .stderr_path = log.string()});
    ta::test::HttpClient big(server.port());
    big.sendRaw("GET /v1/atlas?x=1 HTTP/1.1\r\nHost: a\r\nX-Filler: " + std::string(20000, 'x') +
                "\r\n\r\n");
    CHECK(big.read().status == 431);
    ta::test::HttpClient coded(server.port());
    coded.sendRaw("POST /v1/elevation HTTP/1.1\r\nHost: a\r\nTransfer-Encoding: gzip\r\n\r\n");
    CHECK(coded.read().status == 400);
    ta::test::HttpClient huge(server.port());
    huge.sendRaw(
        "PUT /v1/scans/0d9f5a3e-4b1c-4c2d-8e3f-1a2b3c4d5e6f HTTP/1.1\r\nHost: a\r\n"
        "Content-Length: 999999999999\r\n\r\n");
    CHECK(huge.read().status == 413);
    CHECK(server.stop() == 0);  // SIGTERM: the log is complete when it exits
  }
  const std::string text = framingReadAll(log);
  INFO(text);
  CHECK_THAT(text, Catch::Contains("method=GET path=/v1/atlas status=431"));
  CHECK_THAT(text, Catch::Contains("method=POST path=/v1/elevation status=400"));
  CHECK_THAT(
      text,
      Catch::Contains("method=PUT path=/v1/scans/0d9f5a3e-4b1c-4c2d-8e3f-1a2b3c4d5e6f status=413"));
}
