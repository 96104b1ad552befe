#pragma once
// The HTTP/1.1 transport of atlasd on Boost.Beast: an acceptor, one session
// per connection (keep-alive, deadlines, size limits), and a request pool on
// which api::Service::handle runs so that I/O threads never block.

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "ta/api/service.hpp"

namespace ta::server {

struct HttpLimits {
  std::uint64_t body_limit_bytes = 64ull << 20;  // a 2M-point binary PLY is ~24-48 MiB
  std::uint32_t header_limit_bytes = 16 << 10;   // 431 past it
  std::uint32_t uri_limit_bytes = 4096;          // 414 past it
  std::uint32_t header_timeout_ms = 10000;       // whole header must arrive in this
  std::uint32_t body_timeout_ms = 120000;        // whole body must arrive in this
  std::uint32_t idle_timeout_ms = 30000;         // keep-alive connection with no request
  std::uint32_t max_connections = 256;
};

struct HttpServerConfig {
  std::string host = "127.0.0.1";
  std::uint16_t port = 8080;  // 0 picks a free port
  int io_threads = 2;
  int request_threads = 2;
  HttpLimits limits;
};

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

  HttpServer(HttpServerConfig config, const api::Service& service, AccessLog log);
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

 private:
  struct Impl;
  std::unique_ptr<Impl> impl_;
};

}  // namespace ta::server
