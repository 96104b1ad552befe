#pragma once
// The HTTP/1.1 transport of atlasd on Boost.Beast: an acceptor, one session
// per connection (keep-alive, deadlines, size limits), and a request pool on
// which api::Service::handle runs so that I/O threads never block.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>
#include <string_view>
#include <vector>

#include "ta/api/metrics.hpp"
#include "ta/api/service.hpp"

namespace ta::server {

// Every limit of the transport; the README's "Limits" section says how to
// tune them. Connections without an authenticated header are *pending*
// (connection_slots.hpp).
struct HttpLimits {
  std::uint64_t body_limit_bytes = 64ull << 20;    // a 2M-point binary PLY is ~24-48 MiB
  std::uint64_t body_budget_bytes = 256ull << 20;  // bodies held at once, all requests: 503 past it
  std::uint32_t header_limit_bytes = 16 << 10;     // 431 past it
  std::uint32_t uri_limit_bytes = 4096;            // 414 past it
  std::uint32_t header_timeout_ms = 10000;         // whole header must arrive in this
  std::uint32_t pending_header_timeout_ms = 3000;  // the same for a pending connection (the
                                                   // shorter of the two; from accept for the first)
  std::uint32_t body_timeout_ms = 120000;          // whole body must arrive in this
  std::uint32_t idle_timeout_ms = 30000;           // keep-alive connection with no request; shrinks
                                                   // past half the connection slots
  std::uint32_t send_timeout_ms = 10000;           // each MiB of an answer must be taken in this
  std::uint32_t send_buffer_bytes = 256 << 10;     // kernel send buffer per connection (SO_SNDBUF)
  std::uint64_t pending_output_budget_bytes = 64ull << 20;  // answers over 64 KiB to pending
                                                            // connections, all together: 503
  std::uint32_t max_connections = 256;
  std::uint32_t max_pending_connections = 128;     // at it, the oldest idle one is evicted;
                                                   // at most max_connections
  std::uint32_t max_connections_per_address = 32;  // pending ones of one client address;
                                                   // at most max_pending_connections
};

struct HttpServerConfig {
  std::string host = "127.0.0.1";
  std::uint16_t port = 8080;  // 0 picks a free port
  int io_threads = 2;
  int request_threads = 2;
  HttpLimits limits;
  // Proxies (CIDR) whose Forwarded / X-Forwarded-For name the client for
  // the per-address cap (client_address.hpp). Empty: the TCP peer is the
  // client, whatever a request says.
  std::vector<std::string> trusted_proxies;
};

// kInvalid naming the option (as its flag without dashes, e.g.
// "max_pending_connections") when a limit would refuse every connection or
// request, the body budget cannot hold one body of the body limit, or a
// trusted proxy is not a CIDR.
Status checkConfig(const HttpServerConfig& config);

class HttpServer {
 public:
  // One line per finished request, for the access log.
  struct AccessRecord {
    std::string method;
    std::string path;   // without the query string
    std::string route;  // the api route's pattern, empty when none matched
    int status = 0;
    std::size_t response_bytes = 0;
    double duration_ms = 0;
    std::string remote;
  };
  using AccessLog = std::function<void(const AccessRecord&)>;

  // `metrics` (when set, outliving the server) counts what the connection
  // slots do (api::Metrics::countConnection).
  HttpServer(HttpServerConfig config, const api::Service& service, AccessLog log,
             api::Metrics* metrics = nullptr);
  ~HttpServer();
  HttpServer(const HttpServer&) = delete;
  HttpServer& operator=(const HttpServer&) = delete;

  // Binds and starts listening; returns the bound port (useful with port 0).
  Result<std::uint16_t> start();

  // Serves until SIGINT/SIGTERM (or stop()): then stops accepting, lets the
  // requests in flight finish (up to `drain_ms`), closes idle connections and
  // returns.
  void run(std::uint32_t drain_ms = 10000);

  // Asks run() to shut down as a signal would. Thread-safe.
  void stop();

  // A change notice (storage/change_feed.hpp) heard: the long polls whose
  // topic it covers poll the database now instead of at their interval
  // (and any poll that was reading when it came looks once more). Counted
  // in api::Metrics::countWakeups. Thread-safe and quick: it only posts.
  void wake(std::string_view notice);
  // Long polls waiting now (also api::Metrics' ta_long_polls_waiting).
  std::size_t waitingPolls() const;

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ta::server
