// `atlas push` as a rover lives it: against a real atlasd behind a TCP proxy
// the test runs on loopback, with the link cut (also mid-body), the server
// killed and restarted, and the push itself killed and resumed; a second
// push on the same outbox; a 409 kept as failed; --status.

#include <poll.h>
#include <signal.h>
#include <stdlib.h>
#include <sys/wait.h>

#include <catch2/catch.hpp>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <initializer_list>
#include <optional>
#include <set>
#include <string>
#include <thread>
#include <vector>

#include "storage/fixtures.hpp"
#include "support/atlasd_process.hpp"
#include "support/child_process.hpp"
#include "support/tcp_proxy.hpp"
#include "support/temp_dir.hpp"
#include "support/tls_front.hpp"
#include "support/tokens.hpp"
#include "ta/formats/files.hpp"
#include "ta/formats/ply.hpp"
#include "ta/formats/sidecar.hpp"
#include "ta/sim/campaign.hpp"
#include "ta/storage/atlas.hpp"
#include "tools/run_atlas.hpp"

namespace {

using namespace std::chrono_literals;
using ta::test::AtlasdProcess;
using ta::test::ChildProcess;
using ta::test::ChildStderr;
using ta::test::TcpProxy;

constexpr auto kDeadline = 60s;

// Lines of a child's stdout, each within a deadline (read(2) on the pipe).
class Lines {
 public:
  explicit Lines(FILE* out) : fd_(fileno(out)) {}

  // The next line, or nothing once the child closed its stdout or the
  // deadline passed.
  std::optional<std::string> next(std::chrono::steady_clock::time_point deadline) {
    while (true) {
      if (const auto nl = buf_.find('\n'); nl != std::string::npos) {
        std::string line = buf_.substr(0, nl);
        buf_.erase(0, nl + 1);
        seen_ += line + "\n";
        return line;
      }
      const auto left = std::chrono::duration_cast<std::chrono::milliseconds>(
          deadline - std::chrono::steady_clock::now());
      if (left.count() <= 0) return std::nullopt;
      pollfd p{fd_, POLLIN, 0};
      if (poll(&p, 1, static_cast<int>(left.count())) <= 0) continue;
      char chunk[4096];
      const ssize_t n = read(fd_, chunk, sizeof chunk);
      if (n <= 0) return std::nullopt;
      buf_.append(chunk, static_cast<std::size_t>(n));
    }
  }

  // Reads until a line starting with `prefix`; false if none came in time.
  bool until(const std::string& prefix, int count = 1) {
    const auto deadline = std::chrono::steady_clock::now() + kDeadline;
    while (count > 0) {
      auto line = next(deadline);
      if (!line) return false;
      if (line->rfind(prefix, 0) == 0) --count;
    }
    return true;
  }

  // Reads until a line starting with any of `prefixes`; false if none came
  // in time.
  bool untilAny(std::initializer_list<std::string> prefixes) {
    const auto deadline = std::chrono::steady_clock::now() + kDeadline;
    while (auto line = next(deadline)) {
      for (const auto& p : prefixes) {
        if (line->rfind(p, 0) == 0) return true;
      }
    }
    return false;
  }

  // Everything read so far, for INFO.
  const std::string& seen() const { return seen_; }

 private:
  int fd_;
  std::string buf_, seen_;
};

// A campaign of `n` small scans written as the simulator writes them; their ids.
std::vector<ta::ScanId> writeCampaign(const std::filesystem::path& dir, std::size_t n) {
  ta::sim::CampaignParams params;
  params.scan_count = n;
  params.lidar.target_points = 3000;
  REQUIRE(ta::sim::runCampaign(ta::test::site(), params, dir).ok());
  std::vector<ta::ScanId> ids;
  for (std::size_t i = 0; i < n; ++i) {
    char name[32];
    std::snprintf(name, sizeof name, "scan_%03zu.json", i);
    auto json = ta::formats::readFileBytes(dir / name);
    REQUIRE(json.ok());
    auto meta = ta::formats::parseSidecar(*json);
    REQUIRE(meta.ok());
    ids.push_back(meta->scan_id);
  }
  return ids;
}

// `atlas push` with its stdout on a pipe the test reads; no proxy but ours.
std::unique_ptr<ChildProcess> startPush(std::vector<std::string> args) {
  // libcurl would route loopback through a proxy the environment names.
  setenv("no_proxy", "127.0.0.1,localhost", 1);
  args.insert(args.begin(), "push");
  // A link that goes silent is dropped after 5 s (the default 60 s is the
  // tests' whole deadline).
  args.insert(args.end(), {"--proxy", "", "--max-backoff-s", "0.3", "--stall-timeout-s", "5"});
  return std::make_unique<ChildProcess>(TA_ATLAS_PATH, args);
}

// A campaign of `n` scans on disk, an atlas with a rover's token, and an
// atlasd with one mesh worker on it: what most tests here start from.
struct PushSite {
  explicit PushSite(std::size_t n)
      : scans(dir.path() / "scans"),
        ids(writeCampaign(scans, n)),
        db((dir.path() / "atlas.db").string()),
        token(ta::test::addToken(db, "sim-rover-1", ta::storage::Role::kRover)),
        server(ta::test::kAtlasd, db, {"--mesh-workers", "1"}) {}
  ta::test::TempDir dir;
  std::filesystem::path scans;
  std::vector<ta::ScanId> ids;
  std::string db, token;
  AtlasdProcess server;
};

std::string url(unsigned short port) {
  return "http://127.0.0.1:" + std::to_string(port);
}

int exitStatus(int status) {
  return WIFEXITED(status) ? WEXITSTATUS(status) : -1;
}

}  // namespace

TEST_CASE(
    "atlas push stores every scan exactly once through links cut mid-body, an atlasd killed and "
    "restarted, and a push killed and resumed") {
  ta::test::TempDir dir;
  const auto scans = dir.path() / "scans";
  const auto ids = writeCampaign(scans, 4);
  const std::string db = (dir.path() / "atlas.db").string();
  const std::string token = ta::test::addToken(db, "sim-rover-1", ta::storage::Role::kRover);
  const std::string outbox = (dir.path() / "outbox.sqlite").string();

  auto server = std::make_unique<AtlasdProcess>(ta::test::kAtlasd, db,
                                                std::vector<std::string>{"--mesh-workers", "1"});
  TcpProxy proxy(server->port());
  // The first two pushes lose their link 1500 bytes in: past the request
  // header, in the middle of the multipart body.
  proxy.cutNext(2, 1500);
  auto push =
      startPush({scans.string(), "--url", url(proxy.port()), "--token", token, "--outbox", outbox});
  Lines lines(push->out());
  REQUIRE(lines.until("accepted", 2));
  INFO(lines.seen());
  CHECK(proxy.cuts() == 2);
  CHECK(lines.seen().find("retry ") != std::string::npos);

  // The server dies without a word; the link is down while it is away.
  server->stop(SIGKILL);
  server.reset();
  REQUIRE(lines.until("retry"));
  server = std::make_unique<AtlasdProcess>(ta::test::kAtlasd, db,
                                           std::vector<std::string>{"--mesh-workers", "1"});
  proxy.setUpstream(server->port());
  // The restarted server hears from the push again: a scan accepted, or
  // (when every scan was accepted before the kill) one confirmed stored.
  {
    const bool heard = lines.untilAny({"accepted", "stored"});
    INFO(lines.seen());
    REQUIRE(heard);
  }

  // The push dies too, between two steps, and is started again on its
  // outbox alone: it resumes.
  push->stop(SIGKILL);
  push = startPush({"--url", url(proxy.port()), "--token", token, "--outbox", outbox});
  Lines resumed(push->out());
  const auto deadline = std::chrono::steady_clock::now() + kDeadline;
  std::string last;
  while (auto line = resumed.next(deadline)) last = *line;
  INFO(resumed.seen());
  CHECK(exitStatus(push->wait()) == 0);
  CHECK(last.find("0 queued, 0 accepted, 0 failed left") != std::string::npos);
  server->stop();
  server.reset();

  // Stored exactly once each: one done record and one submap per scan.
  auto atlas = ta::storage::Atlas::open(db);
  REQUIRE(atlas.ok());
  auto records = (*atlas)->listScans(std::nullopt, 100);
  REQUIRE(records.ok());
  CHECK(records->size() == ids.size());
  std::set<ta::ScanId> seen;
  std::set<std::int64_t> submaps;
  for (const auto& r : *records) {
    CHECK(r.status == ta::storage::ScanStatus::kDone);
    seen.insert(r.scan_id);
    if (r.submap) submaps.insert(r.submap->value);
  }
  CHECK(seen == std::set<ta::ScanId>(ids.begin(), ids.end()));
  CHECK(submaps.size() == ids.size());
  auto summary = (*atlas)->summary();
  REQUIRE(summary.ok());
  CHECK(summary->submaps == ids.size());

  // Forgotten once stored: the outbox is empty.
  const auto status = ta::test::runAtlas({"push", "--status", "--outbox", outbox}, kDeadline);
  CHECK(status.exit_code == 0);
  CHECK(status.output == "outbox " + outbox + ": 0 queued, 0 accepted, 0 failed\n");
}

TEST_CASE(
    "a second atlas push on the same outbox exits naming the one that holds it, and --status shows "
    "the scans waiting") {
  ta::test::TempDir dir;
  const auto scans = dir.path() / "scans";
  const auto ids = writeCampaign(scans, 2);
  // A link that is down: every connection dropped before a byte.
  TcpProxy proxy(1);
  proxy.setDown(true);
  auto first = startPush({scans.string(), "--url", url(proxy.port()), "--token", "ta_x"});
  Lines lines(first->out());
  REQUIRE(lines.until("retry"));

  const auto second = ta::test::runAtlas(
      {"push", scans.string(), "--url", url(proxy.port()), "--token", "ta_x"}, kDeadline);
  CHECK(second.exit_code == 1);
  CHECK_THAT(second.output, Catch::Contains("is in use by another atlas push (atlas push pid " +
                                            std::to_string(first->pid())));

  // Beside the running push, read-only: both scans queued, with the link's error.
  const std::string outbox = (scans / "atlas-outbox.sqlite").string();
  const auto status = ta::test::runAtlas({"push", "--status", "--outbox", outbox}, kDeadline);
  INFO(status.output);
  CHECK(status.exit_code == 0);
  CHECK_THAT(status.output,
             Catch::StartsWith("outbox " + outbox + ": 2 queued, 0 accepted, 0 failed\n"));
  for (const auto& id : ids) CHECK_THAT(status.output, Catch::Contains("queued " + id.str() + " "));

  // Stopped, it says what is left and exits non-zero: the scans wait for the next run.
  CHECK(exitStatus(first->stop(SIGTERM)) == 1);
  while (lines.next(std::chrono::steady_clock::now() + 1s)) {
  }
  CHECK_THAT(lines.seen(), Catch::Contains("2 queued, 0 accepted, 0 failed left"));
}

// A busy server's answer before the body, as atlasd gives it (the proxy
// plays it), with a Retry-After header when `retry_after` is not empty.
std::string busyAnswer(const std::string& retry_after) {
  const std::string body =
      R"({"type":"about:blank","title":"busy","status":503,"detail":"the queue is full"})";
  return "HTTP/1.1 503 Service Unavailable\r\n" +
         (retry_after.empty() ? "" : "Retry-After: " + retry_after + "\r\n") +
         "Content-Type: application/problem+json\r\nContent-Length: " +
         std::to_string(body.size()) + "\r\nConnection: close\r\n\r\n" + body;
}

TEST_CASE(
    "atlas push waits the Retry-After of a 503 before it tries again, past its own backoff, and "
    "its backoff when there is none") {
  PushSite site(1);
  TcpProxy proxy(site.server.port());
  proxy.answerNext({busyAnswer("2"), busyAnswer("")});
  // --max-backoff-s 0.3 (startPush): only the Retry-After makes it wait 2 s.
  auto push = startPush({site.scans.string(), "--url", url(proxy.port()), "--token", site.token});
  Lines lines(push->out());
  REQUIRE(lines.until("stored " + site.ids[0].str()));
  INFO(lines.seen());
  CHECK(exitStatus(push->wait()) == 0);
  const auto at = proxy.acceptedAt();
  REQUIRE(at.size() >= 3);
  CHECK(at[1] - at[0] >= 2s);
  CHECK(at[2] - at[1] < 2s);
  const std::string retry = "retry " + site.ids[0].str() + " in ";
  const auto first = lines.seen().find(retry);
  REQUIRE(first != std::string::npos);
  const double first_s = std::stod(lines.seen().substr(first + retry.size()));
  CHECK(first_s >= 2.0);
  CHECK(first_s <= 2.4);  // jittered up to a fifth later
  const auto second = lines.seen().find(retry, first + 1);
  REQUIRE(second != std::string::npos);
  CHECK(std::stod(lines.seen().substr(second + retry.size())) <= 0.3);
  CHECK_THAT(lines.seen(), Catch::Contains("HTTP 503"));
}

TEST_CASE(
    "atlas push sends over https to a server whose self-signed certificate --cacert trusts, and "
    "without it retries naming the certificate") {
  PushSite site(1);
  ta::test::TlsFront front(site.server.port());
  const auto ca = site.dir.path() / "ca.pem";
  REQUIRE(ta::formats::writeFileBytes(ca, front.certificatePem()).ok());
  const std::string https = "https://127.0.0.1:" + std::to_string(front.port());
  const std::string outbox = (site.dir.path() / "outbox.sqlite").string();

  // The system's CAs do not know it: the handshake fails, the scan waits.
  auto untrusted =
      startPush({site.scans.string(), "--url", https, "--token", site.token, "--outbox", outbox});
  Lines refused(untrusted->out());
  REQUIRE(refused.until("retry " + site.ids[0].str()));
  INFO(refused.seen());
  CHECK_THAT(refused.seen(), Catch::Contains("certificate"));
  CHECK(exitStatus(untrusted->stop(SIGTERM)) == 1);  // stopped with a scan left
  CHECK(front.failedHandshakes() >= 1);

  auto trusted = startPush(
      {"--url", https, "--token", site.token, "--outbox", outbox, "--cacert", ca.string()});
  Lines lines(trusted->out());
  REQUIRE(lines.until("stored " + site.ids[0].str()));
  INFO(lines.seen());
  CHECK(exitStatus(trusted->wait()) == 0);
  auto atlas = ta::storage::Atlas::open(site.db);
  REQUIRE(atlas.ok());
  auto summary = (*atlas)->summary();
  REQUIRE(summary.ok());
  CHECK(summary->submaps == 1);
}

TEST_CASE("atlas push keeps a scan the server answers 409 (same id, other content) as failed") {
  PushSite site(1);

  auto first =
      startPush({site.scans.string(), "--url", url(site.server.port()), "--token", site.token});
  CHECK(exitStatus(first->wait()) == 0);

  // The same sidecar (so the same id) over other points, from a new outbox.
  auto points = ta::formats::readPointFile(site.scans / "scan_000.ply");
  REQUIRE(points.ok());
  points->points_s.pop_back();
  REQUIRE(ta::formats::writeFileBytes(
              site.scans / "scan_000.ply",
              ta::formats::writePly(*points, ta::formats::PlyEncoding::kBinaryLittleEndian))
              .ok());
  const std::string outbox = (site.dir.path() / "other.sqlite").string();
  auto again = startPush({site.scans.string(), "--url", url(site.server.port()), "--token",
                          site.token, "--outbox", outbox});
  Lines lines(again->out());
  REQUIRE(lines.until("failed " + site.ids[0].str() + ": HTTP 409"));
  CHECK(exitStatus(again->wait()) == 1);
  const auto status = ta::test::runAtlas({"push", "--status", "--outbox", outbox}, kDeadline);
  CHECK_THAT(status.output, Catch::Contains(": 0 queued, 0 accepted, 1 failed\n"));
  CHECK_THAT(status.output, Catch::Contains("failed " + site.ids[0].str()));
  CHECK_THAT(status.output, Catch::Contains("already pushed with other content"));
}

TEST_CASE(
    "atlas push --watch queues the scans that appear in its folder, empty at first, sends none "
    "twice, and ends on SIGTERM with 0") {
  ta::test::TempDir dir;
  const auto all = dir.path() / "all";
  const auto ids = writeCampaign(all, 2);
  const auto watched = dir.path() / "watched";
  std::filesystem::create_directory(watched);
  const std::string db = (dir.path() / "atlas.db").string();
  const std::string token = ta::test::addToken(db, "sim-rover-1", ta::storage::Role::kRover);
  AtlasdProcess server(ta::test::kAtlasd, db, {"--mesh-workers", "1"});

  // Started on a folder with no scan in it yet.
  auto push = startPush({watched.string(), "--url", url(server.port()), "--token", token, "--watch",
                         "--watch-s", "0.2"});
  Lines lines(push->out());
  std::filesystem::copy_file(all / "scan_000.ply", watched / "scan_000.ply");
  std::filesystem::copy_file(all / "scan_000.json", watched / "scan_000.json");
  REQUIRE(lines.until("stored " + ids[0].str()));
  // The sidecar last, as a rover's writer would: a point file alone is no scan yet.
  std::filesystem::copy_file(all / "scan_001.ply", watched / "scan_001.ply");
  std::filesystem::copy_file(all / "scan_001.json", watched / "scan_001.json");
  REQUIRE(lines.until("stored " + ids[1].str()));
  // Several looks later, nothing more was sent.
  std::this_thread::sleep_for(600ms);
  CHECK(exitStatus(push->stop(SIGTERM)) == 0);
  while (lines.next(std::chrono::steady_clock::now() + 1s)) {
  }
  INFO(lines.seen());
  std::size_t sent = 0;
  for (auto at = lines.seen().find("accepted "); at != std::string::npos;
       at = lines.seen().find("accepted ", at + 1))
    ++sent;
  CHECK(sent == 2);
  CHECK_THAT(lines.seen(), Catch::Contains("2 stored now"));
}

TEST_CASE("a token the server refuses (401) stops atlas push and leaves the outbox as it was") {
  PushSite site(1);
  auto push = startPush({site.scans.string(), "--url", url(site.server.port()), "--token",
                         "ta_not-a-token-of-this-atlas"});
  Lines lines(push->out());
  while (lines.next(std::chrono::steady_clock::now() + kDeadline)) {
  }
  INFO(lines.seen());
  CHECK(exitStatus(push->wait()) == 1);
  CHECK_THAT(lines.seen(), Catch::Contains("1 queued, 0 accepted, 0 failed left"));
  const auto status = ta::test::runAtlas(
      {"push", "--status", "--outbox", (site.scans / "atlas-outbox.sqlite").string()}, kDeadline);
  CHECK_THAT(status.output, Catch::Contains("queued " + site.ids[0].str()));
}
