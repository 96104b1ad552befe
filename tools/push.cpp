// `atlas push DIR|FILE... --url URL --token TOKEN`: the rover's side of PUT
// /v1/scans/{id}, for links that come and go. Each scan (a point file and
// its sidecar, or a CSA .gt pair: scan_files.hpp, the same ids as `atlas
// ingest`) is first queued in a durable outbox (ta/storage/outbox.hpp), then
// sent when the link is up, retried with exponential backoff and jitter on
// network errors (a connection cut mid-body among them), 5xx and 503
// (Retry-After honoured), and followed with the long poll of GET
// /v1/scans/{id} until the server says stored (then it is forgotten) or
// failed (kept, with the server's error). A 202 is not the end: a scan is
// forgotten only once stored. Killed at any point, a push resumes from the
// outbox when run again: the scan id makes a repeated PUT harmless.
//
// By default it runs until the outbox is drained (every scan stored or
// failed) and exits 0, or 1 when failed scans remain in the outbox; --watch
// keeps running, looking for new scans in its folders every --watch-s
// seconds, until SIGINT or SIGTERM. `atlas push --status` shows the outbox.
//
// stdout: one line per event ("queued ID FILE", "accepted ID", "stored ID
// submap N", "retry ID in S s: WHY", "failed ID: WHY"), then a summary.

#include <algorithm>
#include <csignal>
#include <cstdio>
#include <filesystem>
#include <memory>
#include <nlohmann/json.hpp>
#include <optional>
#include <random>
#include <string>
#include <thread>
#include <vector>

#include "command.hpp"
#include "push_http.hpp"
#include "scan_files.hpp"
#include "ta/core/time.hpp"
#include "ta/formats/files.hpp"
#include "ta/formats/sidecar.hpp"
#include "ta/storage/outbox.hpp"

namespace ta::tools {
namespace {

using storage::Outbox;
using storage::OutboxEntry;
using storage::OutboxState;

// The outbox's file name when --outbox does not give one: beside the scans.
constexpr const char* kDefaultOutboxName = "atlas-outbox.sqlite";
// The long poll's wait when nothing else is due; the server takes up to 60 s.
constexpr long kPollWaitMs = 20000;
// The first retry's delay; each failed try doubles it, up to --max-backoff-s.
constexpr double kFirstBackoffS = 0.25;
// A sidecar is a few hundred bytes (scan_files.cpp's bound).
constexpr std::uintmax_t kMaxSidecarBytes = std::uintmax_t{1} << 20;

struct PushOptions {
  std::vector<std::filesystem::path> paths;
  PushEndpoint endpoint;
  std::string proxy;  // --proxy as given; endpoint.proxy is set when the flag was
  std::string outbox;
  bool status = false;
  bool watch = false;
  double watch_s = 10.0;
  double max_backoff_s = 60.0;
};

struct PushCommand {
  PushOptions options;
  FlagTable flags;
  CLI::App* app = nullptr;
  CLI::Option* proxy = nullptr;
};

std::string defaultOutbox(const std::filesystem::path& first) {
  std::error_code ec;
  const auto dir = std::filesystem::is_directory(first, ec) ? first : first.parent_path();
  return (dir.empty() ? std::filesystem::path(".") : dir) / kDefaultOutboxName;
}

Status finishUsage(PushCommand& cmd) {
  PushOptions& o = cmd.options;
  if (!cmd.app->remaining().empty()) {
    return Error::invalid("push", "unexpected argument '" + cmd.app->remaining().front() +
                                      "' (see atlas push --help)");
  }
  if (o.outbox.empty()) {
    if (o.paths.empty())
      return Error::invalid("push", "required: a scan file or folder, or --outbox to resume");
    o.outbox = defaultOutbox(o.paths.front());
  }
  if (*cmd.proxy) o.endpoint.proxy = o.proxy;
  if (o.status) return {};
  if (o.endpoint.url.empty()) return Error::invalid("--url", "required: the atlasd to push to");
  if (o.endpoint.token.empty())
    return Error::invalid("--token", "required: a rover's token (or ATLAS_TOKEN)");
  if (!(o.max_backoff_s >= 0.01 && o.max_backoff_s <= 86400))
    return Error::invalid("--max-backoff-s", "must be within [0.01, 86400] s");
  if (!(o.watch_s >= 0.1 && o.watch_s <= 86400))
    return Error::invalid("--watch-s", "must be within [0.1, 86400] s");
  if (!(o.endpoint.stall_timeout_s >= 1 && o.endpoint.stall_timeout_s <= 3600))
    return Error::invalid("--stall-timeout-s", "must be within [1, 3600] s");
  return {};
}

// ---- --status -------------------------------------------------------------

int runStatus(const PushOptions& o) {
  auto outbox = Outbox::openForReading(o.outbox);
  if (!outbox.ok()) return reportError(outbox.error());
  auto counts = (*outbox)->counts();
  if (!counts.ok()) return reportError(counts.error());
  auto entries = (*outbox)->entries();
  if (!entries.ok()) return reportError(entries.error());
  std::printf("outbox %s: %zu queued, %zu accepted, %zu failed\n", o.outbox.c_str(), counts->queued,
              counts->accepted, counts->failed);
  for (const OutboxEntry& e : *entries) {
    std::string line = std::string(outboxStateName(e.state)) + " " + e.scan_id.str() + " " +
                       e.points_path + ", queued " + formatRfc3339(e.queued_at_ms);
    if (e.attempts > 0) line += ", " + std::to_string(e.attempts) + " tries";
    if (e.state != OutboxState::kFailed && e.next_try_at_ms > nowMs())
      line += ", next at " + formatRfc3339(e.next_try_at_ms);
    if (!e.last_error.empty()) line += ": " + e.last_error;
    std::printf("%s\n", line.c_str());
  }
  return 0;
}

// ---- queueing ---------------------------------------------------------------

// The scan id and the "meta" part of a point file: its sidecar as written
// (so what is sent is what `atlas ingest` would read), or for a CSA pair the
// sidecar loadScanFiles makes, with the id of the points' hash.
Result<std::pair<ScanId, std::string>> scanToQueue(const std::filesystem::path& points) {
  const auto sidecar = sidecarPathFor(points);
  std::error_code ec;
  if (std::filesystem::is_regular_file(sidecar, ec)) {
    TA_ASSIGN_OR_RETURN(std::string json, formats::readFileBytes(sidecar, kMaxSidecarBytes));
    auto meta = formats::parseSidecar(json);
    if (!meta.ok()) {
      Error e = std::move(meta).takeError();
      e.where = sidecar.string() + ": " + e.where;
      return e;
    }
    if (meta->scan_id.isNil()) return Error::invalid(sidecar.string(), "scan_id is the nil UUID");
    return std::make_pair(meta->scan_id, std::move(json));
  }
  TA_ASSIGN_OR_RETURN(const Scan scan, loadScanForIngest(points));
  return std::make_pair(scan.meta.scan_id, formats::writeSidecar(scan.meta));
}

// Queues the scans under o.paths that the outbox does not hold yet; a file
// that cannot be read is reported and left out. Returns how many were left out.
Result<std::size_t> queueScans(Outbox& outbox, const PushOptions& o) {
  if (o.paths.empty()) return std::size_t{0};
  auto collected = collectScanFiles(o.paths);
  // A watched folder may be empty still: its scans are to come.
  if (!collected.ok() && o.watch && collected.error().code == ErrorCode::kNotFound &&
      std::all_of(o.paths.begin(), o.paths.end(), [](const std::filesystem::path& p) {
        std::error_code ec;
        return std::filesystem::is_directory(p, ec);
      }))
    return std::size_t{0};
  TA_ASSIGN_OR_RETURN(const auto files, std::move(collected));
  std::size_t unreadable = 0;
  for (const auto& file : files) {
    auto scan = scanToQueue(file);
    if (!scan.ok()) {
      ++unreadable;
      std::fprintf(stderr, "atlas: %s\n", scan.error().message().c_str());
      continue;
    }
    std::error_code ec;
    auto absolute = std::filesystem::absolute(file, ec);
    TA_ASSIGN_OR_RETURN(
        const bool queued,
        outbox.enqueue(scan->first, (ec ? file : absolute).string(), scan->second, nowMs()));
    if (queued) {
      std::printf("queued %s %s\n", scan->first.str().c_str(), file.string().c_str());
      std::fflush(stdout);
    }
  }
  return unreadable;
}

// ---- sending ------------------------------------------------------------------

class Sender {
 public:
  Sender(Outbox& outbox, PushHttp& http, const PushOptions& o)
      : outbox_(outbox), http_(http), o_(o), random_(std::random_device{}()) {}

  std::size_t stored() const { return stored_; }
  std::size_t failed() const { return failed_; }

  // Sends or asks about the next due scan; false when none was due.
  Result<bool> step() {
    const std::int64_t now = nowMs();
    TA_ASSIGN_OR_RETURN(auto queued, outbox_.nextDue(OutboxState::kQueued, now));
    if (queued) {
      TA_RETURN_IF_ERROR(send(*queued));
      return true;
    }
    TA_ASSIGN_OR_RETURN(auto accepted, outbox_.nextDue(OutboxState::kAccepted, now));
    if (accepted) {
      TA_RETURN_IF_ERROR(ask(*accepted));
      return true;
    }
    return false;
  }

 private:
  // Exponential backoff with "equal jitter": within [d/2, d] for the
  // attempt's delay d, so that rovers cut off together do not come back
  // together, and never sooner than half the delay.
  double backoffS(int attempts) {
    double d = kFirstBackoffS;
    for (int i = 0; i < attempts && d < o_.max_backoff_s; ++i) d *= 2;
    d = std::min(d, o_.max_backoff_s);
    return std::uniform_real_distribution<double>(d / 2, d)(random_);
  }

  // What a failed try waits: the server's Retry-After when it gave one (a
  // little later, jittered), else the backoff.
  Status retry(const OutboxEntry& e, const std::string& why, std::optional<double> retry_after_s) {
    const double wait_s =
        retry_after_s ? *retry_after_s * std::uniform_real_distribution<double>(1.0, 1.2)(random_)
                      : backoffS(e.attempts);
    const std::int64_t now = nowMs();
    std::printf("retry %s in %.2f s: %s\n", e.scan_id.str().c_str(), wait_s, why.c_str());
    std::fflush(stdout);
    return outbox_.retryLater(e.scan_id, now + static_cast<std::int64_t>(wait_s * 1000), why, now);
  }

  Status fail(const OutboxEntry& e, const std::string& why) {
    ++failed_;
    std::printf("failed %s: %s\n", e.scan_id.str().c_str(), why.c_str());
    std::fflush(stdout);
    return outbox_.markFailed(e.scan_id, why, nowMs());
  }

  // "HTTP 409 conflict: <detail>" from a problem+json answer.
  static std::string problemText(const HttpAnswer& a) {
    std::string text = "HTTP " + std::to_string(a.status);
    auto j = nlohmann::json::parse(a.body, nullptr, false);
    if (j.is_object()) {
      if (j.contains("title") && j["title"].is_string())
        text += " " + j["title"].get<std::string>();
      if (j.contains("field") && j["field"].is_string())
        text += " (" + j["field"].get<std::string>() + ")";
      if (j.contains("detail") && j["detail"].is_string())
        text += ": " + j["detail"].get<std::string>();
    } else if (!a.body.empty()) {
      text += ": " + a.body.substr(0, 200);
    }
    return text;
  }

  // Worth another try later: the server is down, busy or behind a proxy that is.
  static bool transient(long status) { return status >= 500 || status == 408 || status == 429; }

  // 401: the token itself, not this scan: nothing else can go either.
  static Error unauthorized(const HttpAnswer& a) {
    return Error::unauthorized("--token", "the server refused the token (" + problemText(a) +
                                              "); the outbox is kept as it is");
  }

  Status send(const OutboxEntry& e) {
    auto points = formats::readFileBytes(e.points_path);
    if (!points.ok()) return fail(e, "cannot read the points: " + points.error().message());
    auto format = formats::choosePointFormat(*points, e.points_path);
    if (!format.ok()) return fail(e, format.error().message());
    const bool text = *format == formats::PointFormat::kXyz;
    const std::string name = std::filesystem::path(e.points_path).filename().string();
    const HttpAnswer a = http_.putScan(e.scan_id, e.meta, *points,
                                       text ? "text/plain" : "application/octet-stream", name);
    if (!a.answered) return retry(e, a.network_error, std::nullopt);
    if (a.status == 202) {
      std::printf("accepted %s\n", e.scan_id.str().c_str());
      std::fflush(stdout);
      return outbox_.markAccepted(e.scan_id, nowMs());
    }
    if (transient(a.status)) return retry(e, problemText(a), a.retry_after_s);
    if (a.status == 401) return unauthorized(a);
    // 409 (this id with other content), 422, 400, 403, 413, 415: this
    // scan as it is will never be taken.
    return fail(e, problemText(a));
  }

  Status ask(const OutboxEntry& e) {
    // Wait in the long poll, but not past the next scan due to be sent.
    long wait_ms = kPollWaitMs;
    TA_ASSIGN_OR_RETURN(const auto next_send, outbox_.earliestTry(OutboxState::kQueued));
    if (next_send) wait_ms = std::clamp<long>(static_cast<long>(*next_send - nowMs()), 0, wait_ms);
    const HttpAnswer a = http_.getScan(e.scan_id, wait_ms);
    if (!a.answered) return retry(e, a.network_error, std::nullopt);
    if (a.status == 404) {
      // The server no longer knows it (another atlas behind the URL, or it
      // was lost): push it again, the same id.
      std::printf("requeued %s: the server does not know it\n", e.scan_id.str().c_str());
      std::fflush(stdout);
      return outbox_.requeue(e.scan_id, problemText(a), nowMs());
    }
    if (transient(a.status)) return retry(e, problemText(a), a.retry_after_s);
    if (a.status == 401) return unauthorized(a);
    if (a.status != 200) return fail(e, "asking for its record: " + problemText(a));
    auto j = nlohmann::json::parse(a.body, nullptr, false);
    const std::string status = j.is_object() && j.contains("status") && j["status"].is_string()
                                   ? j["status"].get<std::string>()
                                   : "";
    if (status == "done") {
      ++stored_;
      const auto& submap = j.contains("submap_id") ? j["submap_id"] : nlohmann::json();
      std::printf(
          "stored %s submap %s\n", e.scan_id.str().c_str(),
          submap.is_number_integer() ? std::to_string(submap.get<std::int64_t>()).c_str() : "none");
      std::fflush(stdout);
      return outbox_.forget(e.scan_id, nowMs());
    }
    if (status == "failed") {
      const std::string error =
          j.contains("error") && j["error"].is_string() ? j["error"].get<std::string>() : "";
      return fail(e, "the server failed it: " + error);
    }
    if (status == "queued" || status == "processing") {
      // Not settled yet; the long poll waited already, so ask again soon.
      const std::int64_t now = nowMs();
      return outbox_.deferTo(e.scan_id, now + (wait_ms < kPollWaitMs ? 200 : 0),
                             "the server has it " + status, now);
    }
    return retry(e, "an answer without a scan's status: " + a.body.substr(0, 200), std::nullopt);
  }

  Outbox& outbox_;
  PushHttp& http_;
  const PushOptions& o_;
  std::mt19937_64 random_;
  std::size_t stored_ = 0, failed_ = 0;
};

extern "C" void onStopSignal(int) {
  PushHttp::abortTransfers();
}

// Sleeps until `until_ms` (wall clock), or a stop.
void sleepUntil(std::int64_t until_ms) {
  while (!PushHttp::aborted()) {
    const std::int64_t left = until_ms - nowMs();
    if (left <= 0) return;
    std::this_thread::sleep_for(std::chrono::milliseconds(std::min<std::int64_t>(left, 100)));
  }
}

int runPush(const PushOptions& o) {
  auto http = PushHttp::make(o.endpoint);
  if (!http.ok()) return reportError(http.error());
  auto opened = Outbox::open(o.outbox);
  if (!opened.ok()) return reportError(opened.error());
  Outbox& outbox = **opened;
  std::signal(SIGINT, onStopSignal);
  std::signal(SIGTERM, onStopSignal);

  auto unreadable = queueScans(outbox, o);
  if (!unreadable.ok()) return reportError(unreadable.error());
  Sender sender(outbox, **http, o);
  std::int64_t next_look_ms = nowMs() + static_cast<std::int64_t>(o.watch_s * 1000);
  Status stopped;
  while (!PushHttp::aborted()) {
    auto worked = sender.step();
    if (!worked.ok()) {
      stopped = worked.error();
      break;
    }
    if (*worked) continue;
    if (o.watch && nowMs() >= next_look_ms) {
      auto more = queueScans(outbox, o);
      if (!more.ok()) std::fprintf(stderr, "atlas: %s\n", more.error().message().c_str());
      next_look_ms = nowMs() + static_cast<std::int64_t>(o.watch_s * 1000);
      continue;
    }
    auto earliest = outbox.earliestTry();
    if (!earliest.ok()) {
      stopped = earliest.error();
      break;
    }
    if (!*earliest && !o.watch) break;  // drained
    sleepUntil(*earliest && (!o.watch || **earliest < next_look_ms) ? **earliest : next_look_ms);
  }
  auto counts = outbox.counts();
  if (!counts.ok()) return reportError(counts.error());
  std::printf(
      "outbox %s: %zu stored now, %zu failed now; %zu queued, %zu accepted, %zu failed left\n",
      o.outbox.c_str(), sender.stored(), sender.failed(), counts->queued, counts->accepted,
      counts->failed);
  std::fflush(stdout);
  if (!stopped.ok()) return reportError(stopped.error());
  // Stopped before it drained: the rest waits for the next run. With --watch
  // a stop is the way it ends.
  if (PushHttp::aborted() && !o.watch) return kExitFailed;
  return counts->failed + *unreadable > 0 ? kExitFailed : kExitOk;
}

}  // namespace

void addPushCommand(CLI::App& root, CommandRunner& runner) {
  auto cmd = std::make_shared<PushCommand>();
  PushOptions& o = cmd->options;
  CLI::App* app = root.add_subcommand(
      "push",
      "Push scans to an atlasd over HTTP, as a rover on an intermittent link: each scan "
      "(point file + sidecar, or a CSA .gt pair; the ids of atlas ingest) is queued in a "
      "durable outbox, sent when the link is up, retried with backoff, and forgotten once "
      "the server has stored it (a scan it refuses or fails stays, with its error). "
      "Interrupted, it resumes when run again. Runs until the outbox is drained, or with "
      "--watch until stopped; --status shows the outbox.");
  cmd->app = app;
  app->allow_extras();
  app->add_option("paths", o.paths, "Scan files or folders")->type_name("PATH...");
  app->add_option("--url", o.endpoint.url, "The atlasd, http(s)://HOST:PORT")->type_name("URL");
  app->add_option("--token", o.endpoint.token, "A rover's (or an admin's) bearer token")
      ->envname("ATLAS_TOKEN")
      ->type_name("TOKEN");
  cmd->proxy = app->add_option("--proxy", o.proxy,
                               "Proxy for every request (\"\" for none); default: the "
                               "https_proxy, http_proxy and no_proxy variables")
                   ->type_name("URL");
  app->add_option("--cacert", o.endpoint.ca_file, "CA bundle to trust for https (a private CA)")
      ->type_name("FILE");
  app->add_option("--outbox", o.outbox,
                  std::string("The outbox file (default: ") + kDefaultOutboxName +
                      " in the first folder given, or beside the first file)")
      ->type_name("FILE");
  app->add_flag("--status", o.status, "Show the outbox (counts, one line per scan) and exit");
  app->add_flag("--watch", o.watch,
                "Keep running once drained, queueing new scans of the folders as they appear");
  addNumber(*app, cmd->flags, "--watch-s", "watch_s", o.watch_s,
            "With --watch: seconds between looks at the folders");
  addNumber(*app, cmd->flags, "--max-backoff-s", "max_backoff_s", o.max_backoff_s,
            "Longest wait between tries of a scan, s (a server's Retry-After may ask for more)");
  addNumber(*app, cmd->flags, "--stall-timeout-s", "stall_timeout_s", o.endpoint.stall_timeout_s,
            "A transfer that moves less than a byte a second for this long is a cut link, s "
            "(a long poll's own wait comes on top)");
  app->callback([cmd, &runner] {
    runner = runnerFor(finishUsage(*cmd), [cmd] {
      return cmd->options.status ? runStatus(cmd->options) : runPush(cmd->options);
    });
  });
}

}  // namespace ta::tools
