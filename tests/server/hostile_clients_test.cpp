// atlasd against clients that hoard its resources (issue 20): connection
// slots per address and without a token, the token checked from a request's
// header before its body is read, 100 Continue, the process's body budget,
// clients that never read their answer, and the file-descriptor limit.
#include <sys/resource.h>
#include <sys/wait.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <sstream>
#include <string>
#include <thread>
#include <vector>

#include "support/atlasd_process.hpp"
#include "support/raw_socket.hpp"
#include "support/temp_dir.hpp"
#include "support/tokens.hpp"

namespace {

using namespace std::chrono_literals;
using ta::test::kAtlasd;
using ta::test::RawSocket;

// An atlas with an operator's, a rover's and an admin's token, served by an
// atlasd with `args`.
struct HostileServer {
  explicit HostileServer(const std::vector<std::string>& args) : args_(args) {}
  ta::test::TempDir dir;
  std::string db = (dir.path() / "atlas.db").string();
  std::string ops = ta::test::addToken(db, "ops", ta::storage::Role::kOperator);
  std::string rover = ta::test::addToken(db, "rover-1", ta::storage::Role::kRover);
  std::string admin = ta::test::addToken(db, "ground-admin", ta::storage::Role::kAdmin);
  std::vector<std::string> args_;
  ta::test::AtlasdProcess process{kAtlasd, db, args_};
  unsigned short port() const { return process.port(); }
};

std::string hostileGet(const std::string& target, const std::string& extra = {}) {
  return "GET " + target + " HTTP/1.1\r\nHost: a\r\n" + extra + "\r\n";
}

// The status line and header of the next answer on `socket`, or "" when
// none came in 5 s.
std::string answerHead(RawSocket& socket) {
  const std::string text = socket.receiveUntil("\r\n\r\n", 5s);
  return text.substr(0, text.find("\r\n\r\n"));
}

bool startsWith(const std::string& text, const std::string& prefix) {
  return text.rfind(prefix, 0) == 0;
}

constexpr const char* kPushTarget = "/v1/scans/a7000000-0000-4000-8000-000000000001";

std::string pushHeader(const std::string& bearer, std::uint64_t length,
                       const std::string& extra = {}) {
  std::string h = std::string("PUT ") + kPushTarget +
                  " HTTP/1.1\r\nHost: a\r\nContent-Type: multipart/form-data; boundary=x\r\n" +
                  "Content-Length: " + std::to_string(length) + "\r\n" + extra;
  if (!bearer.empty()) h += "Authorization: Bearer " + bearer + "\r\n";
  return h + "\r\n";
}

std::string elevationHeader(const std::string& bearer, std::uint64_t length,
                            const std::string& extra = {}) {
  return "POST /v1/elevation HTTP/1.1\r\nHost: a\r\nContent-Type: application/json\r\n"
         "Authorization: Bearer " +
         bearer + "\r\nContent-Length: " + std::to_string(length) + "\r\n" + extra + "\r\n";
}

std::string hostileReadAll(const std::filesystem::path& path) {
  std::ifstream in(path);
  std::stringstream text;
  text << in.rdbuf();
  return text.str();
}

}  // namespace

TEST_CASE("pending connections over an address's cap are refused, authenticated ones never count") {
  HostileServer server(
      {"--max-connections-per-address", "3", "--pending-header-timeout-ms", "30000"});
  // Two connections of 127.0.0.2 that showed a token, kept alive.
  std::vector<RawSocket> held;
  for (int i = 0; i < 2; ++i) {
    held.emplace_back("127.0.0.2", server.port());
    REQUIRE(
        held.back().send(hostileGet("/v1/atlas", "Authorization: Bearer " + server.ops + "\r\n")));
    REQUIRE(startsWith(answerHead(held.back()), "HTTP/1.1 200"));
  }
  // Three that say nothing: the address's cap.
  for (int i = 0; i < 3; ++i) held.emplace_back("127.0.0.2", server.port());
  RawSocket fourth("127.0.0.2", server.port());
  fourth.send(hostileGet("/healthz"));
  CHECK(answerHead(fourth).empty());
  CHECK(fourth.closedWithin(5s));
  // Another address is served as ever.
  RawSocket other("127.0.0.3", server.port());
  REQUIRE(other.send(hostileGet("/healthz")));
  CHECK(startsWith(answerHead(other), "HTTP/1.1 200"));
}

TEST_CASE(
    "atlasd at its pending budget closes the connection that has waited longest for a new one") {
  HostileServer server({"--max-pending-connections", "4", "--max-connections-per-address", "4",
                        "--pending-header-timeout-ms", "30000"});
  std::vector<RawSocket> idle;
  for (int i = 0; i < 4; ++i) {
    idle.emplace_back("127.0.0.2", server.port());
    std::this_thread::sleep_for(20ms);  // so that "waited longest" is the first one
  }
  RawSocket lawful("127.0.0.3", server.port());
  REQUIRE(lawful.send(hostileGet("/healthz")));
  CHECK(startsWith(answerHead(lawful), "HTTP/1.1 200"));
  CHECK(idle[0].closedWithin(5s));
  bool closed = false;
  idle[1].receive(200ms, closed);
  CHECK_FALSE(closed);
  // The eviction is counted.
  REQUIRE(lawful.send(hostileGet("/metrics")));
  CHECK_THAT(lawful.receiveUntil("ta_http_connections_total{outcome=\"evicted\"} 1", 5s),
             Catch::Contains("ta_http_connections_total{outcome=\"evicted\"} 1"));
}

TEST_CASE("keep-alive idle time shrinks when the connection slots are full") {
  HostileServer server({"--max-connections", "2", "--idle-timeout-ms", "20000"});
  RawSocket kept("127.0.0.2", server.port());
  RawSocket other("127.0.0.3", server.port());  // the second of two slots
  std::this_thread::sleep_for(100ms);
  REQUIRE(kept.send(hostileGet("/v1/atlas", "Authorization: Bearer " + server.ops + "\r\n")));
  REQUIRE(startsWith(answerHead(kept), "HTTP/1.1 200"));
  // With every slot taken the 20 s become a tenth of them.
  CHECK(kept.closedWithin(8s));
}

TEST_CASE("a push without a token, or with an operator's, is refused from its header alone") {
  // A body deadline far off: an answer that waited for the body would not come in the 5 s
  // answerHead waits.
  HostileServer server({"--body-timeout-ms", "60000"});
  {
    RawSocket socket("127.0.0.2", server.port());
    REQUIRE(socket.send(pushHeader("", 50'000'000) + "--x\r\n"));
    const auto head = answerHead(socket);
    CHECK(startsWith(head, "HTTP/1.1 401"));
    CHECK_THAT(head, Catch::Contains("WWW-Authenticate: Bearer"));
    CHECK_THAT(head, Catch::Contains("Connection: close"));
    CHECK(socket.closedWithin(5s));
  }
  {
    RawSocket socket("127.0.0.2", server.port());
    REQUIRE(socket.send(pushHeader(server.ops, 50'000'000)));
    CHECK(startsWith(answerHead(socket), "HTTP/1.1 403"));
    CHECK(socket.closedWithin(5s));
  }
  {
    RawSocket socket("127.0.0.2", server.port());
    REQUIRE(socket.send(pushHeader(server.rover, 100'000'000)));
    CHECK(startsWith(answerHead(socket), "HTTP/1.1 413"));
    CHECK(socket.closedWithin(5s));
  }
}

TEST_CASE("Expect: 100-continue is answered 100 Continue at once, or with the refusal instead") {
  HostileServer server({});
  const std::string body = R"({"points": [[0, 0]]})";
  {
    RawSocket socket("127.0.0.2", server.port());
    REQUIRE(socket.send(elevationHeader(server.ops, body.size(), "Expect: 100-continue\r\n")));
    CHECK(startsWith(answerHead(socket), "HTTP/1.1 100 Continue"));
    REQUIRE(socket.send(body));
    CHECK(startsWith(answerHead(socket), "HTTP/1.1 200"));
  }
  {
    RawSocket socket("127.0.0.2", server.port());
    REQUIRE(socket.send(pushHeader("", 10'000'000, "Expect: 100-continue\r\n")));
    CHECK(startsWith(answerHead(socket), "HTTP/1.1 401"));
  }
  {
    RawSocket socket("127.0.0.2", server.port());
    REQUIRE(socket.send(elevationHeader(server.ops, body.size(), "Expect: teapot\r\n")));
    CHECK(startsWith(answerHead(socket), "HTTP/1.1 417"));
  }
}

TEST_CASE("request bodies past the process's budget are answered 503 with Retry-After") {
  HostileServer server({"--body-limit-bytes", "100000", "--body-budget-bytes", "150000"});
  // The 100 Continue says the first body's share is taken.
  RawSocket first("127.0.0.2", server.port());
  REQUIRE(first.send(elevationHeader(server.ops, 100000, "Expect: 100-continue\r\n")));
  REQUIRE(startsWith(answerHead(first), "HTTP/1.1 100 Continue"));

  RawSocket second("127.0.0.3", server.port());
  REQUIRE(second.send(elevationHeader(server.ops, 100000, "Expect: 100-continue\r\n")));
  const auto refused = answerHead(second);
  CHECK(startsWith(refused, "HTTP/1.1 503"));
  CHECK_THAT(refused, Catch::Contains("Retry-After: 1"));

  // A chunked body declares no length: its share grows as it comes, and
  // stops where the budget does.
  RawSocket chunked("127.0.0.5", server.port());
  REQUIRE(
      chunked.send("POST /v1/elevation HTTP/1.1\r\nHost: a\r\nContent-Type: application/json\r\n"
                   "Authorization: Bearer " +
                   server.ops + "\r\nTransfer-Encoding: chunked\r\n\r\n"));
  const std::string chunk = "4000\r\n" + std::string(0x4000, ' ') + "\r\n";
  for (int i = 0; i < 8; ++i) chunked.send(chunk);  // 128 KiB; 50 000 bytes are left
  const auto stopped = answerHead(chunked);
  CHECK(startsWith(stopped, "HTTP/1.1 503"));
  CHECK_THAT(stopped, Catch::Contains("Retry-After: 1"));

  // Once the first connection is gone its share is back.
  first = RawSocket("127.0.0.2", server.port());
  bool admitted = false;
  for (int attempt = 0; attempt < 50 && !admitted; ++attempt) {
    RawSocket third("127.0.0.4", server.port());
    REQUIRE(third.send(elevationHeader(server.ops, 100000, "Expect: 100-continue\r\n")));
    admitted = startsWith(answerHead(third), "HTTP/1.1 100 Continue");
    if (!admitted) std::this_thread::sleep_for(100ms);
  }
  CHECK(admitted);
}

TEST_CASE("a client that never reads its answer is cut off at the send deadline") {
  ta::test::TempDir web;
  std::filesystem::create_directories(web.path() / "assets");
  std::ofstream(web.path() / "index.html") << "<html></html>";
  constexpr std::size_t kAssetBytes = 16 << 20;
  std::ofstream(web.path() / "assets" / "big.bin", std::ios::binary)
      << std::string(kAssetBytes, 'a');
  HostileServer server({"--web-root", web.path().string(), "--send-timeout-ms", "500"});

  RawSocket reader("127.0.0.2", server.port(), 4096);
  REQUIRE(reader.send(hostileGet("/assets/big.bin")));
  std::this_thread::sleep_for(2s);  // four send deadlines without reading a byte
  std::size_t received = 0;
  bool closed = false;
  const auto give_up = std::chrono::steady_clock::now() + 20s;
  while (!closed && std::chrono::steady_clock::now() < give_up)
    received += reader.receive(1s, closed).size();
  CHECK(closed);
  // What the kernel had taken before the deadline (the capped send buffer
  // and the receive window), not the asset.
  CHECK(received < kAssetBytes / 4);

  // A client that reads gets all of it.
  RawSocket fast("127.0.0.3", server.port());
  REQUIRE(fast.send(hostileGet("/assets/big.bin", "Connection: close\r\n")));
  std::size_t whole = 0;
  closed = false;
  while (!closed) whole += fast.receive(5s, closed, 1 << 20).size();
  CHECK(whole > kAssetBytes);
}

TEST_CASE("big answers to connections without a token share one output budget") {
  ta::test::TempDir web;
  std::filesystem::create_directories(web.path() / "assets");
  std::ofstream(web.path() / "index.html") << "<html></html>";
  constexpr std::size_t kAssetBytes = 3 << 20;
  std::ofstream(web.path() / "assets" / "big.bin", std::ios::binary)
      << std::string(kAssetBytes, 'a');
  HostileServer server({"--web-root", web.path().string(), "--pending-output-budget-bytes",
                        std::to_string(kAssetBytes + kAssetBytes / 2)});
  // A client that does not read holds its answer (until the send deadline).
  RawSocket hoarder("127.0.0.2", server.port(), 4096);
  REQUIRE(hoarder.send(hostileGet("/assets/big.bin")));
  REQUIRE(startsWith(answerHead(hoarder), "HTTP/1.1 200"));
  // Another one without a token finds the budget taken; small answers still go.
  RawSocket second("127.0.0.3", server.port());
  REQUIRE(second.send(hostileGet("/assets/big.bin")));
  const auto refused = answerHead(second);
  CHECK(startsWith(refused, "HTTP/1.1 503"));
  CHECK_THAT(refused, Catch::Contains("Retry-After: 1"));
  RawSocket health("127.0.0.3", server.port());
  REQUIRE(health.send(hostileGet("/healthz")));
  CHECK(startsWith(answerHead(health), "HTTP/1.1 200"));
  // A connection that has shown a token is not held to it.
  RawSocket trusted("127.0.0.4", server.port());
  REQUIRE(trusted.send(hostileGet("/v1/atlas", "Authorization: Bearer " + server.ops + "\r\n")));
  REQUIRE(startsWith(answerHead(trusted), "HTTP/1.1 200"));
  REQUIRE(trusted.send(hostileGet("/assets/big.bin")));
  CHECK(startsWith(answerHead(trusted), "HTTP/1.1 200"));
}

TEST_CASE("behind a trusted proxy the per-address cap counts the client it forwards for") {
  HostileServer server({"--trusted-proxy", "127.0.0.1/32", "--max-connections-per-address", "2",
                        "--pending-header-timeout-ms", "30000"});
  const auto via = [](const std::string& client) {
    return hostileGet("/healthz", "X-Forwarded-For: " + client + "\r\n");
  };
  std::vector<RawSocket> held;
  for (int i = 0; i < 2; ++i) {
    held.emplace_back("127.0.0.1", server.port());
    REQUIRE(held.back().send(via("192.0.2.1")));
    REQUIRE(startsWith(answerHead(held.back()), "HTTP/1.1 200"));
  }
  RawSocket third("127.0.0.1", server.port());
  REQUIRE(third.send(via("192.0.2.1")));
  const auto refused = answerHead(third);
  CHECK(startsWith(refused, "HTTP/1.1 503"));
  CHECK_THAT(refused, Catch::Contains("Retry-After"));
  RawSocket other_client("127.0.0.1", server.port());
  REQUIRE(other_client.send(via("192.0.2.2")));
  CHECK(startsWith(answerHead(other_client), "HTTP/1.1 200"));
  // An untrusted peer's X-Forwarded-For is its own to write, and ignored.
  RawSocket untrusted("127.0.0.2", server.port());
  REQUIRE(untrusted.send(via("192.0.2.1")));
  CHECK(startsWith(answerHead(untrusted), "HTTP/1.1 200"));
}

TEST_CASE("atlasd raises its file limit to the hard one and refuses connections it cannot hold") {
  ta::test::TempDir dir;
  const std::string db = (dir.path() / "a.db").string();
  const auto err = dir.path() / "err.txt";
  {
    // A hard limit of 128 descriptors cannot hold 256 connections: a usage error.
    const std::string cmd = "ulimit -n 128 && exec timeout 20 " + kAtlasd + " --db " + db +
                            " --listen 127.0.0.1:0 --max-connections 256 >/dev/null 2>" +
                            err.string();
    const int status = std::system(("sh -c '" + cmd + "'").c_str());
    REQUIRE(WIFEXITED(status));
    CHECK(WEXITSTATUS(status) == 2);
    const auto text = hostileReadAll(err);
    CHECK_THAT(text, Catch::Contains("atlasd: --max-connections") &&
                         Catch::Contains("file descriptors") && Catch::Contains("128"));
  }
  {
    // A low soft limit under a high hard one is raised to the hard one.
    rlimit limit{};
    REQUIRE(getrlimit(RLIMIT_NOFILE, &limit) == 0);
    if (limit.rlim_max == RLIM_INFINITY || limit.rlim_max < 400) return;
    const std::string cmd = "ulimit -Sn 128 && exec timeout -s INT 3 " + kAtlasd + " --db " + db +
                            " --listen 127.0.0.1:0 --max-connections 256 --log-level info " +
                            ">/dev/null 2>" + err.string();
    std::system(("sh -c '" + cmd + "'").c_str());
    CHECK_THAT(hostileReadAll(err),
               Catch::Contains("file_limit=" + std::to_string(limit.rlim_max)));
  }
}
