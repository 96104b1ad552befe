// atlasd: the terrain atlas server.
#include <cstdio>
#include <iostream>

#include <CLI/CLI.hpp>
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>

#include "http_server.hpp"
#include "ta/api/service.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/tokens.hpp"

namespace {

constexpr const char* kVersion = "0.1.0";

struct Options {
  std::string db_path = "atlas.db";
  std::string listen = "127.0.0.1:8080";
  ta::server::HttpServerConfig http;
  std::string log_level = "info";
  ta::api::ServiceOptions service;
};

ta::Status parseListen(const std::string& text, ta::server::HttpServerConfig& http) {
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || colon + 1 >= text.size()) {
    return ta::Error::invalid("listen", "expected HOST:PORT, got '" + text + "'");
  }
  std::string host = text.substr(0, colon);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']') host = host.substr(1, host.size() - 2);
  unsigned long port = 0;
  try {
    std::size_t used = 0;
    port = std::stoul(text.substr(colon + 1), &used);
    if (used != text.size() - colon - 1) throw std::invalid_argument("trailing");
  } catch (const std::exception&) {
    return ta::Error::invalid("listen", "port is not a number in '" + text + "'");
  }
  if (port > 65535) return ta::Error::invalid("listen", "port above 65535 in '" + text + "'");
  http.host = host;
  http.port = static_cast<std::uint16_t>(port);
  return {};
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  CLI::App app{"atlasd: the terrain atlas server (HTTP/JSON)"};
  app.set_config("--config", "", "read options from a TOML/INI file (keys as the long options)");
  app.add_option("--db", opt.db_path, "atlas file (SQLite)")->envname("ATLASD_DB")->capture_default_str();
  app.add_option("--listen", opt.listen, "HOST:PORT to listen on; port 0 picks a free port")
      ->envname("ATLASD_LISTEN")
      ->capture_default_str();
  app.add_option("--io-threads", opt.http.io_threads, "threads doing network I/O")
      ->envname("ATLASD_IO_THREADS")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  app.add_option("--request-threads", opt.http.request_threads, "threads answering queries")
      ->envname("ATLASD_REQUEST_THREADS")
      ->check(CLI::Range(1, 64))
      ->capture_default_str();
  auto& lim = opt.http.limits;
  app.add_option("--body-limit-bytes", lim.body_limit_bytes, "largest request body (413 past it)")
      ->envname("ATLASD_BODY_LIMIT_BYTES")
      ->capture_default_str();
  app.add_option("--header-limit-bytes", lim.header_limit_bytes, "largest request header block (431)")
      ->envname("ATLASD_HEADER_LIMIT_BYTES")
      ->capture_default_str();
  app.add_option("--uri-limit-bytes", lim.uri_limit_bytes, "longest request target (414)")
      ->envname("ATLASD_URI_LIMIT_BYTES")
      ->capture_default_str();
  app.add_option("--header-timeout-ms", lim.header_timeout_ms, "deadline for a request's header")
      ->envname("ATLASD_HEADER_TIMEOUT_MS")
      ->capture_default_str();
  app.add_option("--body-timeout-ms", lim.body_timeout_ms, "deadline for a request's body")
      ->envname("ATLASD_BODY_TIMEOUT_MS")
      ->capture_default_str();
  app.add_option("--idle-timeout-ms", lim.idle_timeout_ms, "keep-alive connection idle limit")
      ->envname("ATLASD_IDLE_TIMEOUT_MS")
      ->capture_default_str();
  app.add_option("--max-connections", lim.max_connections, "connections served at once")
      ->envname("ATLASD_MAX_CONNECTIONS")
      ->capture_default_str();
  app.add_flag("--allow-anonymous-reads", opt.service.allow_anonymous_reads,
               "answer read routes without a token (a local operator's console on a trusted network); "
               "writes still need one")
      ->envname("ATLASD_ALLOW_ANONYMOUS_READS");
  app.add_option("--log-level", opt.log_level, "trace, debug, info, warn, error")
      ->envname("ATLASD_LOG_LEVEL")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error"}))
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }

  auto logger = spdlog::stderr_color_mt("atlasd");
  spdlog::set_default_logger(logger);
  spdlog::set_level(spdlog::level::from_str(opt.log_level));
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%eZ %l %v", spdlog::pattern_time_type::utc);

  if (const auto s = parseListen(opt.listen, opt.http); !s.ok()) {
    std::cerr << "atlasd: " << s.error().message() << "\n";
    return 2;
  }

  // Open (and migrate) the atlas up front: a bad file fails the start, not a request.
  auto atlas = ta::storage::Atlas::open(opt.db_path);
  if (!atlas.ok()) {
    std::cerr << "atlasd: " << atlas.error().message() << "\n";
    return 1;
  }
  const ta::api::Service service({kVersion, opt.db_path}, **atlas, opt.service);
  // Never a header (Authorization stays out of every log) and never the
  // query; a token a client put in the path itself is redacted (the api
  // refuses that request, but the line is written anyway).
  ta::server::HttpServer server(opt.http, service, [](const ta::server::HttpServer::AccessRecord& r) {
    spdlog::info("request method={} path={} status={} bytes={} ms={:.2f} remote={}", r.method,
                 ta::storage::redactTokens(r.path), r.status, r.response_bytes, r.duration_ms, r.remote);
  });
  const auto port = server.start();
  if (!port.ok()) {
    std::cerr << "atlasd: " << port.error().message() << "\n";
    return 1;
  }
  // Tests and scripts read this line to learn the port.
  std::printf("atlasd listening on http://%s:%u\n", opt.http.host.c_str(), unsigned{*port});
  std::fflush(stdout);
  spdlog::info("serving atlas={} port={} io_threads={} request_threads={} anonymous_reads={}", opt.db_path, *port,
               opt.http.io_threads, opt.http.request_threads, opt.service.allow_anonymous_reads);
  server.run();
  spdlog::info("stopped");
  return 0;
}
