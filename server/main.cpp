// atlasd: the terrain atlas server.
#include <spdlog/sinks/stdout_color_sinks.h>
#include <spdlog/spdlog.h>
#include <sys/resource.h>

#include <CLI/CLI.hpp>
#include <algorithm>
#include <cstdio>
#include <filesystem>
#include <iostream>
#include <optional>
#include <string>
#include <system_error>
#include <thread>

#include "http_server.hpp"
#include "ingest_workers.hpp"
#include "ta/api/service.hpp"
#include "ta/cli/meshing_options.hpp"
#include "ta/core/exit_code.hpp"
#include "ta/core/version.hpp"
#include "ta/storage/atlas.hpp"
#include "ta/storage/change_feed.hpp"
#include "ta/storage/process_lock.hpp"
#include "ta/storage/tokens.hpp"

namespace {

constexpr const char* kVersion = "0.1.0";

struct Options {
  std::string db_path = "atlas.db";
  std::string listen = "127.0.0.1:8080";
  ta::server::HttpServerConfig http;
  ta::server::IngestConfig ingest;
  std::string log_level = "info";
  ta::api::ServiceOptions service;
  std::uint32_t long_poll_interval_ms = 1000;  // ServiceOptions::long_poll_interval
};

// One meshing thread per two cores: queries keep the rest.
int defaultMeshWorkers() {
  return std::max(1, static_cast<int>(std::thread::hardware_concurrency() / 2));
}

ta::Status parseListen(const std::string& text, ta::server::HttpServerConfig& http) {
  const auto colon = text.rfind(':');
  if (colon == std::string::npos || colon + 1 >= text.size()) {
    return ta::Error::invalid("listen", "expected HOST:PORT, got '" + text + "'");
  }
  std::string host = text.substr(0, colon);
  if (host.size() > 2 && host.front() == '[' && host.back() == ']')
    host = host.substr(1, host.size() - 2);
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

// "max_connections" -> "max-connections": an option's flag from its name.
std::string flagName(std::string name) {
  for (char& c : name) {
    if (c == '_') c = '-';
  }
  return name;
}

// File descriptors atlasd needs beside its connections: the atlas and its
// WAL and journal, the listening socket, the event loop, stdio and logs,
// the web viewer's files and temporary files of requests in flight.
constexpr rlim_t kReservedFileDescriptors = 64;

// Raises the soft RLIMIT_NOFILE to the hard one (the soft default, often
// 1024, is far below what a server may hold) and checks that
// `max_connections` connections fit in it. Returns the limit now in force;
// kInvalid (the numbers, and what to change) when they do not fit.
ta::Result<rlim_t> raiseFileLimit(std::uint32_t max_connections) {
  rlimit limit{};
  if (getrlimit(RLIMIT_NOFILE, &limit) != 0)
    return ta::Error::io("max_connections", "getrlimit(RLIMIT_NOFILE) failed");
  if (limit.rlim_cur != limit.rlim_max) {
    rlimit raised = limit;
    raised.rlim_cur = limit.rlim_max;
    if (setrlimit(RLIMIT_NOFILE, &raised) == 0) limit = raised;
  }
  const rlim_t needed = static_cast<rlim_t>(max_connections) + kReservedFileDescriptors;
  if (limit.rlim_cur != RLIM_INFINITY && needed > limit.rlim_cur) {
    return ta::Error::invalid(
        "max_connections",
        std::to_string(max_connections) + " connections need " + std::to_string(needed) +
            " file descriptors, but this process may open only " + std::to_string(limit.rlim_cur) +
            " (its hard limit, `ulimit -Hn`); lower " + "--max-connections to at most " +
            std::to_string(limit.rlim_cur > kReservedFileDescriptors
                               ? limit.rlim_cur - kReservedFileDescriptors
                               : 0) +
            " or raise the limit");
  }
  return limit.rlim_cur;
}

// Prints "atlasd: <where>: <detail>" and returns the exit code of the table
// `atlas` uses too (ta/core/exit_code.hpp): a corrupt atlas is 4 for both.
int reportError(const ta::Error& error) {
  std::cerr << "atlasd: " << error.message() << "\n";
  return ta::exitCodeFor(error.code);
}

}  // namespace

int main(int argc, char** argv) {
  Options opt;
  CLI::App app{"atlasd: the terrain atlas server (HTTP/JSON)"};
  app.set_version_flag("--version", "atlasd " + std::string(ta::kVersion));
  app.set_config("--config", "", "read options from a TOML/INI file (keys as the long options)");
  app.add_option("--db", opt.db_path,
                 "atlas: a SQLite file, or a postgresql:// URL shared by several atlasd")
      ->envname("ATLASD_DB")
      ->capture_default_str();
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
  app.add_option("--header-limit-bytes", lim.header_limit_bytes,
                 "largest request header block: request line, fields and CRLFs (431)")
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
  app.add_option("--max-connections", lim.max_connections,
                 "connections served at once (each needs a file descriptor)")
      ->envname("ATLASD_MAX_CONNECTIONS")
      ->capture_default_str();
  app.add_option("--max-pending-connections", lim.max_pending_connections,
                 "of those, connections that have not sent a valid token yet; at the limit a new "
                 "one evicts the one of them that has waited longest")
      ->envname("ATLASD_MAX_PENDING_CONNECTIONS")
      ->capture_default_str();
  app.add_option("--max-connections-per-address", lim.max_connections_per_address,
                 "pending connections one client address may hold (tokens lift it)")
      ->envname("ATLASD_MAX_CONNECTIONS_PER_ADDRESS")
      ->capture_default_str();
  app.add_option("--pending-header-timeout-ms", lim.pending_header_timeout_ms,
                 "deadline for the header of a connection without a valid token yet (from "
                 "accept for its first request)")
      ->envname("ATLASD_PENDING_HEADER_TIMEOUT_MS")
      ->capture_default_str();
  app.add_option("--body-budget-bytes", lim.body_budget_bytes,
                 "request bodies held in memory at once, all connections (503 past it)")
      ->envname("ATLASD_BODY_BUDGET_BYTES")
      ->capture_default_str();
  app.add_option("--send-timeout-ms", lim.send_timeout_ms,
                 "deadline for the client to take each MiB of an answer")
      ->envname("ATLASD_SEND_TIMEOUT_MS")
      ->capture_default_str();
  app.add_option("--send-buffer-bytes", lim.send_buffer_bytes,
                 "kernel send buffer of a connection (what a client that does not read holds)")
      ->envname("ATLASD_SEND_BUFFER_BYTES")
      ->capture_default_str();
  app.add_option("--pending-output-budget-bytes", lim.pending_output_budget_bytes,
                 "answers over 64 KiB held at once for connections without a valid token, all "
                 "together (503 past it)")
      ->envname("ATLASD_PENDING_OUTPUT_BUDGET_BYTES")
      ->capture_default_str();
  app.add_option("--trusted-proxy", opt.http.trusted_proxies,
                 "CIDR of a proxy whose Forwarded / X-Forwarded-For name the client for the "
                 "per-address limit (repeatable)")
      ->envname("ATLASD_TRUSTED_PROXY")
      ->delimiter(',');
  opt.ingest.workers = defaultMeshWorkers();
  app.add_option("--mesh-workers", opt.ingest.workers,
                 "threads meshing pushed scans (apart from --request-threads); 0 meshes none, "
                 "leaving the queue to `atlas worker` processes")
      ->envname("ATLASD_MESH_WORKERS")
      ->check(CLI::Range(0, 64))
      ->capture_default_str();
  app.add_option("--ingest-queue-limit", opt.ingest.queue_limit,
                 "accepted scans waiting to be meshed before pushes are answered 503")
      ->envname("ATLASD_INGEST_QUEUE_LIMIT")
      ->check(CLI::Range(1, 1000000))
      ->capture_default_str();
  // The meshing options of `atlas ingest`, from the same declaration (ta/cli),
  // each also read from ATLASD_<FLAG>.
  ta::cli::FlagTable ingest_flags;
  ta::cli::addIngestOptions(app, ingest_flags, opt.ingest.params, ta::cli::kAtlasd);
  app.add_flag(
         "--allow-anonymous-reads", opt.service.allow_anonymous_reads,
         "answer read routes without a token (a local operator's console on a trusted network); "
         "writes still need one")
      ->envname("ATLASD_ALLOW_ANONYMOUS_READS");
  app.add_option("--tile-max-triangles", opt.service.tile_max_triangles,
                 "the most triangles a 3D Tiles content holds (GET /v1/tiles/...); fewer make a "
                 "deeper tree")
      ->envname("ATLASD_TILE_MAX_TRIANGLES")
      ->check(CLI::Range(1, 65536))
      ->capture_default_str();
  app.add_option("--long-poll-interval-ms", opt.long_poll_interval_ms,
                 "how often a long poll (GET /v1/scans/{id}?wait_ms=) reads the atlas when no "
                 "change notice woke it: the fallback for writers not heard (other processes on "
                 "a SQLite file)")
      ->envname("ATLASD_LONG_POLL_INTERVAL_MS")
      ->check(CLI::Range(1, 60000))
      ->capture_default_str();
  opt.service.web_root = TA_DEFAULT_WEB_ROOT;
  app.add_option("--web-root", opt.service.web_root,
                 "folder of the web viewer served at / (index.html, assets/); empty serves none")
      ->envname("ATLASD_WEB_ROOT")
      ->capture_default_str();
  app.add_option("--log-level", opt.log_level, "trace, debug, info, warn, error")
      ->envname("ATLASD_LOG_LEVEL")
      ->check(CLI::IsMember({"trace", "debug", "info", "warn", "error"}))
      ->capture_default_str();
  try {
    app.parse(argc, argv);
  } catch (const CLI::ParseError& e) {
    return app.exit(e);
  }
  // Ranges as `atlas ingest` checks them, naming the flag; a usage error.
  if (const auto s = ta::storage::validateIngestParams(opt.ingest.params); !s.ok()) {
    std::cerr << "atlasd: " << ta::cli::onFlag(ingest_flags, s.error()).message() << "\n";
    return ta::kExitUsage;
  }

  auto logger = spdlog::stderr_color_mt("atlasd");
  spdlog::set_default_logger(logger);
  spdlog::set_level(spdlog::level::from_str(opt.log_level));
  spdlog::set_pattern("%Y-%m-%dT%H:%M:%S.%eZ %l %v", spdlog::pattern_time_type::utc);

  if (const auto s = parseListen(opt.listen, opt.http); !s.ok()) {
    std::cerr << "atlasd: " << s.error().message() << "\n";
    return ta::kExitUsage;
  }
  if (const auto s = ta::server::checkConfig(opt.http); !s.ok()) {
    std::cerr << "atlasd: --" << flagName(s.error().where) << ": " << s.error().detail << "\n";
    return ta::kExitUsage;
  }
  const auto files = raiseFileLimit(opt.http.limits.max_connections);
  if (!files.ok()) {
    std::cerr << "atlasd: --max-connections: " << files.error().detail << "\n";
    return ta::kExitUsage;
  }

  // One atlasd an atlas: a second would mesh the same queue and answer from
  // caches the first invalidates. The kernel drops the lock when this
  // process dies, however it dies.
  std::optional<ta::storage::ProcessLock> lock;
  if (opt.db_path != ":memory:") {
    auto taken = ta::storage::ProcessLock::acquire(opt.db_path, "atlasd", "atlas");
    if (!taken.ok()) return reportError(taken.error());
    lock.emplace(std::move(taken).value());
  }
  // Open (and migrate) the atlas up front: a bad file fails the start, not a request.
  auto atlas = ta::storage::Atlas::open(opt.db_path);
  if (!atlas.ok()) return reportError(atlas.error());
  ta::api::Metrics metrics;
  ta::server::IngestWorkers workers(
      **atlas, opt.ingest,
      [&metrics](const ta::storage::ProcessOutcome& o) {
        for (const auto& stage : o.report.stages) metrics.observeStage(stage.stage, stage.seconds);
        metrics.countScan(o.submap ? "stored" : "failed");
        if (o.submap) {
          const auto& d = o.report.decimation;
          spdlog::info(
              "stored scan={} submap={} vertices={}->{} ratio={:.3f} max_error_m={:.4f} ms={:.0f}",
              o.scan_id.str(), o.submap->id.value, d.vertices_before, d.vertices_after,
              d.achieved_ratio, d.measured_max_error_m, o.report.total_seconds * 1e3);
        } else if (o.failure) {
          spdlog::warn("failed scan={} reason={}", o.scan_id.str(), o.failure->message());
        }
      },
      [&metrics](const ta::Error& e) {
        metrics.countScan("error");
        spdlog::error("ingest: {}", e.message());
      });
  // Scans a crash left behind are meshed again before anything new.
  const auto recovered = workers.start();
  if (!recovered.ok()) return reportError(recovered.error());
  if (*recovered > 0) spdlog::info("recovered {} interrupted scans", *recovered);
  opt.service.ingest = &workers;
  opt.service.crop = opt.ingest.params.meshing.crop;
  opt.service.metrics = &metrics;
  opt.service.long_poll_interval = std::chrono::milliseconds(opt.long_poll_interval_ms);
  const ta::api::Service service({kVersion, opt.db_path}, **atlas, opt.service);
  // Never a header (Authorization stays out of every log) and never the
  // query; a token a client put in the path itself is redacted (the api
  // refuses that request, but the line is written anyway).
  ta::server::HttpServer server(
      opt.http, service,
      [&metrics](const ta::server::HttpServer::AccessRecord& r) {
        metrics.observeRequest(r.route, r.method, r.status, r.duration_ms / 1e3);
        // The redaction costs a copy of the path: only for a line written.
        if (!spdlog::should_log(spdlog::level::info)) return;
        spdlog::info("request method={} path={} status={} bytes={} ms={:.2f} remote={}", r.method,
                     ta::storage::redactTokens(r.path), r.status, r.response_bytes, r.duration_ms,
                     r.remote);
      },
      &metrics);
  // What any writer of the atlas commits wakes the long polls and frees
  // cache entries; the database still decides every answer. Declared after
  // the server, so it stops before the server goes.
  auto feed = ta::storage::ChangeFeed::start(**atlas, [&service, &server](std::string_view n) {
    service.changed(n);
    server.wake(n);
  });
  if (!feed.ok()) return reportError(feed.error());
  const auto port = server.start();
  if (!port.ok()) return reportError(port.error());
  // Tests and scripts read this line to learn the port.
  std::printf("atlasd listening on http://%s:%u\n", opt.http.host.c_str(), unsigned{*port});
  std::fflush(stdout);
  spdlog::info(
      "serving atlas={} port={} io_threads={} request_threads={} mesh_workers={} pending_scans={} "
      "anonymous_reads={} max_connections={} max_pending_connections={} "
      "max_connections_per_address={} file_limit={}",
      opt.db_path, *port, opt.http.io_threads, opt.http.request_threads, opt.ingest.workers,
      workers.pending(), opt.service.allow_anonymous_reads, opt.http.limits.max_connections,
      // As the server applies them: each at most the one above it.
      std::min(lim.max_pending_connections, lim.max_connections),
      std::min({lim.max_connections_per_address, lim.max_pending_connections, lim.max_connections}),
      static_cast<unsigned long long>(*files));
  // The API works without the viewer; a missing bundle is worth a warning, not a failed start.
  if (opt.service.web_root.empty()) {
    spdlog::info("web viewer: off (--web-root is empty)");
  } else if (std::error_code ec; !std::filesystem::is_regular_file(
                 std::filesystem::path(opt.service.web_root) / "index.html", ec)) {
    spdlog::warn("web viewer: no index.html in {} (make build writes it); / answers 404",
                 opt.service.web_root);
  } else {
    spdlog::info("web viewer: http://{}:{}/ from {}", opt.http.host, *port, opt.service.web_root);
  }
  server.run();
  // Requests are drained; the scan each worker holds is finished, the rest
  // stay queued for the next start.
  workers.stop();
  spdlog::info("stopped");
  return ta::kExitOk;
}
